//! Routing the input's posed `points` reads to their time samples, one at a time, so a long shot is never held
//! whole.
//!
//! openusd decodes an attribute's whole `timeSamples` map (every frame's array) when it is first read, and reads a
//! whole crate layer into memory. So the guarded resolver reads a large crate layer **hollow**
//! ([`crate::usdc::guard::read_hollow`]): the payloads of its `points` (and normals and motion vectors,
//! [`crate::usdc::guard::HOLLOWED`]) samples are left out (zero pages, not resident) and decode as empty arrays, and
//! the layer is recorded in [`Hollowed`]. When openusd then resolves such an attribute to an empty array,
//! [`Router`] finds the opinion it came from — the strongest `timeSamples` opinion in the prim's spec stack (root
//! layer stack first, as openusd resolves), with its layer offset folded to the stage — checks that the stage's
//! sample times are exactly that opinion's retimed times, and reads the one or two samples the time needs from the
//! file with [`UsdcSamples`] (openusd's own crate decoder over the file, seeking to one value), evaluated as
//! openusd does (held or linear, in layer time).

use crate::error::chain;
use crate::usdc::samples::{SampleTable, UsdcSamples};
use openusd::sdf::{self, Value};
use openusd::usd;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Crate layers opened hollow: canonical file path → the attribute specs (layer namespace) left out.
#[derive(Clone, Default)]
pub struct Hollowed(Arc<Mutex<HashMap<PathBuf, HashSet<String>>>>);

impl Hollowed {
    /// Record that `file` was read without the samples of `specs`.
    pub fn record(&self, file: &Path, specs: Vec<String>) {
        let key = file.canonicalize().unwrap_or_else(|_| file.to_owned());
        self.0.lock().unwrap_or_else(|e| e.into_inner()).entry(key).or_default().extend(specs);
    }

    /// Whether any layer was opened hollow.
    pub fn is_empty(&self) -> bool {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).is_empty()
    }

    /// The canonical file of layer `identifier` when its `spec` was left out.
    fn file_of(&self, identifier: &str, spec: &str) -> Option<PathBuf> {
        let key = Path::new(identifier).canonicalize().ok()?;
        let map = self.0.lock().unwrap_or_else(|e| e.into_inner());
        map.get(&key).filter(|specs| specs.contains(spec)).map(|_| key)
    }
}

/// Where the value of one hollowed attribute comes from: its samples in a crate file and the offset from layer
/// time to stage time.
pub struct Route {
    file: PathBuf,
    table: SampleTable,
    offset: sdf::LayerOffset,
}

/// Open crate files and resolved routes of one stage's hollowed attributes.
#[derive(Default)]
pub struct Router {
    files: HashMap<PathBuf, UsdcSamples<'static>>,
    /// Attribute path → its route (`None`: not read from a hollowed layer, or not verifiably).
    routes: HashMap<String, Option<Route>>,
}

impl Router {
    /// The value of `attr` at stage `time` read from its hollowed layer, or `None` when its value does not come
    /// (verifiably) from the samples of a hollowed layer. Errors are read failures of a hollowed file.
    pub fn value_at(
        &mut self,
        stage: &usd::Stage,
        hollowed: &Hollowed,
        attr: &usd::Attribute,
        time: f64,
    ) -> Result<Option<Value>, String> {
        let key = attr.path().as_str().to_owned();
        if !self.routes.contains_key(&key) {
            let route = self.route(stage, hollowed, attr)?;
            self.routes.insert(key.clone(), route);
        }
        let Some(route) = self.routes.get(&key).and_then(Option::as_ref) else { return Ok(None) };
        let file = match self.files.get_mut(&route.file) {
            Some(f) => f,
            None => self.files.entry(route.file.clone()).or_insert(UsdcSamples::open(&route.file)?),
        };
        evaluate(file, &route.table, route.offset.inverse().apply(time), stage.interpolation_type())
    }

    /// Find and verify the route of `attr`.
    fn route(
        &mut self,
        stage: &usd::Stage,
        hollowed: &Hollowed,
        attr: &usd::Attribute,
    ) -> Result<Option<Route>, String> {
        let Some((layer, spec, offset)) = strongest_samples(stage, attr)? else { return Ok(None) };
        let Some(file) = hollowed.file_of(&layer, &spec) else { return Ok(None) };
        if !self.files.contains_key(&file) {
            self.files.insert(file.clone(), UsdcSamples::open(&file)?);
        }
        let table = match self.files.get_mut(&file) {
            Some(f) => f.table(&spec)?,
            None => return Ok(None),
        };
        // The stage's sample times are those of the opinion openusd resolved: they must be this one's, retimed.
        let stage_times = attr.time_sample_times().map_err(|e| chain(&e))?;
        let same = stage_times.len() == table.times.len()
            && stage_times.iter().zip(&table.times).all(|(&s, &t)| s.to_bits() == offset.apply(t).to_bits());
        Ok(same.then_some(Route { file, table, offset }))
    }
}

/// The strongest `timeSamples` opinion of `attr` as openusd resolves it (an opinion in the root layer stack
/// first, then any): its layer identifier, spec path and layer offset to the stage.
fn strongest_samples(
    stage: &usd::Stage,
    attr: &usd::Attribute,
) -> Result<Option<(String, String, sdf::LayerOffset)>, String> {
    let name = attr.path().as_str().rsplit('.').next().unwrap_or_default().to_owned();
    let index = attr.prim().prim_index().graph().map_err(|e| chain(&e))?;
    let local: HashSet<String> = stage.layer_stack().into_iter().collect();
    let mut sites = Vec::new();
    for node in index.nodes() {
        if !node.has_specs() || node.is_inert() {
            continue;
        }
        let arc = node.map_to_root().time_offset();
        let Ok(spec) = node.path().append_property(name.as_str()) else { continue };
        for (id, sub) in stage.node_layer_stack(node) {
            let Some(identifier) = stage.layer_identifier(id) else { continue };
            let Some(layer) = stage.layer(&identifier) else { continue };
            if layer.data().has_spec(node.path()) && layer.data().has_field(&spec, "timeSamples") {
                sites.push((
                    local.contains(&identifier),
                    identifier.clone(),
                    spec.as_str().to_owned(),
                    arc.concatenate(&sub),
                ));
            }
        }
    }
    let pick = sites.iter().position(|s| s.0).or((!sites.is_empty()).then_some(0));
    Ok(pick.map(|i| {
        let (_, layer, spec, offset) = sites.swap_remove(i);
        (layer, spec, offset)
    }))
}

/// openusd's evaluation of a sample list at layer time `time` (`usd::interp::evaluate`), reading only the
/// samples it needs. `None` for a blocked sample.
fn evaluate(
    file: &mut UsdcSamples<'_>,
    table: &SampleTable,
    time: f64,
    mode: usd::InterpolationType,
) -> Result<Option<Value>, String> {
    let times = &table.times;
    let Some((&first, &last)) = times.first().zip(times.last()) else { return Ok(None) };
    let at = |file: &mut UsdcSamples<'_>, i: usize| file.value(table.reps[i]).map(clean);
    if time <= first {
        return at(file, 0);
    }
    if time >= last {
        return at(file, times.len() - 1);
    }
    let (lo, hi) = match times.binary_search_by(|t| t.partial_cmp(&time).unwrap_or(std::cmp::Ordering::Equal)) {
        Ok(i) => return at(file, i),
        Err(i) => (i - 1, i),
    };
    let (Some(a), Some(b)) = (at(file, lo)?, at(file, hi)?) else { return Ok(None) };
    Ok(Some(match mode {
        usd::InterpolationType::Held => a,
        usd::InterpolationType::Linear => {
            let t = (time - times[lo]) / (times[hi] - times[lo]);
            lerp(&a, &b, t).unwrap_or(a)
        }
    }))
}

fn clean(v: Value) -> Option<Value> {
    (!matches!(v, Value::ValueBlock | Value::None)).then_some(v)
}

/// openusd's linear interpolation of two 3-vector arrays (`None`: other types or lengths, then held).
fn lerp(a: &Value, b: &Value, t: f64) -> Option<Value> {
    let t32 = t as f32;
    Some(match (a, b) {
        (Value::Vec3fVec(x), Value::Vec3fVec(y)) if x.len() == y.len() => {
            Value::Vec3fVec(x.iter().zip(y).map(|(a, b)| a.lerp(*b, t32)).collect())
        }
        (Value::Vec3dVec(x), Value::Vec3dVec(y)) if x.len() == y.len() => {
            Value::Vec3dVec(x.iter().zip(y).map(|(a, b)| a.lerp(*b, t)).collect())
        }
        (Value::Vec3hVec(x), Value::Vec3hVec(y)) if x.len() == y.len() => {
            Value::Vec3hVec(x.iter().zip(y).map(|(a, b)| a.lerp(*b, t32)).collect())
        }
        _ => return None,
    })
}

/// Whether `value` is an empty 3-vector array (what a hollowed sample decodes to).
pub fn is_empty_vec3(value: &Value) -> bool {
    match value {
        Value::Vec3fVec(v) => v.is_empty(),
        Value::Vec3dVec(v) => v.is_empty(),
        Value::Vec3hVec(v) => v.is_empty(),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::authoring::Scene;
    use crate::input::read::Input;
    use crate::input::test_stage::TestDir;

    /// A crate file with a triangle `/M` whose `points` are sampled at layer times 1 (z = 0) and 3 (z = 4).
    fn crate_file(dir: &TestDir) -> PathBuf {
        let tri = |z: f32| vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z]];
        let mut scene = Scene::new();
        scene.mesh("/M", &[3], &[0, 1, 2], None, &[(1.0, tri(0.0)), (3.0, tri(4.0))]).unwrap();
        let path = dir.path("m.usdc");
        scene.write(&path).unwrap();
        path
    }

    fn z(value: Option<Value>) -> Vec<f32> {
        match value {
            Some(Value::Vec3fVec(v)) => v.iter().map(|p| p.z).collect(),
            other => panic!("expected a point3f[], found {other:?}"),
        }
    }

    #[test]
    fn samples_are_evaluated_as_openusd_does_held_or_linear_clamped_outside() {
        let dir = TestDir::new("samples-evaluate");
        let mut file = UsdcSamples::open(&crate_file(&dir)).unwrap();
        let table = file.table("/M.points").unwrap();
        assert_eq!(table.times, [1.0, 3.0]);
        let linear = usd::InterpolationType::Linear;
        let held = usd::InterpolationType::Held;
        let at = |file: &mut UsdcSamples<'_>, t, mode| z(evaluate(file, &table, t, mode).unwrap());
        assert_eq!(at(&mut file, 1.0, linear), [0.0; 3], "on a sample");
        assert_eq!(at(&mut file, 2.0, linear), [2.0; 3], "halfway, linear");
        assert_eq!(at(&mut file, 2.5, held), [0.0; 3], "held: the sample before");
        assert_eq!(at(&mut file, -10.0, linear), [0.0; 3], "before the first: the first");
        assert_eq!(at(&mut file, 99.0, linear), [4.0; 3], "after the last: the last");
    }

    #[test]
    fn only_interpolable_arrays_of_one_length_are_interpolated() {
        let a = Value::Vec3dVec(vec![openusd::gf::Vec3d::from([0.0, 0.0, 0.0])]);
        let b = Value::Vec3dVec(vec![openusd::gf::Vec3d::from([2.0, 4.0, 8.0])]);
        let Some(Value::Vec3dVec(mid)) = lerp(&a, &b, 0.25) else { panic!("3-vector arrays interpolate") };
        assert_eq!((mid[0].x, mid[0].y, mid[0].z), (0.5, 1.0, 2.0));
        assert!(lerp(&a, &Value::Vec3dVec(Vec::new()), 0.5).is_none(), "other lengths are held");
        assert!(lerp(&Value::FloatVec(vec![0.0]), &Value::FloatVec(vec![1.0]), 0.5).is_none());
        assert!(is_empty_vec3(&Value::Vec3fVec(Vec::new())) && !is_empty_vec3(&a));
        assert!(clean(Value::ValueBlock).is_none() && clean(a).is_some());
    }

    #[test]
    fn a_hollowed_layer_is_found_by_any_spelling_of_its_path_and_only_for_its_specs() {
        let dir = TestDir::new("samples-hollowed");
        let file = crate_file(&dir);
        let hollowed = Hollowed::default();
        assert!(hollowed.is_empty());
        hollowed.record(&file, vec!["/M.points".into()]);
        assert!(!hollowed.is_empty());
        let dotted = dir.path(".").join("m.usdc");
        let canonical = file.canonicalize().unwrap();
        assert_eq!(hollowed.file_of(dotted.to_str().unwrap(), "/M.points"), Some(canonical));
        assert_eq!(hollowed.file_of(file.to_str().unwrap(), "/M.normals"), None, "a spec not left out");
        assert_eq!(hollowed.file_of(dir.path("other.usdc").to_str().unwrap(), "/M.points"), None);
    }

    #[test]
    fn a_stage_reading_the_layer_hollow_reads_the_same_points_as_a_full_read() {
        let dir = TestDir::new("samples-route");
        let file = crate_file(&dir);
        let root = dir.usda("root.usda", "(\n subLayers = [@./m.usdc@ (offset = 100; scale = 2)]\n)");
        let full = crate::input::read::open_with(&root, None).unwrap();
        let hollow = crate::input::read::open_with(&root, Some(0)).unwrap();
        assert!(hollow.reads_hollow() && !full.reads_hollow());
        let times = [102.0, 103.0, 104.0, 106.0, 200.0];
        let read = |input: &Input| input.read_vec3(&input.mesh("/M").unwrap(), "points", Some(&times)).unwrap();
        assert_eq!(read(&hollow), read(&full));
        assert_eq!(read(&hollow)[1][0][2], 1.0, "stage time 103 is layer time 1.5, a quarter of the way to 4");
        drop(file);
    }
}
