//! The rows of the shape-preserving modeling mode in the comparison: span-aware smoothing scenarios
//! (α = 0) also run with `Settings::pass_band` (span-aware λ|μ smoothing) and, where the rest is the noisy input
//! itself (modeling mode), with `RestSettings::layout_prefilter` (weights from a Taubin-filtered copy of the rest),
//! smoothing with it (α 0) and transferring it (α 1).

use crate::scenario::Scenario;
use patchrelax::{RestSettings, Settings};

/// The pass-band the rows use (Taubin's `k_PB`; measured on `volume` and a noisy Suzanne, 0.05 keeps the volume
/// within 1 % where 0.1 overshoots on the sphere; `docs/comparison.md`).
pub const PASS_BAND: f64 = 0.05;

/// Extra method rows `(label, rest settings, settings)` of `scenario`: none unless its main run smooths (α = 0).
/// The λ|μ rows use the 3D update (β = 0): the inflating half restores what the shrinking half loses, and the surface
/// blend's tangent planes would hold it back.
pub fn shape_runs(scenario: &Scenario) -> Vec<(String, RestSettings, Settings)> {
    let main = &scenario.settings;
    if main.alpha != 0.0 {
        return Vec::new();
    }
    let rest = scenario.rest_settings;
    let lambda_mu = Settings { pass_band: PASS_BAND, surface_blend: 0.0, ..main.clone() };
    let label = format!("patchrelax kpb{PASS_BAND}");
    if scenario.rest != scenario.pose {
        return vec![(label, rest, lambda_mu)];
    }
    let pre = scenario.iterations;
    let filtered = RestSettings { layout_prefilter: pre, ..rest };
    vec![
        (format!("patchrelax pre{pre}"), filtered, main.clone()),
        (format!("{label} pre{pre}"), filtered, lambda_mu),
        (transfer_label(pre), filtered, Settings { alpha: 1.0, ..main.clone() }),
    ]
}

/// Label of the modeling row that transfers the prefiltered layout (α 1) instead of smoothing with its weights:
/// the iteration then converges to the filtered layout itself, i.e. to Taubin's spacing (the prefilter *is*
/// `pre` Taubin pairs), from the noisy input. Smoothing with the filtered weights (α 0) is closer to the sheet but
/// keeps 16 % more span variation (edge_flows: 0.0114 vs 0.0098); its fixed point is not the filtered layout,
/// since span-aware weights reproduce a star exactly only when its opposite spokes are collinear (docs/method.md §9).
pub fn transfer_label(pre: u32) -> String {
    format!("patchrelax pre{pre} a1")
}
