//! §13 fix for free boundaries (table rows "free": the eye-rim loops of suzanne_cc0/cc1 that translated away as
//! units): mirrored boundary weights. A boundary star's half-disk chart gives its inward spokes almost no weight
//! (A1), so boundary loops become nearly closed sub-systems of `W` with their own translation mode; weights from the
//! chart mirrored across the boundary couple them to the interior. Used only for the rest-layout transfer term, so
//! boundaries still slide at α = 0.

//!
//! `BoundaryWeights::Curled` (the default) mirrors only the stars that need it: the drift is the rest-offset
//! forcing `α R v̂` acting on a weakly coupled loop, so a boundary star whose half-disk offset `v̂` is ~0 (a flat or
//! straight border, where the 1D span weights reproduce the boundary spacing) gives it nothing to act on, and there
//! the half-disk weights converge faster (measured by `crates/patchrelax-scenes/examples/literal.rs`).

use crate::weights::span_weights;
use glam::{DVec2, DVec3};

/// `|v̂| / ℓ` of the half-disk weights above which `BoundaryWeights::Curled` mirrors a boundary star. Measured:
/// suzanne_cc0's boundary stars 0.09–0.46 (median 0.28), cc1's 0.01–0.30, the pawn's and bishop's rims 0.16–0.17,
/// the clumping cloth's flat border ≈ 0. A threshold above the pawn's rim (0.18 or 0.2) closes its K 100 twist
/// gap but fails `tests/stability.rs`: the unmirrored rim drifts at K 400 and 1000 with β > 0 (RMS 0.086 → 0.18).
pub const CURL: f64 = 0.1;

/// True when a boundary star with half-disk weights `w` on `spokes` (mean length `mean_length`) is curled: its rest
/// offset `Σ w_k e_k` is longer than [`CURL`] × `mean_length`.
pub(crate) fn is_curled(spokes: &[DVec3], w: &[f64], mean_length: f64) -> bool {
    let offset: DVec3 = spokes.iter().zip(w).map(|(e, w)| *e * *w).sum();
    offset.length() > CURL * mean_length
}

/// Transfer weights of a boundary star from its half-disk chart mirrored across the boundary (§13 fix).
///
/// The chart's inner spokes are reflected across the x-axis (the boundary line of the half-disk), span-aware weights
/// are computed on the full disk, and each reflected spoke's weight is folded back onto its original. On a straight
/// boundary of a grid this gives the inward spoke weight ½ and the two boundary spokes ½ of their 1D interpolation.
/// Replaces `w` by the mirrored weights and returns the literal ones, or `None` when the star has no inner spoke.
pub(crate) fn mirrored_weights(
    chart: &[DVec2],
    degenerate: &[bool],
    mean_length: f64,
    w: &mut [f64],
) -> Option<Vec<f64>> {
    let n = chart.len();
    if n < 3 {
        return None;
    }
    let mut full: Vec<DVec2> = chart.to_vec();
    let mut full_degenerate: Vec<bool> = degenerate.to_vec();
    for k in 1..n - 1 {
        full.push(DVec2::new(chart[k].x, -chart[k].y));
        full_degenerate.push(degenerate[k]);
    }
    let mut full_w = vec![0.0; full.len()];
    span_weights(&full, &full_degenerate, mean_length, &mut full_w);
    let literal = w.to_vec();
    for k in 0..n {
        w[k] = full_w[k] + if k > 0 && k < n - 1 { full_w[n + k - 1] } else { 0.0 };
    }
    Some(literal)
}
