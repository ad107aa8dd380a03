//! The per-vertex update of one Jacobi iteration (docs/method.md §6–§8): the talk's displacement (`displacement`)
//! with the §13 stabilisations the settings select (rotation smoothing, the tangent surface mode, `stabilise`).

use crate::displacement::{Pass, blend, laplacian, pose_rotation_frame, surface_lift};
use crate::rest::{NO_CHART, NO_FRAME, Rest};
use crate::settings::{Settings, SurfaceMode};
use crate::stabilise::smoothing::smoothed_frame;
use crate::stabilise::tangent::tangent_update;
use crate::star::Star;
use crate::stencil::Stencils;
use glam::DVec3;

/// New position of vertex `i` before the mask is applied, or `None` when the vertex does not move this iteration
/// (frozen star, no rest chart, or — when α ≠ 0 — no pose frame, A29). Measures the star; with rotation smoothing
/// `pass.rotations` holds this iteration's rotations.
#[inline]
pub fn update(stencils: &Stencils, rest: &Rest, pass: &Pass, i: usize, s: &Settings, star: &mut Star) -> Option<DVec3> {
    let x = pass.x;
    if stencils.is_frozen(i) || rest.flags[i] & NO_CHART != 0 || !star.measure(stencils, x, i) {
        return None;
    }
    let rotate = s.alpha != 0.0;
    if rotate && rest.flags[i] & NO_FRAME != 0 {
        return None;
    }
    let base = laplacian(stencils, rest, i, s, star);
    // R_i as a matrix applied to rest-frame coordinates: R F̂ (so R v̂ = (R F̂) v̂_local).
    let rotated_frame = match (rotate, pass.rotations.is_empty()) {
        (false, _) => None,
        (true, true) => Some(pose_rotation_frame(stencils, rest, x, i, star)?),
        (true, false) => Some(smoothed_frame(stencils, rest, pass.rotations, i)?),
    };
    if s.surface_blend == 0.0 || s.surface_mode == SurfaceMode::Tangent {
        return Some(tangent_update(rest, pass, i, s, base, rotated_frame));
    }
    let xi = x[i];
    let x3 = xi + s.step * (base - s.alpha * rotated_frame.map_or(DVec3::ZERO, |m| m * rest.offset[i]));
    let w = rest.transfer_weights(stencils, i);
    let literal = rest.half_disk_weights(stencils, i);
    let xs = surface_lift(stencils, rest, i, s, star, w, literal, stencils.is_boundary(i));
    Some(blend(xi, x3, xs, s.surface_blend))
}
