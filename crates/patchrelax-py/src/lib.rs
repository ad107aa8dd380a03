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
use patchrelax::settings::table::{self, Kind, OPTIONAL, TABLE, Value, front};
use patchrelax::{Point, Rest, RestSettings, Settings, Stats, Stencils};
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

/// Topology + rest points + the rest precompute (which knows the rest settings it was built with).
struct Core {
    stencils: Stencils,
    rest_points: Vec<[f64; 3]>,
    rest: Rest,
}

impl Core {
    /// Relax in place, rebuilding the rest precompute only when other rest settings are asked for.
    fn relax<P: Point>(&mut self, points: &mut [P], rest: &RestSettings, s: &Settings) -> patchrelax::Result<Stats> {
        if self.rest.settings() != *rest {
            self.rest = Rest::new(&self.stencils, &self.rest_points, rest)?;
        }
        patchrelax::relax(&self.stencils, &self.rest, points, s)
    }
}

/// The settings keywords give, as the table's values (the keyword is the table's snake_case name, enums are the
/// core's lower-case names, `None` is off for the optional numbers), and the mask when one is given (`Some(None)`:
/// `mask=None`). A per-call `literal` is refused: the constructor's decides the base of every call.
type Given = (Vec<(&'static str, Value)>, Option<Option<Vec<f64>>>);

fn given(kwargs: Option<&Bound<'_, PyDict>>, per_call: bool) -> PyResult<Given> {
    let (mut values, mut mask) = (Vec::new(), None);
    let Some(kwargs) = kwargs else { return Ok((values, mask)) };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        if key == "mask" {
            mask = Some(if value.is_none() { None } else { Some(mask_values(&value)?) });
            continue;
        }
        let row = TABLE
            .iter()
            .find(|r| r.in_front(front::PYTHON) && r.snake == key && !(per_call && r.name == "literal"))
            .ok_or_else(|| PyTypeError::new_err(format!("unknown setting {key:?}")))?;
        let v = match row.kind {
            Kind::Count => Value::Count(value.extract()?),
            Kind::Number if value.is_none() && OPTIONAL.contains(&row.name) => Value::Number(0.0),
            Kind::Number => Value::Number(value.extract()?),
            Kind::Bool => Value::Bool(value.extract()?),
            Kind::Name(names) => {
                let text: String = value
                    .cast::<PyString>()
                    .map(|v| v.to_string())
                    .map_err(|_| PyTypeError::new_err(format!("{key} must be a string")))?;
                row.parse(&text).map_err(|_| {
                    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
                    PyValueError::new_err(format!("{key} must be one of {}", quoted.join(", ")))
                })?
            }
            Kind::Text | Kind::Path => Value::Text(value.extract()?),
        };
        values.push((row.name, v));
    }
    Ok((values, mask))
}

/// The core settings of `values` on the base of the mode (`table::resolve`, as every front end), with `mask`.
fn resolved(
    literal: bool,
    values: Vec<(&'static str, Value)>,
    mask: Option<Vec<f64>>,
) -> PyResult<(RestSettings, Settings)> {
    let (r, s) = table::resolve(literal, values).map_err(PyValueError::new_err)?;
    Ok((r, Settings { mask, ..s }))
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
/// `relaxer.relax(points, **overrides)` per frame. Settings: the core settings table's Python keywords
/// (`patchrelax::settings::table`: iterations, alpha, surface_blend, step, pin_boundary, rotation_mode, ...,
/// hold_rigid, anchor, surface_mode; enums by the core's names; tolerance and max_face_turn are off at 0 or None)
/// and mask (per-point array or None); `literal=True` (constructor only) starts from the talk's method.
///
/// One Relaxer may be used from several threads: calls run one at a time (each with the GIL released), so
/// threads relaxing different frames with one relaxer get the same answers as one thread would.
#[pyclass(module = "patchrelax", frozen)]
struct Relaxer {
    core: Arc<Mutex<Core>>,
    stats: Arc<Mutex<Stats>>,
    point_count: usize,
    /// The constructor's `literal`, the base of every call.
    literal: bool,
    /// The constructor's settings, under each call's.
    given: Vec<(&'static str, Value)>,
    rest_settings: RestSettings,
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
        // `literal=True` starts from the talk's method (as the CLI's --literal and C++'s `literal`); the other
        // keywords then apply on top of it, in any order.
        let literal = match settings.map(|d| d.get_item("literal")).transpose()?.flatten() {
            Some(v) => v.extract::<bool>()?,
            None => false,
        };
        let (given, mask) = given(settings, false)?;
        let (r, s) = resolved(literal, given.clone(), mask.flatten())?;
        let rest_points = rest_points(rest)?;
        let counts = int32_array("counts", counts)?;
        let indices = int32_array("indices", indices)?;
        let core = py
            .detach(|| {
                let stencils = Stencils::from_polygons(&counts, &indices, rest_points.len())?;
                s.validate(stencils.len())?;
                let rest = Rest::new(&stencils, &rest_points, &r)?;
                Ok(Core { stencils, rest_points, rest })
            })
            .map_err(value_error)?;
        let point_count = core.stencils.len();
        let (core, stats) = (Arc::new(Mutex::new(core)), Arc::new(Mutex::new(Stats::default())));
        Ok(Relaxer { core, stats, point_count, literal, given, rest_settings: r, settings: s })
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
        let (call, mask) = given(overrides, true)?;
        let (rest_settings, settings) = if call.is_empty() && mask.is_none() {
            (self.rest_settings, self.settings.clone())
        } else {
            let values = self.given.iter().cloned().chain(call).collect();
            resolved(self.literal, values, mask.unwrap_or_else(|| self.settings.mask.clone()))?
        };
        if let Ok(a) = points.extract::<PyReadonlyArray2<'py, f32>>() {
            let out = self.run(py, triples(&a)?, rest_settings, &settings)?;
            return Ok(out.into_pyarray(py).into_any());
        }
        let a: PyArrayLike2<'py, f64, AllowTypeChange> =
            points.extract().map_err(|_| PyValueError::new_err("points must be an (N, 3) array of numbers"))?;
        let out = self.run(py, triples(&a)?, rest_settings, &settings)?;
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
        let (r, s) = (&self.rest_settings, &self.settings);
        let d = PyDict::new(py);
        for row in TABLE.iter().filter(|r| r.in_front(front::PYTHON)) {
            match table::get(r, s, row.name) {
                None => d.set_item(row.snake, self.literal)?, // `literal`, the one keyword that is not a core field
                Some(Value::Number(x)) if x == 0.0 && OPTIONAL.contains(&row.name) => {
                    d.set_item(row.snake, py.None())?
                }
                Some(Value::Count(n)) => d.set_item(row.snake, n)?,
                Some(Value::Number(x)) => d.set_item(row.snake, x)?,
                Some(Value::Bool(b)) => d.set_item(row.snake, b)?,
                Some(Value::Name(n)) => d.set_item(row.snake, n)?,
                Some(Value::Text(t)) => d.set_item(row.snake, t)?,
            }
        }
        d.set_item("mask", s.mask.clone())?;
        Ok(d)
    }

    /// Statistics of the last `relax` call: iterations, last_step, converged, frozen_vertices, skipped_updates,
    /// diverged.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let stats = *lock(&self.stats);
        let d = PyDict::new(py);
        d.set_item("iterations", stats.iterations)?;
        d.set_item("last_step", stats.last_step)?;
        d.set_item("converged", stats.converged)?;
        d.set_item("frozen_vertices", stats.frozen_vertices)?;
        d.set_item("skipped_updates", stats.skipped_updates)?;
        d.set_item("diverged", stats.diverged)?;
        Ok(d)
    }
}

impl Relaxer {
    /// Relax on a worker thread with the GIL released, honouring Ctrl-C; the result as an `(N, 3)` array.
    fn run<T>(
        &self,
        py: Python<'_>,
        mut points: Vec<[T; 3]>,
        rest_settings: RestSettings,
        settings: &Settings,
    ) -> PyResult<Array2<T>>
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
                let result = lock(&core).relax(&mut points, &rest_settings, &settings).map(|s| {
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

/// float32 `(N, 3)` points from any numeric array-like.
fn points_f32(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<[f32; 3]>> {
    let a: PyArrayLike2<'_, f32, AllowTypeChange> =
        value.extract().map_err(|_| PyValueError::new_err(format!("{name} must be an (N, 3) array of numbers")))?;
    triples(&a)
}

fn into_array(py: Python<'_>, rows: Vec<[f32; 3]>) -> Bound<'_, numpy::PyArray2<f32>> {
    let n = rows.len();
    Array2::from_shape_vec((n, 3), rows.into_flattened()).expect("n × 3 elements").into_pyarray(py)
}

/// `normals(counts, indices, points, interpolation, authored=None, left_handed=False)`: the normals the USD
/// processor writes for relaxed `points` (the core's `patchrelax::normals`): `interpolation` is a UsdGeom token;
/// for faceVarying and uniform, `authored` (the input's values, expanded to one per face-corner or face) keeps
/// their smoothing groups. Returns a float32 `(M, 3)` array.
#[pyfunction]
#[pyo3(signature = (counts, indices, points, interpolation, authored=None, left_handed=false))]
fn normals<'py>(
    py: Python<'py>,
    counts: &Bound<'py, PyAny>,
    indices: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    interpolation: &str,
    authored: Option<&Bound<'py, PyAny>>,
    left_handed: bool,
) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    use patchrelax::normals::{Interpolation, SmoothingGroups, grouped_normals};
    let (counts, indices) = (int32_array("counts", counts)?, int32_array("indices", indices)?);
    let points = points_f32("points", points)?;
    let interp = Interpolation::parse(interpolation).ok_or_else(|| {
        PyValueError::new_err(format!(
            "interpolation must be one of constant, uniform, varying, vertex, faceVarying; got {interpolation:?}"
        ))
    })?;
    let groups = match authored {
        Some(a) => SmoothingGroups::new(&counts, &indices, interp, &points_f32("authored", a)?),
        None => None,
    };
    let out = py.detach(|| match &groups {
        Some(g) => grouped_normals(&counts, &indices, left_handed, &points, g),
        None => patchrelax::normals::normals(&counts, &indices, left_handed, &points, interp),
    });
    Ok(into_array(py, out))
}

/// `extent(points)`: the `[min, max]` box the USD processor writes, as a float32 `(2, 3)` array.
#[pyfunction]
fn extent<'py>(py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArray2<f32>>> {
    let box_ = patchrelax::normals::extent(&points_f32("points", points)?);
    Ok(into_array(py, box_.to_vec()))
}

/// The native half of the `patchrelax` Python package.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Relaxer>()?;
    // The keywords of the core's settings table: (keyword, kind, names of an enum's values).
    let settings: Vec<(&str, &str, Vec<&str>)> = TABLE
        .iter()
        .filter(|r| r.in_front(front::PYTHON))
        .map(|r| match r.kind {
            Kind::Count => (r.snake, "count", Vec::new()),
            Kind::Number => (r.snake, "number", Vec::new()),
            Kind::Bool => (r.snake, "bool", Vec::new()),
            Kind::Name(names) => (r.snake, "name", names.iter().collect()),
            Kind::Text | Kind::Path => (r.snake, "text", Vec::new()),
        })
        .collect();
    m.add("SETTINGS", settings)?;
    m.add_function(wrap_pyfunction!(normals, m)?)?;
    m.add_function(wrap_pyfunction!(extent, m)?)?;
    Ok(())
}
