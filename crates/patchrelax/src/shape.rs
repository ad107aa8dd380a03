//! Shape-preserving modeling mode: span-aware λ|μ smoothing. Each iteration is the method's Jacobi step
//! with `τ` followed by the same step with the inflating `μ = 1 / (k_PB − 1/τ) < 0` (Taubin 1995's pass-band
//! relation), so the span-aware operator becomes a low-pass filter that removes noise but not the shape: the
//! shrinking of plain smoothing (docs/method.md §6 at α = 0) is undone by the inflating half to first order. Every
//! other part of the step (weights, mask, pins, the surface blend β with the tangent planes of the sub-step's input,
//! and α) is the usual one, run through the one dispatch (`dispatch`: block kernels or reference).
//!
//! In modeling mode the rest is the noisy input itself; `RestSettings::layout_prefilter` (`layout`) computes the
//! weights on a filtered copy of it.

use crate::rest::Rest;
use crate::settings::Settings;
use crate::stats::Stats;
use crate::stencil::Stencils;
use glam::DVec3;

/// The inflating step `μ` of pass-band `k_PB` for the shrinking step `τ`: `1/τ + 1/μ = k_PB`.
pub fn inflate_step(step: f64, pass_band: f64) -> f64 {
    1.0 / (pass_band - 1.0 / step)
}

/// `s.iterations` λ|μ pairs on validated points; `run` is the one-iteration loop (the dispatching one or the
/// reference). The tolerance is checked after each pair on the longer of its two steps.
pub(crate) fn relax_lambda_mu(
    stencils: &Stencils,
    rest: &Rest,
    x: &mut Vec<DVec3>,
    s: &Settings,
    run: fn(&Stencils, &Rest, &mut Vec<DVec3>, &Settings) -> Stats,
) -> Stats {
    let mut stats = Stats::start(rest.frozen_vertices(stencils));
    let shrink = Settings { iterations: 1, tolerance: None, pass_band: 0.0, ..s.clone() };
    let inflate = Settings { step: inflate_step(s.step, s.pass_band), ..shrink.clone() };
    for _ in 0..s.iterations {
        let a = run(stencils, rest, x, &shrink);
        let b = run(stencils, rest, x, &inflate);
        // The sub-loops' counts already leave their frozen vertices out.
        if stats.record_net(a.last_step.max(b.last_step), 1.0, a.skipped_updates + b.skipped_updates, s.tolerance) {
            break;
        }
    }
    stats
}
