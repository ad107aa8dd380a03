//! Lighting: polygon normals (Newell's method) and two-sided Lambert shading with a
//! camera-attached key light ("headlight", tilted slightly up and to the left) plus ambient.

use crate::camera::Camera;
use crate::vecmath::{add_scaled, dot, normalize};

const AMBIENT: f64 = 0.3;
const DIFFUSE: f64 = 0.7;

/// Newell normal of a polygon (the core's definition): its direction is the polygon's
/// normal and its length twice its area, so summing these over faces gives
/// area-weighted vertex normals.
pub(crate) fn newell_normal(corners: &[[f64; 3]]) -> [f64; 3] {
    patchrelax::polygon::newell_normal(corners.iter().map(|&c| glam::DVec3::from_array(c))).to_array()
}

/// Unit direction towards the light: from the viewer, a little above and to the left.
pub(crate) fn light_direction(camera: &Camera) -> [f64; 3] {
    let towards_eye = camera.forward.map(|c| -c);
    let dir = add_scaled(add_scaled(towards_eye, camera.up, 0.35), camera.right, -0.25);
    normalize(dir).unwrap_or(towards_eye)
}

/// Brightness factor in `AMBIENT..=1` for a (not necessarily unit) normal, lit from
/// both sides; a degenerate normal gets a mid value.
pub(crate) fn lambert(normal: [f64; 3], light: [f64; 3]) -> f64 {
    match normalize(normal) {
        Some(n) => AMBIENT + DIFFUSE * dot(n, light).abs().min(1.0),
        None => AMBIENT + 0.5 * DIFFUSE,
    }
}

/// `color` scaled by a brightness factor.
pub(crate) fn apply(color: [u8; 3], brightness: f64) -> [u8; 3] {
    let b = if brightness.is_finite() { brightness.clamp(0.0, 1.0) } else { 1.0 };
    color.map(|c| (f64::from(c) * b).round() as u8)
}
