//! Python bridge over the patchrelax core (PyO3 + numpy): the native module `patchrelax._native`, re-exported by
//! the pure-Python package in `python/patchrelax/` (which adds `patchrelax.usd`).
//!
//! Only conversion and error mapping live here: `(N, 3)` float32/float64 arrays are read in place (no copy when
//! C-contiguous), relaxed by the core with the GIL released, and returned as a new array of the same dtype; core
//! errors become `ValueError` with the core's one-line message.

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, Element, IntoPyArray, PyArrayLike1, PyArrayLike2, PyReadonlyArray2, PyUntypedArrayMethods,
};
use patchrelax::{Named, Point, Rest, RestSettings, Settings, Stats, Stencils};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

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

/// The value of an enum keyword from the core's name table, or a `ValueError` listing the names.
fn named<T: Named>(key: &str, value: &Bound<'_, PyAny>) -> PyResult<T> {
    let text: String = value
        .cast::<PyString>()
        .map(|v| v.to_string())
        .map_err(|_| PyTypeError::new_err(format!("{key} must be a string")))?;
    T::parse(&text).ok_or_else(|| PyValueError::new_err(format!("{key} must be one of {}", T::choices())))
}

/// Apply keyword settings onto the rest settings `r` and the per-run settings `s`. Names are the core's in
/// snake_case; enums are the core's lower-case names.
fn apply_settings(r: &mut RestSettings, s: &mut Settings, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(kwargs) = kwargs else { return Ok(()) };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        match key.as_str() {
            "iterations" => s.iterations = value.extract()?,
            "alpha" => s.alpha = value.extract()?,
            "surface_blend" => s.surface_blend = value.extract()?,
            "step" => s.step = value.extract()?,
            "pin_boundary" => s.pin_boundary = value.extract()?,
            "tolerance" => s.tolerance = value.extract()?,
            "mask" => {
                s.mask = if value.is_none() {
                    None
                } else {
                    let mask: PyArrayLike1<f64, AllowTypeChange> = value.extract()?;
                    Some(mask.as_array().to_vec())
                }
            }
            "rotation_mode" => r.rotation_mode = named(&key, &value)?,
            "anchor" => r.anchor = named(&key, &value)?,
            "surface_mode" => s.surface_mode = named(&key, &value)?,
            "boundary_weights" => r.boundary_weights = named(&key, &value)?,
            other => return Err(PyTypeError::new_err(format!("unknown setting {other:?}"))),
        }
    }
    Ok(())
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
#[pyclass(module = "patchrelax")]
struct Relaxer {
    core: Core,
    rest_settings: RestSettings,
    settings: Settings,
    stats: Stats,
}

#[pymethods]
impl Relaxer {
    #[new]
    #[pyo3(signature = (counts, indices, rest, **settings))]
    fn new(
        py: Python<'_>,
        counts: PyArrayLike1<'_, i32, AllowTypeChange>,
        indices: PyArrayLike1<'_, i32, AllowTypeChange>,
        rest: &Bound<'_, PyAny>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (mut r, mut s) = (RestSettings::default(), Settings::default());
        apply_settings(&mut r, &mut s, settings)?;
        let rest_points = rest_points(rest)?;
        let counts = counts.as_array().to_vec();
        let indices = indices.as_array().to_vec();
        let core = py
            .detach(|| {
                let stencils = Stencils::from_polygons(&counts, &indices, rest_points.len())?;
                s.validate(stencils.len())?;
                let rest = Rest::new(&stencils, &rest_points, &r)?;
                Ok(Core { stencils, rest_points, rest })
            })
            .map_err(value_error)?;
        Ok(Relaxer { core, rest_settings: r, settings: s, stats: Stats::default() })
    }

    /// Relax `points` (`(N, 3)` float32 or float64; other numbers are taken as float64) and return the relaxed
    /// points as a new array of the same dtype. Keyword settings override the relaxer's for this call only.
    #[pyo3(signature = (points, **overrides))]
    fn relax<'py>(
        &mut self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        overrides: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (mut rest_settings, mut settings) = (self.rest_settings, self.settings.clone());
        apply_settings(&mut rest_settings, &mut settings, overrides)?;
        if let Ok(a) = points.extract::<PyReadonlyArray2<'py, f32>>() {
            let out = self.run(py, triples(&a)?, &rest_settings, &settings)?;
            return Ok(out.into_pyarray(py).into_any());
        }
        let a: PyArrayLike2<'py, f64, AllowTypeChange> =
            points.extract().map_err(|_| PyValueError::new_err("points must be an (N, 3) array of numbers"))?;
        let out = self.run(py, triples(&a)?, &rest_settings, &settings)?;
        Ok(out.into_pyarray(py).into_any())
    }

    /// Number of mesh points.
    #[getter]
    fn point_count(&self) -> usize {
        self.core.stencils.len()
    }

    /// The relaxer's settings as a dict of keyword arguments.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (r, s) = (&self.rest_settings, &self.settings);
        let d = PyDict::new(py);
        d.set_item("iterations", s.iterations)?;
        d.set_item("alpha", s.alpha)?;
        d.set_item("surface_blend", s.surface_blend)?;
        d.set_item("step", s.step)?;
        d.set_item("pin_boundary", s.pin_boundary)?;
        d.set_item("rotation_mode", r.rotation_mode.name())?;
        d.set_item("anchor", r.anchor.name())?;
        d.set_item("surface_mode", s.surface_mode.name())?;
        d.set_item("boundary_weights", r.boundary_weights.name())?;
        d.set_item("tolerance", s.tolerance)?;
        d.set_item("mask", s.mask.clone())?;
        Ok(d)
    }

    /// Statistics of the last `relax` call: iterations, last_step, converged, frozen_vertices, skipped_updates.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("iterations", self.stats.iterations)?;
        d.set_item("last_step", self.stats.last_step)?;
        d.set_item("converged", self.stats.converged)?;
        d.set_item("frozen_vertices", self.stats.frozen_vertices)?;
        d.set_item("skipped_updates", self.stats.skipped_updates)?;
        Ok(d)
    }
}

impl Relaxer {
    /// Relax with the GIL released; the result as an `(N, 3)` array.
    fn run<T>(
        &mut self,
        py: Python<'_>,
        mut points: Vec<[T; 3]>,
        rest: &RestSettings,
        settings: &Settings,
    ) -> PyResult<Array2<T>>
    where
        T: Element + Copy + Send,
        [T; 3]: Point,
    {
        let core = &mut self.core;
        let stats = py.detach(|| core.relax(&mut points, rest, settings)).map_err(value_error)?;
        self.stats = stats;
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
