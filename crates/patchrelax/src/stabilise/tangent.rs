//! §13 fix for the surface-constrained mode (table rows β = 0.8 and β = 1, every mesh; the held-out human's hands):
//! the tangent surface mode. The literal Lift (§7) is neutral along the normal, so on curved meshes the surface
//! drifts with K; instead the surface share moves each vertex within the tangent plane it had in the input pose and
//! keeps a `(1 − β)` share of the 3D restoring force along the normal.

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
