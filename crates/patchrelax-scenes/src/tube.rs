//! The skinned tube of `patchrelax demo` as a rigging scene: a round open tube (32 segments, 49 loops graded toward
//! the middle, length 6, radius 0.5) bent 60° about its middle and twisted 15° by two-bone linear-blend skinning
//! with a wide smooth blend (±1 around the joint). Rest = the straight tube, α = 1. Like the limb it knows its skin
//! weights, so it says which edges lie in the joint and which vertices are rigid; with `noise` the pose carries cache
//! noise of 0.1 mean rest edges (RMS) and the clean pose is kept. Inversions are counted against the clean pose,
//! which folds nowhere at this bend.

use crate::rng::cache_noise;
use crate::scenario::{Regions, Scenario, Size};
use glam::{DMat3, DVec3};
use patchrelax::{RestSettings, Settings, Stencils};
use patchrelax_meshgen::{Wrap, quad_grid, tube_points};
use patchrelax_render::{UpAxis, ViewDir};

/// Bend of the demo's last frame, in degrees; the twist is a quarter of it.
pub const BEND_DEGREES: f64 = 60.0;
pub use crate::limb::CACHE_NOISE;

const SEGMENTS: usize = 32;
const LOOPS: usize = 49;
const LENGTH: f64 = 6.0;
const RADIUS: f64 = 0.5;
const BLEND: f64 = 1.0;
/// Power of the ring grading towards the middle (`patchrelax_meshgen::tube_points`).
const GRADING: f64 = 1.3;

/// The demo's tube at its last frame (`size` is accepted for symmetry with the other scenes; the demo has one size),
/// `seed` drawing the noise.
pub fn tube(_size: Size, seed: u64, noise: bool) -> Scenario {
    let joint = 0.5 * LENGTH;
    let rest = tube_points(SEGMENTS, LOOPS, LENGTH, RADIUS, GRADING);
    let bend = BEND_DEGREES.to_radians();
    let bone = DMat3::from_rotation_z(bend) * DMat3::from_rotation_x(0.25 * bend);
    let pivot = DVec3::new(joint, 0.0, 0.0);
    let weight = |x: f64| {
        let t = ((x - joint + BLEND) / (2.0 * BLEND)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let clean: Vec<DVec3> = rest
        .iter()
        .map(|&p| {
            let w = weight(p.x);
            (1.0 - w) * p + w * (bone * (p - pivot) + pivot)
        })
        .collect();
    let skin: Vec<[f64; 2]> = rest.iter().map(|p| [1.0 - weight(p.x), weight(p.x)]).collect();
    let topology = quad_grid(SEGMENTS, LOOPS, Wrap::Columns);
    let stencils = Stencils::from_polygons(&topology.counts, &topology.indices, rest.len()).expect("valid tube");
    let unit = stencils.mean_edge_length(&rest);
    let pose = if noise { cache_noise(&clean, CACHE_NOISE * unit, seed ^ 0x7b3) } else { clean.clone() };
    let regions = Regions::from_skin(&stencils, &skin).with_clean_pose(clean.clone());
    Scenario {
        name: if noise { "tube_noisy" } else { "tube" }.into(),
        description: format!(
            "the demo's open tube ({LOOPS} loops) by 2-bone LBS: bend {BEND_DEGREES} deg, twist {} deg{}; rest = \
             straight tube, alpha 1",
            0.25 * BEND_DEGREES,
            if noise { ", cache noise 0.1 mean edges" } else { "" }
        ),
        counts: topology.counts,
        indices: topology.indices,
        rest,
        pose,
        ground_truth: None,
        orientation_reference: Some(clean),
        rest_settings: RestSettings::default(),
        settings: Settings::default(),
        variants: Vec::new(),
        iterations: 20,
        up_axis: UpAxis::Y,
        view: ViewDir::Orbit { azimuth_deg: 0.0, elevation_deg: 35.0 },
        regions: Some(regions),
    }
}
