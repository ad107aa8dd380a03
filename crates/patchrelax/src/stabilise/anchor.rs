//! §13 fix for the `frames` rotation at sharp features (lead 1; suzanne_cc0 pinned, K = 20/100/400:
//! 1.61/2.49/6.37 → 0.14 mean edges): the tangential anchor. Ring spoke 0 can be nearly parallel to the normal, so
//! its tangent projection, and with it `R`, swings with small noise; the anchor is instead the first rest spoke in
//! ring order that lies in the tangent plane about as well as the best one ([`NEAR_BEST`]).
//!
//! Why "first near-best" and not "the best": on a smooth mesh every spoke is tangential to within a few per cent and
//! the strict maximum is decided by the curvature of each spoke's chord, i.e. by mesh anisotropy, not by noise. That
//! choice gained nothing there and cost accuracy: on a twisted noisy UV sphere (90°, σ 0.1, K 100) the strict rule
//! ends at edge error 0.0170 against the literal first spoke's 0.0155; the near-best rule gives 0.0156
//! and keeps the sharp-feature fix (suzanne_cc0 and the rest of the §13 table).

use crate::decal::EPS;
use glam::DVec3;

/// A spoke is "about as tangential as the best" when its tangential fraction is at least this share of the largest
/// one (its tangent direction is then at most 1/0.99 ≈ 1.01× as sensitive to pose noise). On a UV sphere's stars
/// the spokes' fractions differ by 0.4 %; 0.95 also passed the §13 table at K = 400 but not τ = 0.9 at K = 1000
/// (suzanne_cc0, β = 1, pinned: RMS 0.085 → 0.096).
pub(crate) const NEAR_BEST: f64 = 0.99;

/// The first non-degenerate spoke in ring order whose tangential fraction `‖e − (e·n)n‖ / ‖e‖` is at least
/// [`NEAR_BEST`] of the largest (§13 lead 1); `None` when every spoke is degenerate.
pub(crate) fn most_tangential(spokes: &[DVec3], lengths: &[f64], degenerate: &[bool], n: DVec3) -> Option<usize> {
    let fraction = |k: usize| (spokes[k] - spokes[k].dot(n) * n).length() / lengths[k];
    let usable = || (0..spokes.len()).filter(|&k| !degenerate[k]);
    let best = usable().map(fraction).fold(None, |b: Option<f64>, f| Some(b.map_or(f, |b| b.max(f))))?;
    usable().find(|&k| fraction(k) >= NEAR_BEST * best * (1.0 - EPS))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pick(spokes: &[DVec3]) -> Option<usize> {
        let lengths: Vec<f64> = spokes.iter().map(|e| e.length()).collect();
        let degenerate: Vec<bool> = lengths.iter().map(|&l| l == 0.0).collect();
        most_tangential(spokes, &lengths, &degenerate, DVec3::Z)
    }

    #[test]
    fn a_spoke_along_the_normal_is_skipped_for_a_tangential_one() {
        // Spoke 0 at 60° from the tangent plane (fraction 0.5): the anchor is the in-plane spoke 1.
        let steep = DVec3::new(0.5, 0.0, 0.75f64.sqrt());
        assert_eq!(pick(&[steep, DVec3::Y, -DVec3::X]), Some(1));
    }

    #[test]
    fn near_ties_keep_ring_order() {
        // Fractions 0.995, 1, 0.9: spoke 0 is within 1 % of the best and stays the anchor; at 0.98 it would not.
        let tilt = |f: f64| DVec3::new(f, 0.0, (1.0 - f * f).sqrt());
        assert_eq!(pick(&[tilt(0.995), DVec3::Y, tilt(0.9)]), Some(0));
        assert_eq!(pick(&[tilt(0.98), DVec3::Y, tilt(0.995)]), Some(1));
        assert_eq!(pick(&[DVec3::ZERO, tilt(0.9)]), Some(1));
        assert_eq!(pick(&[DVec3::ZERO, DVec3::ZERO]), None);
    }
}
