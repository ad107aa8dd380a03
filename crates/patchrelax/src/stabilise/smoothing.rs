//! §13 fix for the `frames` rotation on coarse and noisy meshes (table rows suzanne_cc0/cc1 with `frames`): rotation
//! smoothing. Each vertex transfers its rest offset with the normalised, transfer-weighted mean of its neighbours'
//! rotations instead of its own, so one star's noisy frame no longer feeds back into its own update. An iteration
//! then runs as two Jacobi passes: every vertex's own rotation and Laplacian, then the update from those.

use crate::displacement::Pass;
use crate::rest::Rest;
use crate::settings::Settings;
use crate::stabilise::tangent::tangent_update;
use crate::stencil::Stencils;
use glam::{DMat3, DQuat, DVec3};

/// The zero quaternion: "no rotation" in the per-iteration rotation buffer.
pub const NO_ROTATION: DQuat = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);

/// Second pass of a smoothed iteration (3D and tangent surface modes): the update of vertex `i` from the first pass's
/// rotations and Laplacians, without measuring its star again.
#[inline]
pub fn update_from_state(
    stencils: &Stencils,
    rest: &Rest,
    pass: &Pass,
    bases: &[DVec3],
    i: usize,
    s: &Settings,
) -> Option<DVec3> {
    let m = smoothed_frame(stencils, rest, pass.rotations, i)?;
    Some(tangent_update(rest, pass, i, s, bases[i], Some(m)))
}

/// `R̄_i F̂_i` for the smoothed rotation `R̄_i` of vertex `i`.
#[inline]
pub(crate) fn smoothed_frame(stencils: &Stencils, rest: &Rest, rotations: &[DQuat], i: usize) -> Option<DMat3> {
    let w = rest.transfer_weights(stencils, i);
    Some(DMat3::from_quat(smoothed_rotation(stencils, rotations, i, w)? * rest.frames[i]))
}

/// Rotation smoothing (§13 fix): the mean of the neighbours' rotations `R_j`, weighted by the transfer weights, with
/// quaternion signs aligned to vertex `i`'s own rotation. `None` when vertex `i` has no rotation itself (A29).
#[inline]
pub(crate) fn smoothed_rotation(stencils: &Stencils, rotations: &[DQuat], i: usize, w: &[f64]) -> Option<DQuat> {
    let own = rotations[i];
    if own.length_squared() == 0.0 {
        return None;
    }
    let mut sum = NO_ROTATION;
    for (&j, &wj) in stencils.ring(i).iter().zip(w) {
        let q = rotations[j as usize];
        sum += if q.dot(own) < 0.0 { -q } else { q } * wj;
    }
    let len = sum.length();
    Some(if len > 1e-6 { sum * (1.0 / len) } else { own })
}

/// Rotation smoothing of a whole buffer: each vertex's rotation replaced by the transfer-weighted mean of its
/// neighbours' ([`smoothed_rotation`], [`NO_ROTATION`] where the vertex has none). The spoke transfer carries its
/// spokes with these (`stabilise::spokes`: measured on the clumping scenario, the own rotations slowed the unfolding
/// of overshooting quads).
pub(crate) fn smooth_rotations(stencils: &Stencils, rest: &Rest, own: &[DQuat], out: &mut [DQuat]) {
    use rayon::prelude::*;
    out.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, q)| {
        *q = smoothed_rotation(stencils, own, i, rest.transfer_weights(stencils, i)).unwrap_or(NO_ROTATION);
    });
}
