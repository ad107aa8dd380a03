//! The rest layout ("baseline patch layout") of a mesh, from one of the four sources of
//! [`Layout`]:
//!
//! - `restPrim`: another prim's `points` (the target of `rel patchRelax:restPrim` or `--rest-prim`), read at
//!   `restTime` when one is given, else at its default, else at its earliest sample. When the rest prim has its
//!   own topology it must equal the mesh's.
//! - `restTime`: the mesh's own `points` at `restTime` (unauthored: the earliest sample).
//! - `restAttr`: a point-like attribute on the mesh, e.g. the vertex primvar `primvars:rest` (indexed primvars are
//!   expanded), read like a rest prim's points.
//! - `current`: every frame is its own rest (modeling mode).
//!
//! Rest and pose must have the same point count; this module checks it so the message names the rest source.

use crate::error::{Advice, Error, Result, Time};
use crate::input::read::{Input, Topology, default_or_earliest, int_array, type_of, vec3_array};
use crate::schema::{Layout, PrimSettings};
use openusd::sdf::Value;
use openusd::usd;

/// The resolved rest of one mesh.
#[derive(Debug, Clone)]
pub enum RestLayout {
    /// One rest for every frame.
    Fixed {
        /// The rest points.
        points: Vec<[f32; 3]>,
        /// Where they came from, for the report (e.g. `/World/Rest.points at the default time`).
        source: String,
    },
    /// Each frame is its own rest.
    Current,
}

impl RestLayout {
    /// A one-line description for reports.
    pub fn describe(&self) -> String {
        match self {
            RestLayout::Fixed { source, .. } => source.clone(),
            RestLayout::Current => "the current frame".to_owned(),
        }
    }
}

/// Resolve the rest of `mesh` (with topology `topo` and `point_count` points) for `settings`.
pub fn resolve(
    input: &Input,
    mesh: &usd::Prim,
    topo: &Topology,
    point_count: usize,
    settings: &PrimSettings,
) -> Result<RestLayout> {
    let path = mesh.path().as_str();
    let (points, source) = match settings.layout {
        Layout::Current => return Ok(RestLayout::Current),
        Layout::RestPrim => {
            let target = settings.rest_prim.as_deref().ok_or_else(|| {
                Error::prim(
                    &input.file,
                    path,
                    "layout \"restPrim\" but no rest prim: author rel patchRelax:restPrim (or choose another layout: \
                     restTime, restAttr, current)",
                )
                .advised(Advice::GiveRest)
            })?;
            let rest = input.prim(target).map_err(|e| match e {
                Error::Prim { reason, .. } => Error::prim(&input.file, path, format!("rest prim {target}: {reason}")),
                other => other,
            })?;
            let declared = rest.attribute("points").type_name().map_err(|e| input.attr_err(target, "points", &e))?;
            if declared.is_none() {
                let type_name = input.type_name(&rest)?;
                let shown = if type_name.is_empty() { "an untyped prim".to_owned() } else { format!("a {type_name}") };
                return Err(Error::prim(
                    &input.file,
                    path,
                    format!(
                        "rest prim {target} is {shown} without points; it must be a Mesh (or another point-based \
                         prim) with this mesh's topology"
                    ),
                ));
            }
            let (points, when) = read_points(input, &rest, "points", settings.rest_time)?;
            if has_topology(&rest) {
                let rest_topo = input.topology(&rest)?;
                if rest_topo.counts != topo.counts || rest_topo.indices != topo.indices {
                    return Err(Error::prim(
                        &input.file,
                        path,
                        format!(
                            "rest prim {target} has a different topology ({} faces, {} face-vertex indices; the \
                             mesh has {} and {})",
                            rest_topo.counts.len(),
                            rest_topo.indices.len(),
                            topo.counts.len(),
                            topo.indices.len()
                        ),
                    ));
                }
            }
            (points, format!("{target}.points at {when}"))
        }
        Layout::RestTime => {
            let time = match settings.rest_time {
                Some(t) => Some(t),
                None => input.sample_times(mesh, "points")?.first().copied(),
            };
            let points = input.read_vec3(mesh, "points", time.as_ref().map(std::slice::from_ref))?;
            let points = points.into_iter().next().unwrap_or_default();
            (points, format!("{path}.points at {}", Time(time)))
        }
        Layout::RestAttr => {
            let name = settings.rest_attr.as_str();
            let (points, when) = read_primvar_points(input, mesh, name, settings.rest_time)?;
            (points, format!("{path}.{name} at {when}"))
        }
    };
    if points.len() != point_count {
        return Err(Error::prim(
            &input.file,
            path,
            format!("rest ({source}) has {} points but the mesh has {point_count}", points.len()),
        ));
    }
    Ok(RestLayout::Fixed { points, source })
}

/// Whether a prim authors polygon topology.
fn has_topology(prim: &usd::Prim) -> bool {
    ["faceVertexCounts", "faceVertexIndices"].iter().all(|n| prim.attribute(*n).type_name().ok().flatten().is_some())
}

/// Read a vec3 array at `time`, else at its default, else at its earliest sample; returns the time used.
fn read_points(input: &Input, prim: &usd::Prim, attr: &str, time: Option<f64>) -> Result<(Vec<[f32; 3]>, Time)> {
    let path = prim.path().as_str();
    let a = prim.attribute(attr);
    let (value, when) = match time {
        Some(t) => {
            let value = a.get_at::<Value>(usd::TimeCode::new(t)).map_err(|e| input.attr_err(path, attr, &e))?;
            (input.unhollow(&a, Some(t), value)?, Time(Some(t)))
        }
        None => {
            let has_default = a.get::<Value>().map_err(|e| input.attr_err(path, attr, &e))?.is_some();
            let when = if has_default { Time(None) } else { Time(input.sample_times(prim, attr)?.first().copied()) };
            let value = default_or_earliest(&a).map_err(|e| input.attr_err(path, attr, &e))?;
            let at = (!has_default).then_some(usd::TimeCode::EARLIEST.value());
            (input.unhollow(&a, at, value)?, when)
        }
    };
    let value = value.filter(|v| !v.is_value_block()).ok_or_else(|| {
        Error::attribute(&input.file, path, attr, format!("has no value at {when} (the rest needs points)"))
    })?;
    let points = vec3_array(value).map_err(|found| {
        Error::attribute(&input.file, path, attr, format!("expected an array of 3-vectors, found {found}"))
    })?;
    Ok((points, when))
}

/// Read a point-like attribute or vertex primvar of the mesh, expanding `:indices` when authored.
fn read_primvar_points(
    input: &Input,
    mesh: &usd::Prim,
    name: &str,
    time: Option<f64>,
) -> Result<(Vec<[f32; 3]>, Time)> {
    let path = mesh.path().as_str();
    let attr = mesh.attribute(name);
    if attr.type_name().map_err(|e| input.attr_err(path, name, &e))?.is_none() {
        return Err(Error::prim(
            &input.file,
            path,
            format!("layout \"restAttr\" but the mesh has no attribute {name} (set patchRelax:restAttr)"),
        )
        .advised(Advice::NameRestAttr));
    }
    check_vertex_interpolation(input, mesh, name)?;
    let (points, when) = read_points(input, mesh, name, time)?;
    let points = match primvar_indices(input, mesh, name, time)? {
        None => points,
        Some(indices) => expand(input, path, name, &points, &indices)?,
    };
    Ok((points, when))
}

/// Primvars must be per vertex to serve as rest points or a mask (`vertex`, or `varying` which is the same on
/// a polygon mesh). A plain attribute has no interpolation and is taken as per vertex.
pub(crate) fn check_vertex_interpolation(input: &Input, mesh: &usd::Prim, name: &str) -> Result<()> {
    let path = mesh.path().as_str();
    let interp =
        mesh.attribute(name).get_metadata::<Value>("interpolation").map_err(|e| input.attr_err(path, name, &e))?;
    let interp = interp.as_ref().and_then(|v| v.as_str()).map(str::to_owned);
    match interp.as_deref() {
        None if !name.starts_with("primvars:") => Ok(()),
        Some("vertex") | Some("varying") => Ok(()),
        other => Err(Error::attribute(
            &input.file,
            path,
            name,
            format!("has {} interpolation; a per-vertex primvar (vertex) is needed", other.unwrap_or("constant")),
        )),
    }
}

/// The `:indices` of an indexed primvar, if authored.
pub(crate) fn primvar_indices(
    input: &Input,
    mesh: &usd::Prim,
    name: &str,
    time: Option<f64>,
) -> Result<Option<Vec<i32>>> {
    if !name.starts_with("primvars:") {
        return Ok(None);
    }
    let path = mesh.path().as_str();
    let iname = format!("{name}:indices");
    let attr = mesh.attribute(iname.as_str());
    let value = match time {
        Some(t) => attr.get_at::<Value>(usd::TimeCode::new(t)).map_err(|e| input.attr_err(path, &iname, &e))?,
        None => default_or_earliest(&attr).map_err(|e| input.attr_err(path, &iname, &e))?,
    };
    match value.filter(|v| !v.is_value_block()) {
        None => Ok(None),
        Some(v) => int_array(&v).map(Some).ok_or_else(|| {
            Error::attribute(&input.file, path, &iname, format!("expected int[], found {}", type_of(&v)))
        }),
    }
}

/// `values[indices[i]]` for every i, checking the range.
pub(crate) fn expand<T: Copy>(input: &Input, path: &str, name: &str, values: &[T], indices: &[i32]) -> Result<Vec<T>> {
    indices
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            usize::try_from(k).ok().and_then(|k| values.get(k).copied()).ok_or_else(|| {
                Error::attribute(
                    &input.file,
                    path,
                    &format!("{name}:indices"),
                    format!("entry {i} is {k}, outside the {} authored values", values.len()),
                )
            })
        })
        .collect()
}

/// The mask attribute `name` names on the mesh (`name` itself, else `primvars:{name}`), checked to be per vertex.
pub fn mask_attribute(input: &Input, mesh: &usd::Prim, name: &str) -> Result<String> {
    let path = mesh.path().as_str();
    let exists = |n: &str| mesh.attribute(n).type_name().ok().flatten().is_some();
    let name = if exists(name) {
        name.to_owned()
    } else if !name.starts_with("primvars:") && exists(&format!("primvars:{name}")) {
        format!("primvars:{name}")
    } else {
        return Err(Error::prim(&input.file, path, format!("mask primvar {name} does not exist on the mesh")));
    };
    check_vertex_interpolation(input, mesh, &name)?;
    Ok(name)
}

/// Whether the mask attribute (as [`mask_attribute`] resolved it) or its indices are time-sampled.
pub fn mask_is_animated(input: &Input, mesh: &usd::Prim, name: &str) -> Result<bool> {
    let path = mesh.path().as_str();
    for n in [name.to_owned(), format!("{name}:indices")] {
        let samples = mesh.attribute(n.as_str()).num_time_samples().map_err(|e| input.attr_err(path, &n, &e))?;
        if samples > 0 {
            return Ok(true);
        }
    }
    Ok(false)
}

/// Read the per-vertex mask attribute `name` (as [`mask_attribute`] resolved it), values in [0, 1]: at `time`
/// (interpolated between samples as USD does), or with `None` at its default, else its earliest sample.
pub fn read_mask(
    input: &Input,
    mesh: &usd::Prim,
    name: &str,
    point_count: usize,
    time: Option<f64>,
) -> Result<Vec<f64>> {
    let path = mesh.path().as_str();
    let name = name.to_owned();
    let attr = mesh.attribute(name.as_str());
    let at = match time {
        Some(t) => format!(" at time {t}"),
        None => String::new(),
    };
    let value = match time {
        Some(t) => attr.get_at::<Value>(usd::TimeCode::new(t)).map_err(|e| input.attr_err(path, &name, &e))?,
        None => default_or_earliest(&attr).map_err(|e| input.attr_err(path, &name, &e))?,
    };
    let value = value
        .filter(|v| !v.is_value_block())
        .ok_or_else(|| Error::attribute(&input.file, path, &name, format!("has no value{at}")))?;
    let values = crate::input::read::scalar_array(&value).ok_or_else(|| {
        Error::attribute(&input.file, path, &name, format!("expected float[] or double[], found {}", type_of(&value)))
    })?;
    let values = match primvar_indices(input, mesh, &name, time)? {
        None => values,
        Some(indices) => expand(input, path, &name, &values, &indices)?,
    };
    if values.len() != point_count {
        return Err(Error::attribute(
            &input.file,
            path,
            &name,
            format!("has {} values{at} but the mesh has {point_count} points", values.len()),
        ));
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !(0.0..=1.0).contains(*v)) {
        return Err(Error::attribute(
            &input.file,
            path,
            &name,
            format!("value {v} at vertex {i}{at} is outside [0, 1]"),
        ));
    }
    Ok(values)
}

/// The vertices of the `GeomSubset` child `name` of `mesh` (`patchRelax:pinSubset`): a `point` subset's indices, or
/// every vertex of a `face` subset's faces. A missing child, another prim type, another element type, or indices out
/// of range are errors naming the subset.
pub fn subset_vertices(
    input: &Input,
    mesh: &usd::Prim,
    topo: &Topology,
    name: &str,
    point_count: usize,
) -> Result<Vec<usize>> {
    let mesh_path = mesh.path().as_str();
    let path = format!("{mesh_path}/{name}");
    let bad = |reason: String| Error::prim(&input.file, &path, format!("pin subset: {reason}"));
    let subset = input.prim(&path).map_err(|_| bad(format!("no GeomSubset named \"{name}\" under the mesh")))?;
    let type_name = input.type_name(&subset)?;
    if type_name != "GeomSubset" {
        let shown = if type_name.is_empty() { "an untyped prim".to_owned() } else { format!("a {type_name}") };
        return Err(bad(format!("is {shown}, not a GeomSubset")));
    }
    let element = match default_or_earliest(&subset.attribute("elementType"))
        .map_err(|e| input.attr_err(&path, "elementType", &e))?
    {
        Some(v) => v.as_str().map(str::to_owned).unwrap_or_default(),
        None => "face".to_owned(),
    };
    let indices =
        match default_or_earliest(&subset.attribute("indices")).map_err(|e| input.attr_err(&path, "indices", &e))? {
            Some(v) => int_array(&v).ok_or_else(|| bad("indices are not an int[]".to_owned()))?,
            None => Vec::new(),
        };
    let in_range = |i: i32, n: usize, what: &str| -> Result<usize> {
        usize::try_from(i)
            .ok()
            .filter(|&i| i < n)
            .ok_or_else(|| bad(format!("index {i} is not one of the mesh's {n} {what}")))
    };
    match element.as_str() {
        "point" => indices.iter().map(|&i| in_range(i, point_count, "points")).collect(),
        "face" => {
            let faces: Vec<Option<&[i32]>> = patchrelax::polygon::polygons(&topo.counts, &topo.indices).collect();
            let mut out = Vec::new();
            for &f in &indices {
                let f = in_range(f, faces.len(), "faces")?;
                for &v in faces[f].unwrap_or(&[]) {
                    out.push(in_range(v, point_count, "points")?);
                }
            }
            Ok(out)
        }
        other => Err(bad(format!("elementType \"{other}\" cannot be pinned (use a face or point subset)"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::test_stage::{TestDir, quad_layer};

    /// `/Root/m` (a unit quad with two `points` samples, z = 1 at time 1 and z = 2 at time 2, an indexed rest
    /// primvar and a mask) beside `/Root/rest` (the same quad at z = 5) and `/Root/tri` (a triangle).
    const MESH: &str = "
        point3f[] points.timeSamples = {
            1: [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
            2: [(0, 0, 2), (1, 0, 2), (1, 1, 2), (0, 1, 2)],
        }
        point3f[] primvars:rest = [(0, 0, 7), (1, 1, 7)] (interpolation = \"vertex\")
        int[] primvars:rest:indices = [0, 0, 1, 1]
        float[] primvars:mask = [0, 0.5, 1, 1] (interpolation = \"vertex\")
        float[] primvars:wide = [0, 2, 1, 1] (interpolation = \"vertex\")
        float[] primvars:side = [1] (interpolation = \"constant\")
    }
    def Mesh \"rest\"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 5), (1, 0, 5), (1, 1, 5), (0, 1, 5)]
    }
    def Mesh \"tri\"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]";

    fn stage(tag: &str) -> (TestDir, Input) {
        let dir = TestDir::new(tag);
        let path = dir.usda("in.usda", &quad_layer("", MESH));
        let input = dir.open(&path);
        (dir, input)
    }

    fn resolve_with(input: &Input, settings: PrimSettings) -> Result<RestLayout> {
        let prim = input.mesh("/Root/m").unwrap();
        let topo = input.topology(&prim).unwrap();
        resolve(input, &prim, &topo, 4, &settings)
    }

    fn fixed(rest: RestLayout) -> (Vec<f32>, String) {
        match rest {
            RestLayout::Fixed { points, source } => (points.iter().map(|p| p[2]).collect(), source),
            RestLayout::Current => panic!("expected a fixed rest"),
        }
    }

    #[test]
    fn each_layout_reads_its_own_source() {
        let (_dir, input) = stage("layout-sources");
        let rest_prim =
            PrimSettings { layout: Layout::RestPrim, rest_prim: Some("/Root/rest".into()), ..Default::default() };
        assert_eq!(
            fixed(resolve_with(&input, rest_prim).unwrap()),
            (vec![5.0; 4], "/Root/rest.points at the default time".into())
        );

        let at_two = PrimSettings { layout: Layout::RestTime, rest_time: Some(2.0), ..Default::default() };
        assert_eq!(fixed(resolve_with(&input, at_two).unwrap()).0, [2.0; 4]);
        let earliest = PrimSettings { layout: Layout::RestTime, rest_time: None, ..Default::default() };
        assert_eq!(fixed(resolve_with(&input, earliest).unwrap()), (vec![1.0; 4], "/Root/m.points at time 1".into()));

        // The indexed primvar is expanded: indices [0, 0, 1, 1] of two values.
        let attr = PrimSettings { layout: Layout::RestAttr, rest_attr: "primvars:rest".into(), ..Default::default() };
        let RestLayout::Fixed { points, .. } = resolve_with(&input, attr).unwrap() else { panic!() };
        assert_eq!(points, [[0.0, 0.0, 7.0], [0.0, 0.0, 7.0], [1.0, 1.0, 7.0], [1.0, 1.0, 7.0]]);

        let current = PrimSettings { layout: Layout::Current, ..Default::default() };
        assert!(matches!(resolve_with(&input, current).unwrap(), RestLayout::Current));
    }

    #[test]
    fn a_rest_that_cannot_serve_is_refused_naming_why() {
        let (_dir, input) = stage("layout-refused");
        let err = |s: PrimSettings| resolve_with(&input, s).unwrap_err().to_string();
        let no_rest = PrimSettings { layout: Layout::RestPrim, rest_prim: None, ..Default::default() };
        let none = err(no_rest.clone());
        assert!(none.contains("/Root/m") && none.contains("no rest prim") && !none.contains("--"), "{none}");
        // The flags are the front end's: the error carries advice instead.
        assert_eq!(resolve_with(&input, no_rest).unwrap_err().advice(), Some(Advice::GiveRest));
        let tri =
            err(PrimSettings { layout: Layout::RestPrim, rest_prim: Some("/Root/tri".into()), ..Default::default() });
        assert!(tri.contains("rest prim /Root/tri has a different topology (1 faces, 3 face-vertex indices"), "{tri}");
        let group =
            err(PrimSettings { layout: Layout::RestPrim, rest_prim: Some("/Root".into()), ..Default::default() });
        assert!(group.contains("rest prim /Root is a Xform without points"), "{group}");
        let missing =
            err(PrimSettings { layout: Layout::RestAttr, rest_attr: "primvars:pref".into(), ..Default::default() });
        assert!(missing.contains("no attribute primvars:pref"), "{missing}");
        let constant =
            err(PrimSettings { layout: Layout::RestAttr, rest_attr: "primvars:side".into(), ..Default::default() });
        assert!(constant.contains("primvars:side") && constant.contains("constant interpolation"), "{constant}");
        let prim = input.mesh("/Root/m").unwrap();
        let topo = input.topology(&prim).unwrap();
        let rest_prim =
            PrimSettings { layout: Layout::RestPrim, rest_prim: Some("/Root/rest".into()), ..Default::default() };
        let count = resolve(&input, &prim, &topo, 5, &rest_prim).unwrap_err().to_string();
        assert!(
            count.contains("rest (/Root/rest.points at the default time) has 4 points but the mesh has 5"),
            "{count}"
        );
    }

    #[test]
    fn the_mask_is_found_by_its_short_name_and_checked_to_lie_in_zero_one() {
        let (_dir, input) = stage("layout-mask");
        let prim = input.mesh("/Root/m").unwrap();
        let name = mask_attribute(&input, &prim, "mask").unwrap();
        assert_eq!(name, "primvars:mask");
        assert!(!mask_is_animated(&input, &prim, &name).unwrap());
        assert_eq!(read_mask(&input, &prim, &name, 4, None).unwrap(), [0.0, 0.5, 1.0, 1.0]);
        let short = read_mask(&input, &prim, &name, 3, None).unwrap_err().to_string();
        assert!(short.contains("has 4 values but the mesh has 3 points"), "{short}");
        let wide = read_mask(&input, &prim, "primvars:wide", 4, None).unwrap_err().to_string();
        assert!(wide.contains("value 2 at vertex 1 is outside [0, 1]"), "{wide}");
        let absent = mask_attribute(&input, &prim, "weights").unwrap_err().to_string();
        assert!(absent.contains("mask primvar weights does not exist"), "{absent}");
    }
}
