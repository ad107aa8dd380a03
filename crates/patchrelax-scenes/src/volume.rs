//! Fig. 4 of the talk, *volume*: a closed cube-sphere whose vertices are clumped along the surface (pulled towards
//! a few attractors) and jittered along the normal. Rest = the clean sphere (also the ground truth). The main run
//! is span-aware smoothing (α = 0) with surface blend β = 0.8, where shrinkage shows; the variants report β = 0 and
//! the rigging mode α = 1 with both blends. The claim: the surface blend keeps the volume that smoothing loses.
//!
//! At the scenario's K = 40 the rigging run (α 1, rest = the sphere) is still converging (edge error
//! 0.038 at K 40, 0.012 at K 160, 0.002 at K 400, β 0), which is why it trailed Delta Mush (0.034); the row
//! [`ACCELERATED`] runs the same 40 iterations with Nesterov acceleration and the surface blend 0.8 (measured:
//! edge error 0.013, volume +0.03 %, 0 inverted, distance 0.21 against Delta Mush's 0.034 / −1.2 % / 0.26).

use crate::mesh::{cube_sphere, mean_edge_length};
use crate::rng::SplitMix64;
use crate::scenario::{Scenario, Size};
use glam::DVec3;
use patchrelax::{Acceleration, RestSettings, Settings};
use patchrelax_render::{UpAxis, ViewDir};

/// Row label of the rigging run (α 1, β 0.8) with Nesterov acceleration, same iteration count.
pub const ACCELERATED: &str = "patchrelax a1 b0.8 nesterov";

/// The volume scenario at `size`, attractors and jitter drawn from `seed`.
pub fn volume(size: Size, seed: u64) -> Scenario {
    let n = size.pick(6, 12);
    let iterations = size.pick(30, 40);
    let (topology, rest) = cube_sphere(n);
    let h = mean_edge_length(&topology, &rest);
    let mut rng = SplitMix64::new(seed);
    let attractors: Vec<DVec3> =
        (0..4).map(|_| DVec3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize_or(DVec3::Y)).collect();
    let sigma = 0.45;
    let pose: Vec<DVec3> = rest
        .iter()
        .map(|&p| {
            let mut q = p;
            for &a in &attractors {
                let d = a - p;
                q += 0.7 * d * (-d.length_squared() / (sigma * sigma)).exp();
            }
            q.normalize_or(p) * (1.0 + 0.25 * h * rng.gaussian())
        })
        .collect();
    let main = Settings { iterations, alpha: 0.0, surface_blend: 0.8, ..Settings::default() };
    let variants = vec![
        ("patchrelax a0 b0".to_string(), Settings { surface_blend: 0.0, ..main.clone() }),
        ("patchrelax a1 b0.8".to_string(), Settings { alpha: 1.0, acceleration: Acceleration::Off, ..main.clone() }),
        ("patchrelax a1 b0".to_string(), Settings { alpha: 1.0, surface_blend: 0.0, ..main.clone() }),
        (ACCELERATED.to_string(), Settings { alpha: 1.0, acceleration: Acceleration::Nesterov, ..main.clone() }),
    ];
    Scenario {
        name: "volume".into(),
        description: format!(
            "closed cube-sphere ({} quads) clumped towards 4 attractors with normal jitter; rest = sphere; main run \
             alpha 0, surface blend 0.8",
            topology.counts.len()
        ),
        counts: topology.counts,
        indices: topology.indices,
        ground_truth: Some(rest.clone()),
        rest,
        pose,
        orientation_reference: None,
        rest_settings: RestSettings::default(),
        settings: main,
        variants,
        iterations,
        up_axis: UpAxis::Y,
        view: ViewDir::ThreeQuarter,
        regions: None,
    }
}
