//! Rigging-mode fix for bent joints: the spoke transfer (`Settings::transfer = Spokes`). The talk carries the whole
//! rest offset `v̂_i = Σ_k w_k ê_k` by one rotation, `R_i v̂_i` (§6). In a bent joint neighbouring stars turn by
//! different rotations, and a Laplacian carried by one rotation is not what a bent copy of the rest star has: the
//! outside of a bend asks for less curvature, the inside for more, and with the rigid parts held the joint's limit
//! inflates (a 125° elbow: joint edge error 0.15 → 0.56 at K = 1000). Carrying each rest spoke by the mean rotation
//! of its two ends, `Σ_k w_k ½(R_i ⊕ R_{j_k}) ê_k` (the as-rigid-as-possible edge term, ⊕ the normalised quaternion
//! sum), keeps edge lengths through the bend (0.15 → 0.07). Where neighbouring rotations agree (rigid parts, the
//! pose = a rotated rest) it equals `R_i v̂_i`, so the §10 rigid-motion invariants hold. The vertex's own rotation
//! enters each spoke only by half; a spoke carried by its far end's rotation alone crumples (measured).

use crate::displacement::Pass;
use crate::frame::{fit_rotation, star_normal, wedge_normal};
use crate::rest::{Rest, face_normal_sum};
use crate::settings::Settings;
use crate::stabilise::tangent::transfer_update;
use crate::star::Star;
use crate::stencil::Stencils;
use glam::{DMat3, DQuat, DVec3};

/// The rotation the spoke transfer carries vertex `i`'s spokes with: the best fit (Kabsch, uniform spoke weights,
/// the normals as a regulariser, as the `fit` rotation of §5) of its rest spokes onto the measured pose spokes
/// (`star`), whatever the rotation mode. An anchor-spoke frame puts all of one spoke's swing into the rotation, and
/// with spokes carried by their ends' rotations that feeds back: on a bent elbow the `frames` rotation made the
/// iteration grow until the divergence guard stopped it. `None` without a pose normal (A29).
#[inline]
pub(crate) fn star_rotation(stencils: &Stencils, rest: &Rest, x: &[DVec3], i: usize, star: &Star) -> Option<DQuat> {
    let l = star.mean_length;
    let wedge = wedge_normal(&star.spokes, &star.degenerate, stencils.is_boundary(i));
    let n = star_normal(wedge, l, || face_normal_sum(stencils, x, i))?;
    let rest_normal = rest.frames[i] * DVec3::Z;
    let pi = rest.points[i];
    let mut c = DMat3::ZERO;
    let mut rest_length = 0.0;
    for (e, &j) in star.spokes.iter().zip(stencils.ring(i)) {
        let r = rest.points[j as usize] - pi;
        rest_length += r.length();
        c += DMat3::from_cols(*e * r.x, *e * r.y, *e * r.z);
    }
    let lr = rest_length / star.spokes.len().max(1) as f64;
    c += DMat3::from_cols(n * rest_normal.x, n * rest_normal.y, n * rest_normal.z) * (lr * lr);
    Some(DQuat::from_mat3(&fit_rotation(c)).normalize())
}

/// Neighbouring rotations are averaged only where they agree: the far end's share falls smoothly from ½ at
/// `|q_i · q_j|` ≥ [`SPOKE_AGREEMENT`].1 (rotations within about 50°; the dot product of unit quaternions is the
/// cosine of half the angle between them) to 0 at [`SPOKE_AGREEMENT`].0 (about 120°), where the spoke is carried by
/// the vertex's own rotation, as in the talk. Such pairs occur in folded input (cloth whose quads overshoot through
/// each other), where the mean of two nearly opposite rotations is arbitrary; measured on the clumping scenario,
/// averaging them stalled the iteration (the divergence guard stopped it at edge error 0.16 against 0.01 for the
/// talk's transfer).
pub const SPOKE_AGREEMENT: (f64, f64) = (0.3, 0.8);

/// The far end's share (before the ½) for an agreement `|q_i · q_j|`.
#[inline]
fn agreement_share(agreement: f64) -> f64 {
    let t = ((agreement - SPOKE_AGREEMENT.0) / (SPOKE_AGREEMENT.1 - SPOKE_AGREEMENT.0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The update of vertex `i` from the first pass's rotations (`pass.rotations`, own rotation per vertex) and
/// Laplacians (`bases`) with the spoke transfer; `None` when vertex `i` has no rotation this iteration (A29).
#[inline]
pub(crate) fn spoke_update(
    stencils: &Stencils,
    rest: &Rest,
    pass: &Pass,
    bases: &[DVec3],
    i: usize,
    s: &Settings,
) -> Option<DVec3> {
    spoke_update_with(stencils, rest, pass, |j| pass.rotations[j], bases[i], i, s)
}

/// [`spoke_update`] with the rotations read by `rotation` (vertex → its rotation, [`NO_ROTATION`] for none) and
/// vertex `i`'s Laplacian `base`: the block kernels' exact path, whose state is not stored as quaternions.
#[inline]
pub(crate) fn spoke_update_with(
    stencils: &Stencils,
    rest: &Rest,
    pass: &Pass,
    rotation: impl Fn(usize) -> DQuat,
    base: DVec3,
    i: usize,
    s: &Settings,
) -> Option<DVec3> {
    let own = rotation(i);
    if own.length_squared() == 0.0 {
        return None;
    }
    let rv = transferred_offset(stencils, rest, rotation, i, own);
    let normal = (own * rest.frames[i]) * DVec3::Z;
    Some(transfer_update(pass, i, s, base, rv, normal))
}

/// `Σ_k w'_k ½(R_i ⊕ R_{j_k}) ê_k` with the transfer weights `w'` (a neighbour without a rotation lends `R_i`).
#[inline]
pub(crate) fn transferred_offset(
    stencils: &Stencils,
    rest: &Rest,
    rotation: impl Fn(usize) -> DQuat,
    i: usize,
    own: DQuat,
) -> DVec3 {
    let w = rest.transfer_weights(stencils, i);
    let pi = rest.points[i];
    let mut rv = DVec3::ZERO;
    for (&j, &wk) in stencils.ring(i).iter().zip(w) {
        if wk == 0.0 {
            continue;
        }
        let qj = rotation(j as usize);
        let agreement = qj.dot(own);
        let share = 0.5 * agreement_share(agreement.abs());
        let q = if qj.length_squared() == 0.0 || share == 0.0 {
            own
        } else {
            let sum = own * (1.0 - share) + if agreement < 0.0 { -qj } else { qj } * share;
            sum * (1.0 / sum.length())
        };
        rv += wk * (q * (rest.points[j as usize] - pi));
    }
    rv
}
