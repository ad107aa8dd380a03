//! The per-vertex update of one Jacobi iteration (docs/method.md §6–§8): the talk's displacement (`displacement`)
//! with the §13 stabilisations the settings select (rotation smoothing, the tangent surface mode, `stabilise`), and
//! the first pass of a two-pass iteration (each vertex's own rotation and Laplacian, for rotation smoothing and the
//! spoke transfer).

use crate::displacement::{Pass, blend, laplacian, pose_rotation_frame, surface_lift};
use crate::rest::{NO_CHART, NO_FRAME, Rest};
use crate::settings::{Settings, SurfaceMode};
use crate::stabilise::smoothing::{NO_ROTATION, smoothed_frame};
use crate::stabilise::spokes::star_rotation;
use crate::stabilise::tangent::tangent_update;
use crate::star::Star;
use crate::stencil::Stencils;
use glam::{DQuat, DVec3};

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

/// First pass of a smoothed iteration: vertex `i`'s own rotation `R_i = F_i F̂_iᵀ` ([`NO_ROTATION`] when it has
/// none) and its weighted Laplacian; `None` when the vertex does not move (frozen, no rest chart, no rest frame).
#[inline]
pub fn local_state(
    stencils: &Stencils,
    rest: &Rest,
    x: &[DVec3],
    i: usize,
    s: &Settings,
    star: &mut Star,
) -> Option<(DQuat, DVec3)> {
    if stencils.is_frozen(i) || rest.flags[i] & (NO_CHART | NO_FRAME) != 0 || !star.measure(stencils, x, i) {
        return None;
    }
    if s.transfer == crate::settings::Transfer::Spokes {
        let q = star_rotation(stencils, rest, x, i, star).unwrap_or(NO_ROTATION);
        return Some((q, laplacian(stencils, rest, i, s, star)));
    }
    let q = match pose_rotation_frame(stencils, rest, x, i, star) {
        // Unit to round-off (a product of unit quaternions); the smoothing pass normalises its mean.
        Some(m) => DQuat::from_mat3(&m) * rest.frames[i].conjugate(),
        None => NO_ROTATION,
    };
    Some((q, laplacian(stencils, rest, i, s, star)))
}
