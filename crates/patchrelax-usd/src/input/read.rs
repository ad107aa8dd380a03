//! Reading a composed USD stage: open it (usda, usdc, usdz; sublayers, references, payloads and layer offsets are
//! composed by openusd), find its meshes, and read a mesh's topology and its composed `points` at every stage time
//! sample (or the default value).
//!
//! Sample times are **stage** times: openusd applies the layer offsets of sublayers and references, so a sample
//! authored at 1 in an asset referenced with offset 10 and scale 2 is read, and later written, at 12. Samples are
//! read through an [`usd::AttributeQuery`] (one value-source resolution per attribute, not one per time).
//!
//! Crate layers of at least [`HOLLOW_ABOVE`] bytes are read **hollow** (see [`crate::input::samples`]): openusd never
//! holds their `points` samples, and each sample is read from the file when asked for, so the memory of a job
//! does not grow with the length of the shot.

use crate::error::{Error, Result, chain};
use crate::input::resolver::GuardedResolver;
use crate::input::samples::{Hollowed, Router};
use openusd::sdf::{self, Value};
use openusd::usd;
use std::path::{Path, PathBuf};

/// An opened input stage and the name it is reported under.
pub struct Input {
    /// The composed stage.
    pub stage: usd::Stage,
    /// The path given by the user.
    pub path: PathBuf,
    /// The path as shown in messages.
    pub file: String,
    /// With [`Input::keep_queries`]: the `points` queries of the meshes read so far, kept across chunks.
    queries: std::cell::RefCell<Option<std::collections::HashMap<String, usd::AttributeQuery>>>,
    /// The crate layers read hollow, and the reader of their samples.
    hollowed: Hollowed,
    router: std::cell::RefCell<Router>,
    /// The stage opened again without hollowing, for a value a hollowed layer cannot serve verifiably.
    full: std::cell::OnceCell<usd::Stage>,
}

/// Crate layers at least this large are read hollow (their `points` samples read one at a time).
pub const HOLLOW_ABOVE: u64 = 16 << 20;

/// Open `path` as a USD stage. Fails with a one-line reason when the file is missing, unreadable or not a layer
/// openusd can parse.
pub fn open(path: &Path) -> Result<Input> {
    open_with(path, Some(HOLLOW_ABOVE))
}

/// [`open`], reading crate layers of at least `hollow_above` bytes hollow (`None`: none).
pub fn open_with(path: &Path, hollow_above: Option<u64>) -> Result<Input> {
    let file = path.display().to_string();
    let fail = |reason: String| Error::Open { file: file.clone(), reason };
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => fail("no such file".into()),
        _ => fail(format!("cannot read: {e}")),
    })?;
    if !meta.is_file() {
        return Err(fail(crate::input::resolver::not_regular(&meta).into()));
    }
    // Read one byte: some files open but cannot be read (permissions, a write-only /proc file).
    std::io::Read::read(&mut std::fs::File::open(path).map_err(|e| fail(format!("cannot read: {e}")))?, &mut [0u8; 1])
        .map_err(|e| fail(format!("cannot read: {e}")))?;
    let name = path.to_str().ok_or_else(|| fail("path is not valid UTF-8".into()))?;
    // Every layer is checked by the guarded resolver before openusd decodes it; a panic is a one-line error.
    let hollowed = Hollowed::default();
    let resolver = match hollow_above {
        Some(above) => GuardedResolver::hollowing(above, hollowed.clone()),
        None => GuardedResolver::default(),
    };
    let stage = open_stage(&file, name, resolver)?;
    Ok(Input {
        stage,
        path: path.to_owned(),
        file,
        queries: Default::default(),
        hollowed,
        router: Default::default(),
        full: Default::default(),
    })
}

/// Open the stage with `resolver`; a panic is a one-line error.
fn open_stage(file: &str, name: &str, resolver: GuardedResolver) -> Result<usd::Stage> {
    let fail = |reason: String| Error::Open { file: file.to_owned(), reason };
    crate::panics::contain(file, || {
        usd::Stage::builder()
            .resolver(resolver)
            .open(name)
            .map_err(|e| fail(format!("not a readable USD layer: {}", chain(&e))))
    })
}

impl Input {
    /// Keep each mesh's `points` query (openusd decodes an attribute's whole `timeSamples` map into its query on
    /// the first timed read) for the next reads, instead of decoding the map again for every chunk of a chunked
    /// run. Costs one decoded map per mesh for as long as the input is open.
    pub fn keep_queries(&self) {
        self.queries.borrow_mut().get_or_insert_with(Default::default);
    }

    /// Fail when composition reported errors (missing or unreadable sublayers, references, payloads). openusd
    /// reports some of them lazily, so call this after the prims of interest have been read.
    pub fn check_composition(&self) -> Result<()> {
        let errors = self.stage.composition_errors();
        match errors.first() {
            None => Ok(()),
            Some(first) => {
                let more = match errors.len() {
                    1 => String::new(),
                    n => format!(" (and {} more)", n - 1),
                };
                let first = arc_chain_limit(first).unwrap_or_else(|| first.to_string());
                Err(Error::Composition { file: self.file.clone(), reason: format!("{first}{more}") })
            }
        }
    }

    /// The prim at `path`, checked to exist.
    pub fn prim(&self, path: &str) -> Result<usd::Prim> {
        let sdf_path = sdf::Path::new(path)
            .map_err(|e| Error::prim(&self.file, path, format!("not a prim path: {}", chain(&e))))?;
        if !sdf_path.is_abs() || sdf_path.is_property_path() || sdf_path.is_abs_root() {
            return Err(Error::prim(&self.file, path, "not an absolute prim path"));
        }
        let prim = self.stage.prim(sdf_path);
        if !prim.is_valid().map_err(|e| self.prim_err(path, &e))? {
            return Err(Error::prim(&self.file, path, "no such prim on the stage"));
        }
        Ok(prim)
    }

    /// A prim-level error from an openusd failure.
    pub(crate) fn prim_err(&self, prim: &str, err: &impl std::fmt::Display) -> Error {
        Error::prim(&self.file, prim, chain(err))
    }

    /// An attribute-level error from an openusd failure.
    pub(crate) fn attr_err(&self, prim: &str, attr: &str, err: &impl std::fmt::Display) -> Error {
        Error::attribute(&self.file, prim, attr, chain(err))
    }

    /// The prim's type name, empty when untyped.
    pub fn type_name(&self, prim: &usd::Prim) -> Result<String> {
        let path = prim.path().as_str();
        Ok(prim.type_name().map_err(|e| self.prim_err(path, &e))?.map(|t| t.as_str().to_owned()).unwrap_or_default())
    }

    /// The nearest ancestor that is an instance when `prim` is an instance proxy (overs authored at its path
    /// are ignored by USD), `None` otherwise.
    pub fn enclosing_instance(&self, prim: &usd::Prim) -> Result<Option<String>> {
        let path = prim.path().as_str();
        if !prim.is_instance_proxy().map_err(|e| self.prim_err(path, &e))? {
            return Ok(None);
        }
        for ancestor in prim.path().strict_ancestors() {
            if ancestor.is_abs_root() {
                break;
            }
            let a = self.stage.prim(ancestor.clone());
            if a.is_instance().map_err(|e| self.prim_err(path, &e))? {
                return Ok(Some(ancestor.as_str().to_owned()));
            }
        }
        Ok(Some("an instance".to_owned()))
    }

    /// The Mesh at `path`, checked to exist, to be a Mesh and not to lie under an instance.
    pub fn mesh(&self, path: &str) -> Result<usd::Prim> {
        let prim = self.prim(path)?;
        let type_name = self.type_name(&prim)?;
        if type_name != "Mesh" {
            let shown =
                if type_name.is_empty() { "an untyped prim".to_owned() } else { format!("of type {type_name}") };
            return Err(Error::prim(&self.file, path, format!("is {shown}, not a Mesh")));
        }
        if !prim.is_active().map_err(|e| self.prim_err(path, &e))? {
            return Err(Error::prim(
                &self.file,
                path,
                "is inactive (active = false, or under an inactive prim): USD composes nothing there; activate it to \
                 relax it",
            ));
        }
        if prim.is_abstract().map_err(|e| self.prim_err(path, &e))? {
            return Err(Error::prim(
                &self.file,
                path,
                "is a class (abstract) prim, which USD does not draw; relax the prims that inherit it",
            ));
        }
        if let Some(instance) = self.enclosing_instance(&prim)? {
            return Err(Error::prim(
                &self.file,
                path,
                format!(
                    "lies under instance {instance}: USD ignores overs authored inside instances; \
                     make {instance} non-instanceable (instanceable = false) to relax this mesh"
                ),
            ));
        }
        self.declare_clip_points(&prim)?;
        Ok(prim)
    }

    /// Every Mesh on the stage (instance proxies included, so they can be reported), in traversal order.
    pub fn meshes(&self) -> Result<Vec<MeshEntry>> {
        let mut paths = Vec::new();
        let predicate = usd::PrimPredicate::DEFAULT.with_instance_proxies(true);
        self.stage
            .traverse(predicate, |p| paths.push(p.clone()))
            .map_err(|e| Error::Open { file: self.file.clone(), reason: format!("cannot traverse: {}", chain(&e)) })?;
        let mut out = Vec::new();
        for path in paths {
            let prim = self.stage.prim(path.clone());
            if self.type_name(&prim)? != "Mesh" {
                continue;
            }
            let api = prim.api_schemas().map_err(|e| self.prim_err(path.as_str(), &e))?;
            out.push(MeshEntry {
                path: path.as_str().to_owned(),
                has_api: api.iter().any(|t| t.as_str() == crate::schema::API_NAME),
                instance: self.enclosing_instance(&prim)?,
            });
        }
        Ok(out)
    }

    /// The polygon topology of a Mesh (`faceVertexCounts`, `faceVertexIndices`, `orientation`).
    pub fn topology(&self, prim: &usd::Prim) -> Result<Topology> {
        let path = prim.path().as_str();
        let ints = |name: &str| -> Result<Vec<i32>> {
            let attr = prim.attribute(name);
            if attr.num_time_samples().map_err(|e| self.attr_err(path, name, &e))? > 1 {
                return Err(Error::attribute(&self.file, path, name, "time-varying topology is not supported"));
            }
            let value = static_value(&attr)
                .map_err(|e| self.attr_err(path, name, &e))?
                .ok_or_else(|| Error::attribute(&self.file, path, name, "has no value (a Mesh needs its topology)"))?;
            int_array(&value).ok_or_else(|| {
                Error::attribute(&self.file, path, name, format!("expected int[], found {}", type_of(&value)))
            })
        };
        let counts = ints("faceVertexCounts")?;
        let indices = ints("faceVertexIndices")?;
        let orientation =
            static_value(&prim.attribute("orientation")).map_err(|e| self.attr_err(path, "orientation", &e))?;
        let left_handed = orientation.as_ref().and_then(|v| v.as_str()) == Some("leftHanded");
        Ok(Topology { counts, indices, left_handed })
    }

    /// The composed stage times of the samples of `prim.attr`, ascending; empty when it has none.
    pub fn sample_times(&self, prim: &usd::Prim, attr: &str) -> Result<Vec<f64>> {
        let path = prim.path().as_str();
        prim.attribute(attr).time_sample_times().map_err(|e| self.attr_err(path, attr, &e))
    }

    /// Refuse to read the samples of `attr` where openusd and Pixar's USD resolve them from different opinions.
    /// openusd 0.6.0 takes `timeSamples` from any layer of the root layer stack before value clips; Pixar's USD
    /// takes clips anchored (on the prim or an ancestor) in a layer stronger than the one holding the samples. That
    /// is the layout of a chunked run's `--preview` (its clips sublayered over the input): read through openusd it
    /// gives the input's points, while usdview shows the relaxed clips. The error names both layers.
    fn check_clips_over_samples(&self, prim: &usd::Prim, attr: &str) -> Result<()> {
        let Ok(attr_path) = prim.path().append_property(attr) else { return Ok(()) };
        let layers = self.stage.layer_stack();
        let has = |id: &str, path: &sdf::Path, field: &str| {
            self.stage.layer(id).is_some_and(|layer| layer.data().has_field(path, field))
        };
        let Some(samples) = layers.iter().position(|id| has(id, &attr_path, "timeSamples")) else { return Ok(()) };
        for id in &layers[..samples] {
            if let Some(anchor) = prim.path().ancestors_below_root().find(|p| has(id, p, "clips")) {
                return Err(Error::attribute(
                    &self.file,
                    prim.path().as_str(),
                    attr,
                    format!(
                        "Pixar's USD reads it from the value clips authored on {anchor} in {id}, a stronger layer \
                         than {}, whose timeSamples openusd 0.6.0 (patchrelax's reader) would read instead; relax \
                         the stage the clips were made from, or flatten this one first (usdcat --flatten)",
                        layers[samples]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Declare `points` and `normals` of `prim` in the root layer, in memory only (no input file is ever written),
    /// when value clips anchored on it (or an ancestor) provide them and no layer of the stage declares them (their
    /// manifest does): Pixar's USD reads such clips, openusd 0.6.0 only for an attribute a layer declares. A
    /// declaration holds no value, so the clips' samples are what is read, as in Pixar's USD; one under which the
    /// clips give no samples is removed again (the stage then has no such attribute, as before).
    pub fn declare_clip_points(&self, prim: &usd::Prim) -> Result<()> {
        for (name, type_name) in [("points", "point3f[]"), ("normals", "normal3f[]")] {
            if self.clips_without_declaration(prim, name).is_none() {
                continue;
            }
            let path = prim.path().as_str();
            let fail = |e: &dyn std::fmt::Display| {
                self.attr_err(path, name, &format!("cannot declare it for its value clips: {e}"))
            };
            self.stage.set_edit_target(self.stage.edit_target_root()).map_err(|e| fail(&e))?;
            let attr =
                prim.create_attribute(name, type_name).and_then(|a| a.set_custom(false)).map_err(|e| fail(&e))?;
            if attr.num_time_samples().map_err(|e| fail(&e))? == 0 {
                let attr_path = prim.path().append_property(name).map_err(|e| fail(&e))?;
                self.stage.remove_property(attr_path).map_err(|e| fail(&e))?;
            }
        }
        Ok(())
    }

    /// Why `attr` of `prim` reads no value when value clips are anchored on it (or an ancestor) and no layer of the
    /// stage declares it: Pixar's USD then takes its values from the clips (the clips' manifest declares it), while
    /// openusd 0.6.0 reads clip values only for attributes a layer of the stage declares. `None` otherwise.
    fn clips_without_declaration(&self, prim: &usd::Prim, attr: &str) -> Option<String> {
        let attr_path = prim.path().append_property(attr).ok()?;
        let layers = self.stage.layer_stack();
        let layer = |id: &String| self.stage.layer(id);
        if layers.iter().filter_map(layer).any(|l| l.data().has_spec(&attr_path)) {
            return None;
        }
        let (id, anchor) = layers.iter().find_map(|id| {
            let data = layer(id)?;
            prim.path().ancestors_below_root().find(|p| data.data().has_field(p, "clips")).map(|a| (id.clone(), a))
        })?;
        Some(format!(
            "is declared only by the value clips authored on {anchor} in {id} (through their manifest): Pixar's USD \
             reads it from the clips, openusd 0.6.0 (patchrelax's reader) only for an attribute a layer of the stage \
             declares; declare it in that layer (e.g. `point3f[] {attr}` in the prim's over, as patchrelax's chunked \
             output does), or flatten the stage first (usdcat --flatten)"
        ))
    }

    /// Read a point-like array (`point3f[]`, `float3[]`, `double3[]`, `half3[]`, …) at each of `times`, or at the
    /// default time when `times` is `None`.
    pub fn read_vec3(&self, prim: &usd::Prim, attr: &str, times: Option<&[f64]>) -> Result<Vec<Vec<[f32; 3]>>> {
        let path = prim.path().as_str();
        let key = format!("{path}.{attr}");
        let mut kept = self.queries.borrow_mut();
        let fresh;
        let query: &usd::AttributeQuery = match kept.as_mut() {
            Some(map) => map.entry(key).or_insert_with(|| prim.attribute(attr).query()),
            None => {
                fresh = prim.attribute(attr).query();
                &fresh
            }
        };
        let one = |time: Option<f64>| -> Result<Vec<[f32; 3]>> {
            let value =
                query.get_at::<Value>(time.map(usd::TimeCode::new)).map_err(|e| self.attr_err(path, attr, &e))?;
            let value = self.unhollow(query.attribute(), time, value)?.filter(|v| !v.is_value_block());
            let value = value.ok_or_else(|| match self.clips_without_declaration(prim, attr) {
                Some(reason) => Error::attribute(&self.file, path, attr, reason),
                None => {
                    Error::attribute(&self.file, path, attr, format!("has no value at {}", crate::error::Time(time)))
                }
            })?;
            vec3_array(value).map_err(|found| {
                Error::attribute(&self.file, path, attr, format!("expected an array of 3-vectors, found {found}"))
            })
        };
        if times.is_some() {
            self.check_clips_over_samples(prim, attr)?;
        }
        match times {
            None => Ok(vec![one(None)?]),
            Some(times) => times.iter().map(|&t| one(Some(t))).collect(),
        }
    }

    /// Whether some layer of the stage was read hollow (its `points` samples are read from the file per sample).
    pub fn reads_hollow(&self) -> bool {
        !self.hollowed.is_empty()
    }

    /// Whether a value a hollowed layer could not serve verifiably made it open the stage again in full.
    pub fn reopened_full(&self) -> bool {
        self.full.get().is_some()
    }

    /// `value`, openusd's value of `attr` at `time` (`None`: its default), with a sample of a layer read hollow
    /// (an empty 3-vector array) read from its file; when that cannot be done verifiably, the value of a full
    /// read of the stage.
    pub(crate) fn unhollow(
        &self,
        attr: &usd::Attribute,
        time: Option<f64>,
        value: Option<Value>,
    ) -> Result<Option<Value>> {
        let (Some(v), Some(time)) = (&value, time) else { return Ok(value) };
        // Only the samples of the attributes named in `samples::HOLLOWED` are left out of a hollow read.
        if self.hollowed.is_empty()
            || !crate::usdc::guard::is_hollowed(attr.path().as_str())
            || !crate::input::samples::is_empty_vec3(v)
        {
            return Ok(value);
        }
        let (prim, name) = (
            attr.prim().path().as_str().to_owned(),
            attr.path().as_str().rsplit('.').next().unwrap_or_default().to_owned(),
        );
        let routed =
            crate::panics::caught(|| self.router.borrow_mut().value_at(&self.stage, &self.hollowed, attr, time));
        match routed {
            Ok(Ok(Some(v))) => Ok(Some(v)),
            Ok(Ok(None)) => {
                let stage = match self.full.get() {
                    Some(stage) => stage,
                    None => {
                        let name = self.path.to_str().unwrap_or_default();
                        let stage = open_stage(&self.file, name, GuardedResolver::default())?;
                        self.full.get_or_init(|| stage)
                    }
                };
                stage
                    .attribute(attr.path().clone())
                    .get_at::<Value>(usd::TimeCode::new(time))
                    .map_err(|e| self.attr_err(&prim, &name, &e))
            }
            Ok(Err(e)) | Err(e) => Err(Error::attribute(
                &self.file,
                &prim,
                &name,
                format!("cannot read the sample at {} from its layer: {e}", crate::error::Time(Some(time))),
            )),
        }
    }

    /// [`static_value`] of `attr` (its earliest sample, else its default), with a sample of a layer read hollow
    /// read from its file.
    pub(crate) fn static_value(&self, attr: &usd::Attribute) -> Result<Option<Value>> {
        let (prim, name) = (
            attr.prim().path().as_str().to_owned(),
            attr.path().as_str().rsplit('.').next().unwrap_or_default().to_owned(),
        );
        let value = static_value(attr).map_err(|e| self.attr_err(&prim, &name, &e))?;
        let earliest = attr.time_sample_times().map_err(|e| self.attr_err(&prim, &name, &e))?.first().copied();
        self.unhollow(attr, earliest, value)
    }

    /// The root layer's `customLayerData` (a dictionary), if it has one.
    /// From a text root layer, its strings are as Pixar's USD reads them (see [`crate::usda::strings`]).
    pub fn custom_layer_data(&self) -> Result<Option<Value>> {
        let value = self.stage.stage_metadata("customLayerData").map_err(|e| Error::Open {
            file: self.file.clone(),
            reason: format!("cannot read layer metadata customLayerData: {}", chain(&e)),
        })?;
        Ok(match (value, text_header(&self.path)) {
            (Some(v), Some(header)) => {
                Some(crate::usda::strings::from_text(v, &crate::usda::strings::declared_string_arrays(&header)))
            }
            (v, _) => v,
        })
    }

    /// Layer metadata to carry over to the output and preview layers.
    pub fn layer_metadata(&self) -> Result<LayerMetadata> {
        let get = |name: &str| -> Result<Option<Value>> {
            self.stage.stage_metadata(name).map_err(|e| Error::Open {
                file: self.file.clone(),
                reason: format!("cannot read layer metadata {name}: {}", chain(&e)),
            })
        };
        let number = |name: &str| -> Result<Option<f64>> {
            Ok(get(name)?.and_then(|v| match v {
                Value::Double(d) => Some(d),
                Value::Float(f) => Some(f as f64),
                Value::Int(i) => Some(i as f64),
                Value::Int64(i) => Some(i as f64),
                _ => None,
            }))
        };
        Ok(LayerMetadata {
            time_codes_per_second: number("timeCodesPerSecond")?,
            frames_per_second: number("framesPerSecond")?,
            start_time_code: number("startTimeCode")?,
            end_time_code: number("endTimeCode")?,
            up_axis: get("upAxis")?.and_then(|v| v.as_str().map(str::to_owned)),
            meters_per_unit: number("metersPerUnit")?,
            default_prim: self.stage.default_prim().map(|t| t.as_str().to_owned()),
        })
    }

    /// Absolute paths of every layer the stage composes (root, sublayers, referenced and payload layers; a
    /// package's inner layers as the package file), used to refuse output paths that would overwrite input.
    pub fn layer_files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = self
            .stage
            .layer_identifiers()
            .into_iter()
            .filter(|id| !sdf::Layer::is_anonymous_identifier(id))
            .map(|id| match id.find('[') {
                Some(i) => PathBuf::from(&id[..i]),
                None => PathBuf::from(id),
            })
            .collect();
        if let Ok(root) = self.path.canonicalize() {
            files.push(root);
        }
        files
    }
}

/// One Mesh found on the stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MeshEntry {
    /// Prim path.
    pub path: String,
    /// Whether it applies `PatchRelaxAPI`.
    pub has_api: bool,
    /// The enclosing instance when the mesh is an instance proxy.
    pub instance: Option<String>,
}

/// Polygon topology of a Mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// `faceVertexCounts`.
    pub counts: Vec<i32>,
    /// `faceVertexIndices`.
    pub indices: Vec<i32>,
    /// `orientation = "leftHanded"` (normals point the other way).
    pub left_handed: bool,
}

/// Layer metadata copied to the output and preview layers (only what the input authors).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LayerMetadata {
    pub time_codes_per_second: Option<f64>,
    pub frames_per_second: Option<f64>,
    pub start_time_code: Option<f64>,
    pub end_time_code: Option<f64>,
    pub up_axis: Option<String>,
    pub meters_per_unit: Option<f64>,
    pub default_prim: Option<String>,
}

/// The value an attribute holds without a time: its earliest sample when it has samples (samples beat a
/// default in USD's value resolution), else its default. Errors are openusd's message.
pub(crate) fn static_value(attr: &usd::Attribute) -> std::result::Result<Option<Value>, String> {
    let value = if attr.num_time_samples().map_err(|e| chain(&e))? > 0 {
        attr.get_at::<Value>(usd::TimeCode::EARLIEST)
    } else {
        attr.get::<Value>()
    };
    Ok(value.map_err(|e| chain(&e))?.filter(|v| !v.is_value_block()))
}

/// The value of an attribute read "at its default, else its earliest sample" (the rule for rest points).
pub(crate) fn default_or_earliest(attr: &usd::Attribute) -> std::result::Result<Option<Value>, String> {
    match attr.get::<Value>().map_err(|e| chain(&e))?.filter(|v| !v.is_value_block()) {
        Some(v) => Ok(Some(v)),
        None if attr.num_time_samples().map_err(|e| chain(&e))? > 0 => {
            Ok(attr.get_at::<Value>(usd::TimeCode::EARLIEST).map_err(|e| chain(&e))?.filter(|v| !v.is_value_block()))
        }
        None => Ok(None),
    }
}

/// The USD-ish name of a value's type, for messages.
pub(crate) fn type_of(value: &Value) -> &'static str {
    value.into()
}

/// An int array (`int[]`; other integer arrays converted when they fit).
pub(crate) fn int_array(value: &Value) -> Option<Vec<i32>> {
    match value {
        Value::IntVec(v) => Some(v.clone()),
        Value::Int64Vec(v) => v.iter().map(|&x| i32::try_from(x).ok()).collect(),
        Value::UintVec(v) => v.iter().map(|&x| i32::try_from(x).ok()).collect(),
        _ => None,
    }
}

/// An array of 3-vectors as f32 triples; `Err` names the type found.
pub(crate) fn vec3_array(value: Value) -> std::result::Result<Vec<[f32; 3]>, &'static str> {
    match value {
        Value::Vec3fVec(v) => Ok(v.into_iter().map(Into::into).collect()),
        Value::Vec3dVec(v) => Ok(v.into_iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()),
        Value::Vec3hVec(v) => Ok(v.into_iter().map(|p| [p.x.to_f32(), p.y.to_f32(), p.z.to_f32()]).collect()),
        other => Err(type_of(&other)),
    }
}

/// A scalar array (`float[]`, `double[]`, `half[]`) as f64.
pub(crate) fn scalar_array(value: &Value) -> Option<Vec<f64>> {
    match value {
        Value::FloatVec(v) => Some(v.iter().map(|&x| x as f64).collect()),
        Value::DoubleVec(v) => Some(v.clone()),
        Value::HalfVec(v) => Some(v.iter().map(|x| x.to_f64()).collect()),
        _ => None,
    }
}

/// The metadata block of a text layer at `path` (up to its first line that is just `)`), or `None` when the file
/// is not usda text (a crate file, a package) or cannot be read.
fn text_header(path: &Path) -> Option<String> {
    use std::io::BufRead;
    let mut reader = std::io::BufReader::new(std::fs::File::open(path).ok()?);
    let mut text = String::new();
    reader.read_line(&mut text).ok()?;
    if !text.starts_with("#usda") {
        return None;
    }
    loop {
        let start = text.len();
        if reader.read_line(&mut text).ok()? == 0 || text[start..].trim_end() == ")" {
            return Some(text);
        }
    }
}

/// openusd 0.6.0 abandons a prim whose composition arcs nest 100 deep and reports it as an arc cycle, also when no
/// site repeats (a chain of 100 references, which Pixar's USD composes): such a report is spelled as what it is.
fn arc_chain_limit(error: &openusd::pcp::Error) -> Option<String> {
    let openusd::pcp::Error::ArcCycle(chain) = error else { return None };
    let mut sites: Vec<(&str, &str)> = vec![(chain.root_layer.as_str(), chain.composing.as_str())];
    sites.extend(chain.hops.iter().map(|h| (h.layer.as_str(), h.path.as_str())));
    let n = sites.len();
    sites.sort_unstable();
    sites.dedup();
    if sites.len() < n || n < 90 {
        return None; // a real cycle (a site repeats), or too short to be the depth limit
    }
    Some(format!(
        "the composition arcs at {} nest 100 deep without a cycle (a chain of references or payloads): openusd \
         0.6.0, patchrelax's USD reader, stops there, where Pixar's USD composes them; flatten the chain first \
         (usdcat --flatten)",
        chain.composing
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::test_stage::{TestDir, quad_layer};

    #[test]
    fn samples_are_read_at_stage_times_through_a_sublayer_offset() {
        let dir = TestDir::new("read-offset");
        let samples = "point3f[] points.timeSamples = {\n 1: [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],\n \
                       2: [(0, 0, 2), (1, 0, 2), (1, 1, 2), (0, 1, 2)],\n }";
        dir.usda("anim.usda", &quad_layer("", samples));
        let root = dir.usda("root.usda", "(\n subLayers = [@./anim.usda@ (offset = 10)]\n)");
        let input = dir.open(&root);
        let prim = input.mesh("/Root/m").unwrap();
        assert_eq!(input.sample_times(&prim, "points").unwrap(), [11.0, 12.0], "layer time 1 and 2, offset 10");
        let poses = input.read_vec3(&prim, "points", Some(&[11.0, 12.0])).unwrap();
        assert_eq!(poses[0][2], [1.0, 1.0, 0.0]);
        assert_eq!(poses[1][2], [1.0, 1.0, 2.0]);
        let topo = input.topology(&prim).unwrap();
        assert_eq!((topo.counts, topo.indices, topo.left_handed), (vec![4], vec![0, 1, 2, 3], false));
        let names: Vec<String> =
            input.layer_files().iter().filter_map(|f| Some(f.file_name()?.to_str()?.to_owned())).collect();
        assert!(names.contains(&"root.usda".into()) && names.contains(&"anim.usda".into()), "{names:?}");
    }

    #[test]
    fn a_points_default_reads_as_one_pose() {
        let dir = TestDir::new("read-default");
        let input = dir.open(&dir.usda("in.usda", &quad_layer("", "uniform token orientation = \"leftHanded\"")));
        let prim = input.mesh("/Root/m").unwrap();
        assert!(input.sample_times(&prim, "points").unwrap().is_empty());
        let poses = input.read_vec3(&prim, "points", None).unwrap();
        assert_eq!(poses, [vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]]);
        assert!(input.topology(&prim).unwrap().left_handed);
    }

    #[test]
    fn meshes_are_listed_with_whether_they_apply_the_schema() {
        let dir = TestDir::new("read-meshes");
        let text = "def Mesh \"a\" (prepend apiSchemas = [\"PatchRelaxAPI\"])\n{\n}\ndef Xform \"g\"\n{\n    def Mesh \
                    \"b\"\n    {\n    }\n}";
        let input = dir.open(&dir.usda("in.usda", text));
        let found: Vec<(String, bool)> = input.meshes().unwrap().into_iter().map(|m| (m.path, m.has_api)).collect();
        assert_eq!(found, [("/a".to_owned(), true), ("/g/b".to_owned(), false)]);
    }

    #[test]
    fn a_prim_that_is_not_a_mesh_is_refused_naming_it_and_its_type() {
        let dir = TestDir::new("read-not-mesh");
        let input = dir.open(&dir.usda("in.usda", &quad_layer("", "")));
        let msg = input.mesh("/Root").err().unwrap().to_string();
        assert!(msg.contains("in.usda") && msg.contains("/Root") && msg.contains("of type Xform, not a Mesh"), "{msg}");
        let msg = input.mesh("/Root/nothing").err().unwrap().to_string();
        assert!(msg.contains("/Root/nothing"), "{msg}");
    }

    #[test]
    fn a_points_attribute_of_another_type_is_refused_naming_the_type() {
        let dir = TestDir::new("read-type");
        let text = "def Mesh \"m\"\n{\n    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n    \
                    float[] points = [1, 2, 3]\n}";
        let input = dir.open(&dir.usda("in.usda", text));
        let prim = input.mesh("/m").unwrap();
        let msg = input.read_vec3(&prim, "points", None).unwrap_err().to_string();
        assert!(msg.contains("/m.points") && msg.contains("expected an array of 3-vectors"), "{msg}");
    }

    #[test]
    fn layer_metadata_holds_what_the_root_layer_authors() {
        let dir = TestDir::new("read-metadata");
        let meta = " startTimeCode = 1001\n endTimeCode = 1010\n upAxis = \"Z\"\n metersPerUnit = 0.01";
        let input = dir.open(&dir.usda("in.usda", &quad_layer(meta, "")));
        let m = input.layer_metadata().unwrap();
        assert_eq!((m.start_time_code, m.end_time_code), (Some(1001.0), Some(1010.0)));
        assert_eq!((m.up_axis.as_deref(), m.meters_per_unit), (Some("Z"), Some(0.01)));
        assert_eq!((m.frames_per_second, m.default_prim), (None, None), "not authored: not copied");
    }

    #[test]
    fn value_conversions_keep_integers_that_fit_and_name_other_types() {
        assert_eq!(int_array(&Value::Int64Vec(vec![0, 7])), Some(vec![0, 7]));
        assert_eq!(int_array(&Value::Int64Vec(vec![1 << 40])), None, "does not fit an int");
        assert_eq!(scalar_array(&Value::FloatVec(vec![0.5])), Some(vec![0.5]));
        assert!(vec3_array(Value::FloatVec(vec![0.5])).is_err());
    }
}
