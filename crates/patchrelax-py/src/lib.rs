//! Python bridge over the patchrelax core (PyO3 + numpy): the native module `patchrelax._native`, re-exported by
//! the pure-Python package in `python/patchrelax/` (which adds `patchrelax.usd`).
//!
//! Only conversion and error mapping live here: `(N, 3)` float32/float64 arrays are read in place (no copy when
//! C-contiguous), relaxed by the core with the GIL released, and returned as a new array of the same dtype; core
//! errors become `ValueError` with the core's one-line message.

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, Element, IntoPyArray, PyArrayLike1, PyArrayLike2, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use patchrelax::{Anchor, BoundaryWeights, Point, Rest, RotationMode, Settings, Stats, Stencils, SurfaceMode};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::sync::{Arc, Mutex};

/// Lock a mutex; a panic while it was held cannot leave the core inconsistent (it is rebuilt or read only).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn value_error(e: patchrelax::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Topology + rest points + the rest precompute made for `rest_settings`.
struct Core {
    stencils: Stencils,
    rest_points: Vec<[f64; 3]>,
    rest: Rest,
    rest_settings: Settings,
}

impl Core {
    /// Relax in place, rebuilding the rest precompute only when a setting it depends on changed.
    fn relax<P: Point>(&mut self, points: &mut [P], settings: &Settings) -> patchrelax::Result<Stats> {
        let r = &self.rest_settings;
        if (r.rotation_mode, r.anchor, r.boundary_weights)
            != (settings.rotation_mode, settings.anchor, settings.boundary_weights)
        {
            self.rest = Rest::new(&self.stencils, &self.rest_points, settings)?;
            self.rest_settings = settings.clone();
        }
        patchrelax::relax(&self.stencils, &self.rest, points, settings)
    }
}

/// Apply keyword settings onto `s`. Names are the core's in snake_case; enums are lower-case strings.
fn apply_settings(s: &mut Settings, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(kwargs) = kwargs else { return Ok(()) };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let text = || -> PyResult<String> {
            value
                .cast::<PyString>()
                .map(|v| v.to_string())
                .map_err(|_| PyTypeError::new_err(format!("{key} must be a string")))
        };
        let choice = |options: &str| PyValueError::new_err(format!("{key} must be one of {options}"));
        match key.as_str() {
            "iterations" => s.iterations = value.extract()?,
            "alpha" => s.alpha = value.extract()?,
            "surface_blend" => s.surface_blend = value.extract()?,
            "step" => s.step = value.extract()?,
            "pin_boundary" => s.pin_boundary = value.extract()?,
            "tolerance" => s.tolerance = value.extract()?,
            "mask" => s.mask = if value.is_none() { None } else { Some(mask_values(&value)?) },
            "rotation_mode" => {
                s.rotation_mode = match text()?.as_str() {
                    "frames" => RotationMode::Frames,
                    "fit" => RotationMode::Fit,
                    _ => return Err(choice("'frames', 'fit'")),
                }
            }
            "anchor" => {
                s.anchor = match text()?.as_str() {
                    "tangential" => Anchor::Tangential,
                    "first" => Anchor::First,
                    _ => return Err(choice("'tangential', 'first'")),
                }
            }
            "surface_mode" => {
                s.surface_mode = match text()?.as_str() {
                    "tangent" => SurfaceMode::Tangent,
                    "lift" => SurfaceMode::Lift,
                    _ => return Err(choice("'tangent', 'lift'")),
                }
            }
            "boundary_weights" => {
                s.boundary_weights = match text()?.as_str() {
                    "mirrored" => BoundaryWeights::Mirrored,
                    "halfdisk" => BoundaryWeights::HalfDisk,
                    _ => return Err(choice("'mirrored', 'halfdisk'")),
                }
            }
            other => return Err(PyTypeError::new_err(format!("unknown setting {other:?}"))),
        }
    }
    Ok(())
}

fn lower<T: names::Named>(v: T) -> &'static str {
    v.name()
}

/// Lower-case names of the enums, as `apply_settings` accepts them.
mod names {
    use patchrelax::{Anchor, BoundaryWeights, RotationMode, SurfaceMode};
    pub trait Named {
        fn name(self) -> &'static str;
    }
    impl Named for RotationMode {
        fn name(self) -> &'static str {
            match self {
                RotationMode::Frames => "frames",
                RotationMode::Fit => "fit",
            }
        }
    }
    impl Named for Anchor {
        fn name(self) -> &'static str {
            match self {
                Anchor::Tangential => "tangential",
                Anchor::First => "first",
            }
        }
    }
    impl Named for SurfaceMode {
        fn name(self) -> &'static str {
            match self {
                SurfaceMode::Tangent => "tangent",
                SurfaceMode::Lift => "lift",
            }
        }
    }
    impl Named for BoundaryWeights {
        fn name(self) -> &'static str {
            match self {
                BoundaryWeights::Mirrored => "mirrored",
                BoundaryWeights::HalfDisk => "halfdisk",
            }
        }
    }
}

/// `value` as a numpy array (`numpy.asarray`), with its shape and dtype for messages.
fn as_array<'py>(value: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, Vec<usize>, String)> {
    let array = value.py().import("numpy")?.call_method1("asarray", (value,))?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    let dtype: String = array.getattr("dtype")?.str()?.extract()?;
    Ok((array, shape, dtype))
}

/// A per-point mask: one number per point, 1-D.
fn mask_values(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (array, shape, dtype) = as_array(value)?;
    if shape.len() != 1 {
        return Err(PyValueError::new_err(format!(
            "mask must be a 1-D array with one value per point, got an array of shape {shape:?}"
        )));
    }
    let mask: PyArrayLike1<'_, f64, AllowTypeChange> = array
        .extract()
        .map_err(|_| PyValueError::new_err(format!("mask must be an array of numbers, got dtype {dtype}")))?;
    Ok(mask.as_array().to_vec())
}

/// Face vertex counts or indices (`name`): a 1-D array of integers (any integer dtype, or a list of ints), each
/// within int32. Floats are refused (a float index such as 14.7 would silently become 14), and so is any entry
/// outside int32 (an int64 of 2³² + 15 would wrap to 15); the message names the first bad entry.
fn int32_array(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<i32>> {
    if !value.hasattr("dtype")? {
        // A list or other sequence: checked item by item (numpy would turn ints beyond int64 into floats).
        return int32_items(name, value);
    }
    let (array, shape, dtype) = as_array(value)?;
    if shape.len() != 1 {
        return Err(PyValueError::new_err(format!("{name} must be a 1-D array of integers, got shape {shape:?}")));
    }
    if shape[0] == 0 {
        return Ok(Vec::new());
    }
    let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
    match kind.as_str() {
        "i" | "u" => {}
        "O" => return int32_items(name, &array.call_method0("tolist")?),
        _ => {
            let np = value.py().import("numpy")?;
            let fractional = match kind.as_str() {
                "f" => np.call_method1(
                    "flatnonzero",
                    (np.call_method1("not_equal", (&array, np.call_method1("round", (&array,))?))?,),
                )?,
                _ => np.call_method1("zeros", (0,))?,
            };
            let first = fractional;
            let example = if first.len()? > 0 {
                let k: usize = first.get_item(0)?.extract()?;
                format!("; e.g. {name}[{k}] = {}", array.get_item(k)?.repr()?)
            } else {
                String::new()
            };
            return Err(PyValueError::new_err(format!(
                "{name} must be an array of integers, got dtype {dtype}{example} (cast explicitly if intended)"
            )));
        }
    }
    let np = value.py().import("numpy")?;
    let low = array.rich_compare(i32::MIN as i64, pyo3::basic::CompareOp::Lt)?;
    let high = array.rich_compare(i32::MAX as i64, pyo3::basic::CompareOp::Gt)?;
    let bad = np.call_method1("flatnonzero", (np.call_method1("logical_or", (low, high))?,))?;
    if bad.len()? > 0 {
        let k: usize = bad.get_item(0)?.extract()?;
        let v = array.get_item(k)?.str()?;
        return Err(PyValueError::new_err(format!(
            "{name}[{k}] = {v} is outside int32 [-2147483648, 2147483647] ({dtype} array)"
        )));
    }
    let narrow = array.call_method1("astype", ("int32",))?;
    let ints: PyReadonlyArray1<'_, i32> = narrow.extract()?;
    Ok(ints.as_array().to_vec())
}

/// The items of a sequence as int32, each an integer (a Python int or anything with `__index__`, not a bool or a
/// float) within int32.
fn int32_items(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<i32>> {
    let mut out = Vec::new();
    let items = value
        .try_iter()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a 1-D array or sequence of integers")))?;
    for (k, item) in items.enumerate() {
        let item = item?;
        let integer = !item.is_instance_of::<pyo3::types::PyBool>()
            && !item.is_instance_of::<pyo3::types::PyFloat>()
            && item.hasattr("__index__")?;
        if !integer {
            return Err(PyValueError::new_err(format!("{name}[{k}] = {} is not an integer", item.repr()?)));
        }
        let v = item.call_method0("__index__")?;
        out.push(v.extract::<i32>().map_err(|_| {
            PyValueError::new_err(format!("{name}[{k}] = {v} is outside int32 [-2147483648, 2147483647]"))
        })?);
    }
    Ok(out)
}

/// Points of an `(N, 3)` array as xyz triples: borrowed when C-contiguous, copied otherwise.
fn triples<T: Element + Copy>(array: &PyReadonlyArray2<'_, T>) -> PyResult<Vec<[T; 3]>> {
    let shape = array.shape();
    if shape[1] != 3 {
        return Err(PyValueError::new_err(format!("points must have shape (N, 3), got {shape:?}")));
    }
    // `as_slice` also accepts Fortran order, whose memory is not xyz triples: only C order is read in place.
    Ok(match array.as_slice() {
        Ok(flat) if array.is_c_contiguous() => flat.as_chunks::<3>().0.to_vec(),
        _ => array.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect(),
    })
}

/// Rest points as f64 from a float32 or float64 (or any numeric array-like) `(N, 3)` input.
fn rest_points(rest: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    if let Ok(a) = rest.extract::<PyReadonlyArray2<'_, f32>>() {
        return Ok(triples(&a)?.into_iter().map(|p| p.map(f64::from)).collect());
    }
    let a: PyArrayLike2<'_, f64, AllowTypeChange> =
        rest.extract().map_err(|_| PyValueError::new_err("rest must be an (N, 3) array of numbers"))?;
    triples(&a)
}

/// Relaxes poses of one mesh against its rest pose: `Relaxer(counts, indices, rest, **settings)`, then
/// `relaxer.relax(points, **overrides)` per frame. Settings: iterations, alpha, surface_blend, step,
/// pin_boundary, rotation_mode ('frames'|'fit'), anchor ('tangential'|'first'), surface_mode ('tangent'|'lift'),
/// boundary_weights ('mirrored'|'halfdisk'), tolerance (float or None), mask (per-point array or None).
///
/// One Relaxer may be used from several threads: calls run one at a time (each with the GIL released), so
/// threads relaxing different frames with one relaxer get the same answers as one thread would.
#[pyclass(module = "patchrelax", frozen)]
struct Relaxer {
    core: Arc<Mutex<Core>>,
    stats: Arc<Mutex<Stats>>,
    point_count: usize,
    settings: Settings,
}

#[pymethods]
impl Relaxer {
    #[new]
    #[pyo3(signature = (counts, indices, rest, **settings))]
    fn new(
        py: Python<'_>,
        counts: &Bound<'_, PyAny>,
        indices: &Bound<'_, PyAny>,
        rest: &Bound<'_, PyAny>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut s = Settings::default();
        apply_settings(&mut s, settings)?;
        let rest_points = rest_points(rest)?;
        let counts = int32_array("counts", counts)?;
        let indices = int32_array("indices", indices)?;
        let core = py
            .detach(|| {
                let stencils = Stencils::from_polygons(&counts, &indices, rest_points.len())?;
                s.validate(stencils.len())?;
                let rest = Rest::new(&stencils, &rest_points, &s)?;
                Ok(Core { stencils, rest_points, rest, rest_settings: s.clone() })
            })
            .map_err(value_error)?;
        let point_count = core.stencils.len();
        let (core, stats) = (Arc::new(Mutex::new(core)), Arc::new(Mutex::new(Stats::default())));
        Ok(Relaxer { core, stats, point_count, settings: s })
    }

    /// Relax `points` (`(N, 3)` float32 or float64; other numbers are taken as float64) and return the relaxed
    /// points as a new array of the same dtype. Keyword settings override the relaxer's for this call only.
    #[pyo3(signature = (points, **overrides))]
    fn relax<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        overrides: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut settings = self.settings.clone();
        apply_settings(&mut settings, overrides)?;
        if let Ok(a) = points.extract::<PyReadonlyArray2<'py, f32>>() {
            let out = self.run(py, triples(&a)?, &settings)?;
            return Ok(out.into_pyarray(py).into_any());
        }
        let a: PyArrayLike2<'py, f64, AllowTypeChange> =
            points.extract().map_err(|_| PyValueError::new_err("points must be an (N, 3) array of numbers"))?;
        let out = self.run(py, triples(&a)?, &settings)?;
        Ok(out.into_pyarray(py).into_any())
    }

    /// Number of mesh points.
    #[getter]
    fn point_count(&self) -> usize {
        self.point_count
    }

    /// The relaxer's settings as a dict of keyword arguments.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.settings;
        let d = PyDict::new(py);
        d.set_item("iterations", s.iterations)?;
        d.set_item("alpha", s.alpha)?;
        d.set_item("surface_blend", s.surface_blend)?;
        d.set_item("step", s.step)?;
        d.set_item("pin_boundary", s.pin_boundary)?;
        d.set_item("rotation_mode", lower(s.rotation_mode))?;
        d.set_item("anchor", lower(s.anchor))?;
        d.set_item("surface_mode", lower(s.surface_mode))?;
        d.set_item("boundary_weights", lower(s.boundary_weights))?;
        d.set_item("tolerance", s.tolerance)?;
        d.set_item("mask", s.mask.clone())?;
        Ok(d)
    }

    /// Statistics of the last `relax` call: iterations, last_step, converged, frozen_vertices, skipped_updates.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let stats = *lock(&self.stats);
        let d = PyDict::new(py);
        d.set_item("iterations", stats.iterations)?;
        d.set_item("last_step", stats.last_step)?;
        d.set_item("converged", stats.converged)?;
        d.set_item("frozen_vertices", stats.frozen_vertices)?;
        d.set_item("skipped_updates", stats.skipped_updates)?;
        Ok(d)
    }
}

impl Relaxer {
    /// Relax on a worker thread with the GIL released, honouring Ctrl-C; the result as an `(N, 3)` array.
    fn run<T>(&self, py: Python<'_>, mut points: Vec<[T; 3]>, settings: &Settings) -> PyResult<Array2<T>>
    where
        T: Element + Copy + Send + 'static,
        [T; 3]: Point,
    {
        // The relaxation runs on its own thread while this one, GIL released, waits in slices of POLL and checks
        // for signals between them: Ctrl-C raises KeyboardInterrupt within a slice instead of after the whole
        // run. An abandoned run finishes in the background (the core has no cancellation point) and its result
        // is dropped; the next call waits for it on the core's lock, which is always taken without the GIL.
        const POLL: std::time::Duration = std::time::Duration::from_millis(50);
        let (core, stats, settings) = (Arc::clone(&self.core), Arc::clone(&self.stats), settings.clone());
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("patchrelax-relax".into())
            .spawn(move || {
                let result = lock(&core).relax(&mut points, &settings).map(|s| {
                    *lock(&stats) = s;
                    points
                });
                let _ = tx.send(result);
            })
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("cannot start the relax thread: {e}")))?;
        let mut rx = rx;
        let points = loop {
            let (received, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
            rx = back;
            match received {
                Ok(result) => break result.map_err(value_error)?,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(pyo3::exceptions::PyRuntimeError::new_err("the relax thread panicked"));
                }
            }
        };
        let n = points.len();
        Ok(Array2::from_shape_vec((n, 3), points.into_flattened()).expect("n × 3 elements"))
    }
}

/// The native half of the `patchrelax` Python package.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Relaxer>()?;
    Ok(())
}
