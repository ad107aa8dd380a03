//! §13 fix for the `frames` rotation at sharp features (lead 1; suzanne_cc0 pinned, K = 20/100/400:
//! 1.61/2.49/6.37 → 0.14 mean edges): the tangential anchor. Ring spoke 0 can be nearly parallel to the normal, so
//! its tangent projection, and with it `R`, swings with small noise; the anchor is instead the rest spoke that lies
//! most in the tangent plane.

use crate::decal::EPS;
use glam::DVec3;

/// The non-degenerate spoke with the largest tangential fraction `‖e − (e·n)n‖ / ‖e‖` (§13 lead 1); ties go to the
/// earlier spoke in ring order.
pub(crate) fn most_tangential(spokes: &[DVec3], lengths: &[f64], degenerate: &[bool], n: DVec3) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for k in 0..spokes.len() {
        if degenerate[k] {
            continue;
        }
        let fraction = (spokes[k] - spokes[k].dot(n) * n).length() / lengths[k];
        if best.is_none_or(|(_, b)| fraction > b * (1.0 + EPS)) {
            best = Some((k, fraction));
        }
    }
    best.map(|(k, _)| k)
}
