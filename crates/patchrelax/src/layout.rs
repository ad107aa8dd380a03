//! The rest layout the span-aware weights are computed on (docs/method.md §14: `RestSettings::layout_prefilter`).
//!
//! In modeling mode the rest is the noisy input itself, so the span-aware weights would keep its in-plane jitter as
//! intended spacing; the layout prefilter computes them on a Taubin-filtered copy of the rest instead (the graded
//! spacing is low-frequency and survives the filter, the jitter does not). The rigid hold filters its copies with
//! the same filter.

use crate::baselines::{TaubinParams, smooth_taubin};
use crate::stencil::Stencils;
use glam::DVec3;

/// The rest layout after `pairs` Taubin λ|μ pairs (`RestSettings::layout_prefilter`; boundary vertices kept): the
/// layout the span-aware weights are computed on. `pairs` = 0 returns the points unchanged.
pub(crate) fn prefiltered_layout(stencils: &Stencils, mut points: Vec<DVec3>, pairs: u32) -> Vec<DVec3> {
    if pairs > 0 {
        let params = TaubinParams { iterations: pairs, pin_boundary: true, ..TaubinParams::default() };
        // Finite points and finite parameters: cannot fail.
        smooth_taubin(stencils, &mut points, &params).expect("finite rest points");
    }
    points
}
