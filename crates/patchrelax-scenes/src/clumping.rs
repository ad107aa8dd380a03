//! Fig. 2 of the talk, *clumping*: a cloth-like quad grid with smoothly varying density (rest) whose pose is pulled
//! hard towards a few attractor points in its plane — close to an attractor the vertices overshoot it, inverting
//! quads — plus jitter and out-of-plane waviness. Rigging mode: rest = the undeformed grid, α = 1, ground truth =
//! rest. The claim: the method restores the rest spacing and removes the inversions.

use crate::rng::SplitMix64;
use crate::scenario::{Scenario, Size};
use glam::DVec3;
use patchrelax::{Acceleration, RestSettings, RotationMode, Settings};
use patchrelax_meshgen::{Wrap, quad_grid};
use patchrelax_render::{UpAxis, ViewDir};

/// Grid side length.
const WIDTH: f64 = 2.0;
/// Amplitude of the density variation of the rest (0 = uniform grid; 0.08 → spans vary ±50 %).
const DENSITY: f64 = 0.08;

/// Row label of the variant with Nesterov acceleration and 30 iterations.
/// Row label of the plain (unaccelerated) loop.
pub const PLAIN: &str = "patchrelax plain";
/// Row label of 30 accelerated iterations.
pub const ACCELERATED_30: &str = "patchrelax nesterov 30it";

/// The clumping scenario at `size`, attractors and jitter drawn from `seed`.
pub fn clumping(size: Size, seed: u64) -> Scenario {
    let n = size.pick(16, 30);
    let iterations = size.pick(60, 100);
    let warp = |u: f64, phase: f64| u + DENSITY * (std::f64::consts::TAU * u + phase).sin();
    let rest: Vec<DVec3> = (0..n * n)
        .map(|v| {
            let (u, w) = ((v % n) as f64 / (n - 1) as f64, (v / n) as f64 / (n - 1) as f64);
            WIDTH * DVec3::new(warp(u, 0.0) - 0.5, warp(w, 1.3) - 0.5, 0.0)
        })
        .collect();
    let h = WIDTH / (n - 1) as f64;
    let mut rng = SplitMix64::new(seed);
    let attractors: Vec<(DVec3, f64)> = (0..3)
        .map(|_| {
            let a = DVec3::new(rng.range(-0.55, 0.55), rng.range(-0.55, 0.55), 0.0) * WIDTH * 0.5;
            (a, rng.range(1.05, 1.35))
        })
        .collect();
    let sigma = 0.22 * WIDTH;
    let pose: Vec<DVec3> = rest
        .iter()
        .map(|&p| {
            let mut q = p;
            for &(a, strength) in &attractors {
                let d = a - p;
                q += strength * d * (-d.length_squared() / (sigma * sigma)).exp();
            }
            let jitter = DVec3::new(rng.gaussian(), rng.gaussian(), 0.0) * 0.15 * h;
            let wave = 0.12 * WIDTH * 0.5 * (3.0 * p.x).sin() * (2.0 * p.y + 0.4).cos();
            q + jitter + DVec3::new(0.0, 0.0, wave)
        })
        .collect();
    // Heavy clumping with folds: the best-fit rotation (no single spoke decides R) removes every fold; with the
    // default `frames` rotation 2 inversions of 79 remain at the docs size (measured).
    let settings = Settings { iterations, alpha: 1.0, ..Settings::default() };
    // Nesterov momentum (the default at α = 1) reaches the plain 100-iteration edge error in 30 iterations (docs
    // size, measured); the plain loop is a variant.
    let accelerated = Settings { acceleration: Acceleration::Nesterov, ..settings.clone() };
    let variants = vec![
        (ACCELERATED_30.to_string(), Settings { iterations: 30, ..accelerated.clone() }),
        (PLAIN.to_string(), Settings { acceleration: Acceleration::Off, ..settings.clone() }),
    ];
    Scenario {
        name: "clumping".into(),
        description: format!(
            "{n}x{n} cloth grid (density +-50 %) pulled towards 3 attractors (overshooting: inverted quads), jitter \
             and waviness; rest = undeformed, alpha 1, fit rotation"
        ),
        counts: quad_grid(n, n, Wrap::Open).counts,
        indices: quad_grid(n, n, Wrap::Open).indices,
        ground_truth: Some(rest.clone()),
        rest,
        pose,
        orientation_reference: None,
        rest_settings: RestSettings { rotation_mode: RotationMode::Fit, ..RestSettings::default() },
        settings,
        variants,
        iterations,
        up_axis: UpAxis::Z,
        view: ViewDir::Orbit { azimuth_deg: 0.0, elevation_deg: 70.0 },
        regions: None,
    }
}
