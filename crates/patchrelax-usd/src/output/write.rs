//! The output layer: a new layer holding only `over` prims on the relaxed meshes' paths with
//!
//! - `points` time samples at the same stage times as the input (or a default when the input had none),
//! - `extent` recomputed per sample,
//! - authored normals recomputed per sample (see [`crate::output::derived`]), authored `velocities` and
//!   `accelerations` blocked,
//!
//! the input's layer metadata (`timeCodesPerSecond`, `framesPerSecond`, `startTimeCode`, `endTimeCode`, `upAxis`,
//! `metersPerUnit`, `defaultPrim`) and a `customLayerData["patchRelax"]` dictionary with the tool version and the
//! settings used per prim. Nothing else is authored and no input file is touched.
//!
//! The layer is built as plain `sdf::Data`; each attribute's whole `timeSamples` map is set once (per-sample
//! authoring rewrites the map every call). The format follows the destination's extension: `.usdc` and `.usd`
//! are written as crate files through openusd's crate writer and the verified repair of its two defects
//! ([`crate::usdc::repair`]), `.usda` as text through openusd's usda writer. `.usdz` is refused.

use crate::error::{Error, Result, chain};
use crate::input::read::LayerMetadata;
use crate::output::atomic::Staged;
use crate::output::derived::Interpolation;
use openusd::gf;
use openusd::sdf::{self, AbstractData, FieldKey, SpecType, Value};
use std::collections::HashMap;
use std::path::Path;

/// The relaxed data of one prim.
#[derive(Debug, Clone, Default)]
pub struct PrimOutput {
    /// Prim path.
    pub path: String,
    /// Sample times; `None` writes defaults.
    pub times: Option<Vec<f64>>,
    /// Points per sample (one entry when `times` is `None`).
    pub points: Vec<Vec<[f32; 3]>>,
    /// Extent per sample.
    pub extents: Vec<[[f32; 3]; 2]>,
    /// Recomputed (or blocked) normals attributes.
    pub normals: Vec<NormalsOutput>,
    /// The input is skinned by UsdSkel ([`crate::input::skel`]): author `rel skel:skeleton = None` so that consumers
    /// show these points instead of skinning them again.
    pub unbind_skeleton: bool,
}

/// One authored normals attribute to overwrite.
#[derive(Debug, Clone)]
pub struct NormalsOutput {
    /// `normals` or `primvars:normals`.
    pub attr: String,
    /// The input's value type, e.g. `normal3f[]`.
    pub type_name: String,
    /// `None`: the interpolation is unknown and the attribute is blocked.
    pub interpolation: Option<Interpolation>,
    /// Normals per sample (same layout as [`PrimOutput::points`]); empty when blocked.
    pub values: Vec<Vec<[f32; 3]>>,
    /// Block `:indices` (the values are written unindexed).
    pub block_indices: bool,
}

/// How a layer is written, from its destination's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.usda`: text.
    Text,
    /// `.usdc`, `.usd`: crate (binary).
    Crate,
}

/// The format of an output layer at `dest`, or why it cannot be written.
pub fn check_format(dest: &Path) -> Result<Format> {
    let ext = dest.extension().and_then(|e| e.to_str()).unwrap_or_default().to_ascii_lowercase();
    match ext.as_str() {
        "usda" => Ok(Format::Text),
        "usdc" | "usd" => Ok(Format::Crate),
        "usdz" => Err(Error::output(
            dest,
            "cannot write a .usdz package (a zip archive of layers and assets, which openusd 0.6.0 cannot \
             write); write .usdc (or .usda) and package it with Pixar's usdzip",
        )),
        "" => Err(Error::output(dest, "has no extension; write a .usdc or .usda file")),
        other => Err(Error::output(dest, format!("unknown extension .{other}; write a .usdc or .usda file"))),
    }
}

/// Output layer extensions accepted by [`check_format`].
pub const LAYER_EXTENSIONS: [&str; 3] = ["usdc", "usda", "usd"];

/// Build the output layer. Takes the prims by value to move their arrays into the layer.
pub fn build(meta: &LayerMetadata, prims: Vec<PrimOutput>, custom: Value) -> Result<sdf::Data> {
    let mut data = new_layer(meta);
    set_root_field(&mut data, FieldKey::CustomLayerData.as_str(), custom);
    for prim in prims {
        author_prim(&mut data, prim)?;
    }
    Ok(data)
}

/// An empty layer carrying the input's layer metadata.
pub(crate) fn new_layer(meta: &LayerMetadata) -> sdf::Data {
    let mut data = sdf::Data::new();
    data.create_spec(sdf::Path::abs_root(), SpecType::PseudoRoot);
    let doubles = [
        ("timeCodesPerSecond", meta.time_codes_per_second),
        ("framesPerSecond", meta.frames_per_second),
        ("startTimeCode", meta.start_time_code),
        ("endTimeCode", meta.end_time_code),
        ("metersPerUnit", meta.meters_per_unit),
    ];
    for (key, value) in doubles {
        if let Some(v) = value {
            set_root_field(&mut data, key, Value::Double(v));
        }
    }
    if let Some(up) = &meta.up_axis {
        set_root_field(&mut data, "upAxis", Value::token(up.as_str()));
    }
    if let Some(dp) = &meta.default_prim {
        set_root_field(&mut data, FieldKey::DefaultPrim.as_str(), Value::token(dp.as_str()));
    }
    data
}

fn set_root_field(data: &mut sdf::Data, key: &str, value: Value) {
    data.set_field(&sdf::Path::abs_root(), key, value);
}

fn authoring(path: &str, e: impl std::fmt::Display) -> Error {
    Error::Usage(format!("internal error authoring {path}: {}", chain(&e)))
}

fn author_prim(data: &mut sdf::Data, prim: PrimOutput) -> Result<()> {
    let path = sdf::Path::new(&prim.path).map_err(|e| authoring(&prim.path, e))?;
    sdf::PrimSpec::over(data, path.clone()).map_err(|e| authoring(&prim.path, e))?;
    if prim.unbind_skeleton {
        unbind_skeleton(data, &path)?;
    }
    let times = prim.times;
    let to_value = |v: Vec<[f32; 3]>| Value::Vec3fVec(v.into_iter().map(gf::Vec3f::from).collect());
    author_attr(data, &path, "points", "point3f[]", None, times.as_deref(), prim.points.into_iter().map(to_value))?;
    let extents = prim.extents.into_iter().map(|e| to_value(e.to_vec()));
    author_attr(data, &path, "extent", "float3[]", None, times.as_deref(), extents)?;
    for n in prim.normals {
        match n.interpolation {
            Some(interp) => {
                let values = n.values.into_iter().map(to_value);
                author_attr(data, &path, &n.attr, &n.type_name, Some(interp), times.as_deref(), values)?;
            }
            None => author_attr(data, &path, &n.attr, &n.type_name, None, None, std::iter::once(Value::ValueBlock))?,
        }
        if n.block_indices {
            let name = format!("{}:indices", n.attr);
            author_attr(data, &path, &name, "int[]", None, None, std::iter::once(Value::ValueBlock))?;
        }
    }
    Ok(())
}

/// Author `rel skel:skeleton = None` (an explicit empty target list) on `prim`: Pixar's `UsdSkelCache` (hence
/// Hydra and `UsdSkel.BakeSkinning`) then no longer binds the mesh to a skeleton, while the rest of its `SkelRoot`
/// stays skinned.
pub(crate) fn unbind_skeleton(data: &mut sdf::Data, prim: &sdf::Path) -> Result<()> {
    let path = prim.append_property(crate::input::skel::SKELETON_REL).map_err(|e| authoring(prim.as_str(), e))?;
    sdf::RelationshipSpecMut::new(data, path.clone(), sdf::Variability::Varying, false)
        .map_err(|e| authoring(path.as_str(), e))?
        .set_target_paths(std::iter::empty());
    Ok(())
}

/// Author `prim.name` with one value per time (`timeSamples`, set once) or a single default.
fn author_attr(
    data: &mut sdf::Data,
    prim: &sdf::Path,
    name: &str,
    type_name: &str,
    interpolation: Option<Interpolation>,
    times: Option<&[f64]>,
    values: impl Iterator<Item = Value>,
) -> Result<()> {
    let path = prim.append_property(name).map_err(|e| authoring(prim.as_str(), e))?;
    sdf::AttributeSpec::new(data, path.clone(), type_name, sdf::Variability::Varying, false)
        .map_err(|e| authoring(path.as_str(), e))?;
    if let Some(interp) = interpolation {
        data.set_field(&path, "interpolation", Value::token(interp.token()));
    }
    match times {
        Some(times) => {
            let map: sdf::TimeSampleMap = times.iter().copied().zip(values).collect();
            data.set_field(&path, FieldKey::TimeSamples.as_str(), Value::TimeSamples(map));
        }
        None => {
            if let Some(v) = values.into_iter().next() {
                data.set_field(&path, FieldKey::Default.as_str(), v);
            }
        }
    }
    Ok(())
}

/// Write a layer into a staged temporary file next to `dest`, in the format its extension names (see
/// [`check_format`]). A crate layer whose repair cannot be verified is refused: nothing is written.
pub fn stage_layer(data: &sdf::Data, dest: &Path) -> Result<Staged> {
    if check_format(dest)? == Format::Crate {
        let bytes = crate::usdc::repair::write(data).map_err(|reason| {
            Error::output(dest, format!("refusing to write a .usdc layer Pixar's USD could misread: {reason}"))
        })?;
        return Staged::write(dest, |w| w.write_all(&bytes));
    }
    let mut failure = None;
    let (view, marker) = for_text(data);
    let staged = Staged::write(dest, |w| {
        let mut adapter = crate::usda::strings::HeaderFix::new(IoAdapter(w), marker);
        openusd::usda::TextWriter::write(&view, &mut adapter).map_err(|e| {
            failure = Some(chain(&e));
            std::io::Error::other("usda writer failed")
        })?;
        adapter.finish().map(drop)
    });
    match (staged, failure) {
        (Ok(s), _) => Ok(s),
        (Err(_), Some(reason)) => Err(Error::output(dest, format!("cannot write USD layer: {reason}"))),
        (Err(e), None) => Err(e),
    }
}

/// A layer as usda text, in memory: the bytes [`stage_layer`] writes to a `.usda` destination.
pub fn to_usda(data: &sdf::Data) -> Result<String> {
    let (view, marker) = for_text(data);
    let mut w = crate::usda::strings::HeaderFix::new(Vec::new(), marker);
    let internal = |e: String| Error::Usage(format!("internal error writing the layer as usda: {e}"));
    openusd::usda::TextWriter::write(&view, &mut w).map_err(|e| internal(chain(&e)))?;
    let bytes = w.finish().map_err(|e| internal(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| internal(e.to_string()))
}

/// `data` with its `customLayerData` prepared for the usda writer ([`crate::usda::strings::to_text`]), without
/// copying the layer, and the `-0.0` marker used.
fn for_text(data: &sdf::Data) -> (TextView<'_>, Option<String>) {
    let prepared =
        data.get_field(&sdf::Path::abs_root(), "customLayerData").ok().map(|v| crate::usda::strings::to_text(&v));
    let (custom, marker) = prepared.map_or((None, None), |(v, m)| (Some(v), m));
    (TextView { data, custom }, marker)
}

/// A layer whose root `customLayerData` reads as `custom` (when given); every other field is `data`'s.
struct TextView<'a> {
    data: &'a sdf::Data,
    custom: Option<Value>,
}

impl AbstractData for TextView<'_> {
    fn has_spec(&self, path: &sdf::Path) -> bool {
        self.data.has_spec(path)
    }
    fn has_field(&self, path: &sdf::Path, field: &str) -> bool {
        self.data.has_field(path, field)
    }
    fn spec_type(&self, path: &sdf::Path) -> Option<SpecType> {
        self.data.spec_type(path)
    }
    fn try_field(
        &self,
        path: &sdf::Path,
        field: &str,
    ) -> std::result::Result<Option<std::borrow::Cow<'_, Value>>, sdf::DataError> {
        match &self.custom {
            Some(v) if field == "customLayerData" && *path == sdf::Path::abs_root() => {
                Ok(Some(std::borrow::Cow::Borrowed(v)))
            }
            _ => self.data.try_field(path, field),
        }
    }
    fn list_fields(&self, path: &sdf::Path) -> Option<Vec<String>> {
        self.data.list_fields(path)
    }
    fn spec_paths(&self) -> Vec<sdf::Path> {
        self.data.spec_paths()
    }
    fn create_spec(&mut self, _: sdf::Path, _: SpecType) {
        unreachable!("a TextView is only read")
    }
    fn erase_spec(&mut self, _: &sdf::Path) {
        unreachable!("a TextView is only read")
    }
    fn set_field(&mut self, _: &sdf::Path, _: &str, _: Value) {
        unreachable!("a TextView is only read")
    }
    fn erase_field(&mut self, _: &sdf::Path, _: &str) {
        unreachable!("a TextView is only read")
    }
}

/// `TextWriter::write` wants a sized `Write`.
struct IoAdapter<'a>(&'a mut dyn std::io::Write);

impl std::io::Write for IoAdapter<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

/// A `Value::Dictionary` from pairs.
pub fn dictionary(pairs: impl IntoIterator<Item = (String, Value)>) -> Value {
    Value::Dictionary(pairs.into_iter().collect::<HashMap<_, _>>())
}

/// A JSON value (the serialised settings) as a USD dictionary value: objects become dictionaries, numbers
/// doubles (integers ints), strings strings, `null` is left out. Arrays become typed arrays (`int[]`,
/// `double[]`, `string[]`, `bool[]`; an empty one `string[]`); a mixed or nested array becomes its JSON text, as
/// USD has no heterogeneous array a crate file can hold.
pub fn from_json(v: &serde_json::Value) -> Option<Value> {
    use serde_json::Value as J;
    match v {
        J::Null => None,
        J::Bool(b) => Some(Value::Bool(*b)),
        J::Number(n) => match n.as_i64() {
            Some(i) if i32::try_from(i).is_ok() => Some(Value::Int(i as i32)),
            _ => n.as_f64().map(Value::Double),
        },
        J::String(s) => Some(Value::String(s.clone())),
        J::Array(a) => Some(array_from_json(a).unwrap_or_else(|| Value::String(v.to_string()))),
        J::Object(o) => Some(dictionary(o.iter().filter_map(|(k, v)| from_json(v).map(|v| (k.clone(), v))))),
    }
}

fn array_from_json(a: &[serde_json::Value]) -> Option<Value> {
    let ints: Option<Vec<i32>> = a.iter().map(|x| x.as_i64().and_then(|i| i32::try_from(i).ok())).collect();
    if let Some(v) = ints.filter(|v| !v.is_empty()) {
        return Some(Value::IntVec(v));
    }
    if let Some(v) = a.iter().map(|x| x.as_number().and_then(|n| n.as_f64())).collect::<Option<Vec<_>>>()
        && !v.is_empty()
    {
        return Some(Value::DoubleVec(v));
    }
    if let Some(v) = a.iter().map(|x| x.as_bool()).collect::<Option<Vec<_>>>()
        && !v.is_empty()
    {
        return Some(Value::BoolVec(v));
    }
    a.iter().map(|x| x.as_str().map(str::to_owned)).collect::<Option<Vec<_>>>().map(Value::StringVec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usda_text_escapes_metadata_strings_and_keeps_negative_zero() {
        // The recipe's layer (the USD plugin hands this text to Pixar's parser) and `.usda` files alike.
        let mut data = new_layer(&LayerMetadata::default());
        let custom = dictionary([
            ("cmd".to_owned(), Value::String("relax\r\n C:\\new\\t.ma 'q\"".into())),
            ("zero".to_owned(), Value::Double(-0.0)),
        ]);
        data.set_field(&sdf::Path::abs_root(), "customLayerData", custom);
        let text = to_usda(&data).unwrap();
        let header = text.split_once("\n)\n").unwrap().0;
        assert!(header.contains("double zero = -0.0"), "{header}");
        let line = header.lines().find(|l| l.contains("string cmd")).unwrap();
        assert!(!line.contains('\r') && !line.contains('\''), "{line:?}");
        assert!(line.contains(r#""relax\r\n C:\\new\\t.ma \x27q\x22""#), "{line}");
    }

    #[test]
    fn output_format_follows_the_extension() {
        assert_eq!(check_format(Path::new("a/out.usda")).unwrap(), Format::Text);
        assert_eq!(check_format(Path::new("out.usdc")).unwrap(), Format::Crate);
        assert_eq!(check_format(Path::new("out.USD")).unwrap(), Format::Crate);
        for bad in ["out.usdz", "out", "out.json"] {
            assert!(check_format(Path::new(bad)).is_err(), "{bad}");
        }
        let msg = check_format(Path::new("o.usdz")).unwrap_err().to_string();
        assert!(msg.contains("o.usdz") && msg.contains("zip") && msg.contains(".usdc"), "{msg}");
    }

    #[test]
    fn json_arrays_become_typed_arrays() {
        let v = from_json(&serde_json::json!([1, 2])).unwrap();
        assert_eq!(v, Value::IntVec(vec![1, 2]));
        assert_eq!(from_json(&serde_json::json!([1, 2.5])).unwrap(), Value::DoubleVec(vec![1.0, 2.5]));
        assert_eq!(from_json(&serde_json::json!(["a"])).unwrap(), Value::StringVec(vec!["a".into()]));
        assert_eq!(from_json(&serde_json::json!([])).unwrap(), Value::StringVec(vec![]));
        assert_eq!(from_json(&serde_json::json!([1, "a"])).unwrap(), Value::String("[1,\"a\"]".into()));
    }

    #[test]
    fn json_settings_become_typed_dictionary_values() {
        let v = from_json(&serde_json::json!({"iterations": 4, "alpha": 1.0, "pinBoundary": true, "restTime": null}));
        let Some(Value::Dictionary(d)) = v else { panic!("not a dictionary") };
        assert_eq!(d.get("iterations"), Some(&Value::Int(4)));
        assert_eq!(d.get("alpha"), Some(&Value::Double(1.0)));
        assert_eq!(d.get("pinBoundary"), Some(&Value::Bool(true)));
        assert!(!d.contains_key("restTime"));
    }

    #[test]
    fn output_layer_has_overs_samples_and_metadata() {
        let meta = LayerMetadata { up_axis: Some("Y".into()), time_codes_per_second: Some(30.0), ..Default::default() };
        let prim = PrimOutput {
            path: "/A/m".into(),
            times: Some(vec![1.0, 2.0]),
            points: vec![vec![[0.0, 0.0, 0.0]], vec![[1.0, 0.0, 0.0]]],
            extents: vec![[[0.0; 3], [0.0; 3]], [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]],
            normals: vec![],
            unbind_skeleton: true,
        };
        let data = build(&meta, vec![prim], dictionary([])).unwrap();
        let text = openusd::usda::TextWriter::write_to_string(&data).unwrap();
        assert!(text.contains("upAxis = \"Y\"") && text.contains("timeCodesPerSecond = 30"), "{text}");
        assert!(text.contains("over \"A\"") && text.contains("over \"m\"") && !text.contains("def "), "{text}");
        assert!(text.contains("points.timeSamples") && text.contains("extent.timeSamples"), "{text}");
        assert!(text.contains("rel skel:skeleton = None"), "{text}");
    }
}
