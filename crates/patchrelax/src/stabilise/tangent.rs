//! §13 fix for the surface-constrained mode (table rows β = 0.8 and β = 1, every mesh; the held-out human's hands):
//! the tangent surface mode. The literal Lift (§7) is neutral along the normal, so on curved meshes the surface
//! drifts with K; instead each vertex's total motion is kept in the tangent plane it had in the input pose, with a
//! `(1 − β)` share of its motion along the normal: the 3D iteration runs, and its result `x̃` is mapped to
//! `x₀ + (I − β n₀n₀ᵀ)(x̃ − x₀)`.
//!
//! Damping each *step* along the normal instead (`x ← x + τ (I − β n₀n₀ᵀ) d`, this mode until 0.x) has the same
//! fixed point, but `d` is not a symmetric operator and the damping can push a soft mode out of the unit circle:
//! on the pawn's open base (free boundary, β 0.7–0.9) an axial stretch grew by ≈ 0.5 % per iteration, from 1e-4
//! noise as from 0.05, to 0.94 mean edges after 1000 iterations and 9 after 4000. Mapping the motion of a stable
//! iteration is stable for every K and equal to the per-step damping after one iteration.

use crate::displacement::{Pass, blend};
use crate::rest::Rest;
use crate::settings::Settings;
use glam::{DMat3, DVec3};

/// Exponent `k` of the tangent surface mode's normal-offset share `1 − β^k`: the share of the rest offset's normal
/// part that the surface step transfers. Near β = 1 a vertex can hardly move along its normal, so transferring the
/// rest offset's normal part through a tilted rotation only produces a spurious sideways push; measured on the §13
/// meshes, k = 20 keeps β ≤ 0.8 identical to the full transfer and makes β = 1 stable.
pub const NORMAL_TRANSFER_EXPONENT: i32 = 20;

/// The 3D step `x + τ(base − α R v̂)` blended with the tangent surface share: the same step without its component
/// along the input normal, transferring the rest offset's tangential part and a share `1 − β^k` of its normal part
/// (see [`NORMAL_TRANSFER_EXPONENT`]). `rotated_frame` is `R F̂` (`None` when α = 0).
#[inline]
pub(crate) fn tangent_update(
    rest: &Rest,
    pass: &Pass,
    i: usize,
    s: &Settings,
    base: DVec3,
    rotated_frame: Option<DMat3>,
) -> DVec3 {
    let (xi, local) = (pass.x[i], rest.offset[i]);
    let x3 = xi + s.step * (base - s.alpha * rotated_frame.map_or(DVec3::ZERO, |m| m * local));
    let beta = s.surface_blend;
    if beta == 0.0 {
        return x3;
    }
    let n0 = pass.input_normals[i];
    let keep = 1.0 - beta.powi(NORMAL_TRANSFER_EXPONENT);
    let rv_s = rotated_frame.map_or(DVec3::ZERO, |m| m * DVec3::new(local.x, local.y, keep * local.z));
    let ds = base - s.alpha * rv_s;
    blend(xi, x3, xi + s.step * (ds - ds.dot(n0) * n0), beta)
}

/// The tangent surface mode's map of a 3D result `x` (relaxed from `input`): each vertex keeps the tangential part
/// of its motion and `1 − β` of its part along the input normal (a vertex without an input normal keeps its 3D
/// motion).
pub(crate) fn project_motion(input: &[DVec3], normals: &[DVec3], x: &mut [DVec3], beta: f64) {
    use rayon::prelude::*;
    x.par_iter_mut().zip(input.par_iter().zip(normals)).with_min_len(4096).for_each(|(p, (p0, n))| {
        let d = *p - *p0;
        *p = *p0 + d - beta * d.dot(*n) * *n;
    });
}
