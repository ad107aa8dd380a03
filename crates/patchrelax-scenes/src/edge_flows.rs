//! Fig. 1 of the talk, *edge flows*: a flat quad sheet whose edge loops densify towards one border (the "opening";
//! column `c` at `x ∝ (c + 2)^2`, so the spans shrink sharply towards it), with noise — mostly along the
//! normal (a bumpy sculpt), a little in the plane. Modeling mode: the rest is a copy of
//! the noisy input and α = 0, so relaxing is span-aware smoothing; the border is pinned. The claim: the method
//! removes the noise but keeps the graded spacing of the loops, which uniform weights even out. Ground truth = the
//! noise-free graded sheet.
//!
//! Loops are straight on purpose. On a polar grid (an annulus whose rings densify towards the hole) the geometric
//! grading is close to conformal, which uniform Laplacian smoothing already preserves, while span-aware smoothing
//! (α = 0, 3D mode) contracts the circular loops; we measured that and left it out of the figure (see the report in
//! `docs/comparison.md`).

use crate::rng::SplitMix64;
use crate::scenario::{Scenario, Size};
use glam::DVec3;
use patchrelax::{RestSettings, Settings};
use patchrelax_meshgen::{Wrap, quad_grid};
use patchrelax_render::{UpAxis, ViewDir};

/// Sheet size.
const WIDTH: f64 = 2.0;
const HEIGHT: f64 = 1.2;
/// Exponent of the column grading and the offset that keeps the first span from vanishing.
const GRADING: i32 = 2;
const OFFSET: f64 = 2.0;
/// Noise amplitudes in local span lengths: along the normal, in the plane.
const NOISE_NORMAL: f64 = 0.3;
const NOISE_TANGENT: f64 = 0.05;

/// The edge-flows scenario at `size`, noise drawn from `seed`.
pub fn edge_flows(size: Size, seed: u64) -> Scenario {
    let cols = size.pick(16, 30);
    let rows = size.pick(10, 18);
    let iterations = size.pick(30, 60);
    let warp = |c: usize| (c as f64 + OFFSET).powi(GRADING);
    let x = |c: usize| WIDTH * (warp(c) - warp(0)) / (warp(cols - 1) - warp(0)) - 0.5 * WIDTH;
    let dy = HEIGHT / (rows - 1) as f64;
    let y = |r: usize| r as f64 * dy - 0.5 * HEIGHT;
    let topology = quad_grid(cols, rows, Wrap::Open);
    let truth: Vec<DVec3> = (0..rows * cols).map(|v| DVec3::new(x(v % cols), y(v / cols), 0.0)).collect();
    let mut rng = SplitMix64::new(seed);
    let noisy: Vec<DVec3> = truth
        .iter()
        .enumerate()
        .map(|(v, &p)| {
            let c = v % cols;
            let left = if c > 0 { x(c) - x(c - 1) } else { f64::INFINITY };
            let right = if c + 1 < cols { x(c + 1) - x(c) } else { f64::INFINITY };
            let local = left.min(right).min(dy);
            let tangent = NOISE_TANGENT * DVec3::new(rng.gaussian(), rng.gaussian(), 0.0);
            p + local * (tangent + DVec3::new(0.0, 0.0, NOISE_NORMAL * rng.gaussian()))
        })
        .collect();
    let settings = Settings { iterations, alpha: 0.0, pin_boundary: true, ..Settings::default() };
    Scenario {
        name: "edge_flows".into(),
        description: format!(
            "{cols}x{rows} sheet, columns at x ~ (c + {OFFSET})^{GRADING} (dense at one border), bumpy noise; modeling mode: \
             rest = noisy input, alpha 0, pinned border"
        ),
        counts: topology.counts,
        indices: topology.indices,
        rest: noisy.clone(),
        pose: noisy,
        ground_truth: Some(truth),
        orientation_reference: None,
        rest_settings: RestSettings::default(),
        settings,
        variants: Vec::new(),
        iterations,
        up_axis: UpAxis::Z,
        view: ViewDir::Orbit { azimuth_deg: 0.0, elevation_deg: 89.0 },
        regions: None,
    }
}
