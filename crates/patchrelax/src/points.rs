//! Conversion of caller points (f32 or f64) to the core's f64 vectors, with validation (finite, right count).

use crate::error::{Error, Result};
use glam::DVec3;

/// Convert and validate a points array: one per mesh point, every coordinate finite.
pub fn check_points<P: Point>(what: &'static str, points: &[P], expected: usize) -> Result<Vec<DVec3>> {
    if points.len() != expected {
        return Err(Error::PointCountMismatch { what, expected, got: points.len() });
    }
    let out: Vec<DVec3> = points.iter().map(|&p| p.to_dvec3()).collect();
    if let Some((vertex, p)) = out.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(Error::NonFinite { what, vertex, x: p.x, y: p.y, z: p.z });
    }
    Ok(out)
}

/// Write f64 results back into the caller's points (rounding to the caller's precision).
pub fn write_points<P: Point>(points: &mut [P], values: &[DVec3]) {
    for (p, q) in points.iter_mut().zip(values) {
        *p = P::from_dvec3(*q);
    }
}

/// A point type the core accepts: `[f32; 3]`, `[f64; 3]`, `glam::Vec3`, `glam::DVec3`.
pub trait Point: Copy + Send + Sync {
    /// To f64.
    fn to_dvec3(self) -> DVec3;
    /// From f64 (rounding to the caller's precision).
    fn from_dvec3(p: DVec3) -> Self;
}

impl Point for [f32; 3] {
    fn to_dvec3(self) -> DVec3 {
        DVec3::new(self[0] as f64, self[1] as f64, self[2] as f64)
    }
    fn from_dvec3(p: DVec3) -> Self {
        [p.x as f32, p.y as f32, p.z as f32]
    }
}

impl Point for [f64; 3] {
    fn to_dvec3(self) -> DVec3 {
        DVec3::from_array(self)
    }
    fn from_dvec3(p: DVec3) -> Self {
        p.to_array()
    }
}

impl Point for DVec3 {
    fn to_dvec3(self) -> DVec3 {
        self
    }
    fn from_dvec3(p: DVec3) -> Self {
        p
    }
}

impl Point for glam::Vec3 {
    fn to_dvec3(self) -> DVec3 {
        self.as_dvec3()
    }
    fn from_dvec3(p: DVec3) -> Self {
        p.as_vec3()
    }
}
