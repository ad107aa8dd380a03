//! Fig. 3 of the talk, *articulation*: an open tube (a limb with ring-shaped bulges and edge loops densifying at
//! the elbow) bent 90° by two-bone linear-blend skinning with a hard weight step at the joint, so the inside of the
//! elbow collapses through itself and the outside kinks. Rigging mode: rest = the straight tube, α = 1. No ground
//! truth; inversions are counted against the rest bent by a smooth bend (per-vertex rotation ramping over the
//! elbow), which folds nowhere.

use crate::scenario::{Regions, Scenario, Size};
use glam::{DMat3, DVec3};
use patchrelax::{RestSettings, Settings, Stencils};
use patchrelax_meshgen::{Wrap, grid_points, quad_grid, turn};
use patchrelax_render::{UpAxis, ViewDir};

/// Half length of the limb; the joint sits at x = 0.
const HALF: f64 = 2.0;
/// Mean radius.
const RADIUS: f64 = 0.45;

/// `Settings::max_face_turn` of the fold-free variant, in degrees.
pub const MAX_FACE_TURN: f64 = 45.0;
/// Row label of the fold-free variant.
pub const FOLD_FREE: &str = "patchrelax max-face-turn 45";

/// The articulation scenario at `size` (`seed` only perturbs the bulge phase, so every seed is a valid limb).
pub fn articulation(size: Size, seed: u64) -> Scenario {
    let rings = size.pick(25, 49);
    let segments = size.pick(12, 24);
    let iterations = size.pick(40, 60);
    let phase = (seed % 1000) as f64 * 1e-3;
    // Ring positions: denser at the joint (spacing 0.5 at the joint to 2 at the ends, relative).
    let ring_x = |k: usize| {
        let t = 2.0 * k as f64 / (rings - 1) as f64 - 1.0;
        HALF * (0.5 * t + 0.5 * t * t * t)
    };
    let radius = |x: f64| RADIUS * (1.0 + 0.12 * (3.0 * x + phase).cos());
    let rest = grid_points(segments, rings, |s, k| {
        let (x, phi) = (ring_x(k), turn(s, segments));
        DVec3::new(x, radius(x) * phi.cos(), radius(x) * phi.sin())
    });
    let bend = |p: DVec3, angle: f64| DMat3::from_rotation_z(angle) * p;
    let right = std::f64::consts::FRAC_PI_2;
    // Hard step: every vertex right of the joint follows bone 2 completely.
    let pose: Vec<DVec3> = rest.iter().map(|&p| if p.x > 1e-9 { bend(p, right) } else { p }).collect();
    let smooth = |x: f64| {
        let t = ((x + 0.9) / 1.8).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let orientation: Vec<DVec3> = rest.iter().map(|&p| bend(p, right * smooth(p.x))).collect();
    let topology = quad_grid(segments, rings, Wrap::Columns);
    let skin: Vec<[f64; 2]> = rest.iter().map(|p| if p.x > 1e-9 { [0.0, 1.0] } else { [1.0, 0.0] }).collect();
    let regions = Regions::from_skin(
        &Stencils::from_polygons(&topology.counts, &topology.indices, rest.len()).expect("valid tube"),
        &skin,
    );
    // Fold-free steps (no face turns more than 45° from the input) keep the inverted faces at the input's
    // count where the plain method pleats the inside of the elbow (docs size: 12 vs 52, measured).
    // The edges the hard step stretches across the inside corner then stay long (edge max 14.0 vs 1.15 without it:
    // shortening them needs the extra skin to fold), so it is a variant, not the main run.
    let settings = Settings { iterations, alpha: 1.0, ..Settings::default() };
    let guarded = Settings { max_face_turn: Some(MAX_FACE_TURN), ..settings.clone() };
    Scenario {
        name: "articulation".into(),
        description: format!(
            "open tube ({rings} loops, denser at the elbow) bent 90 deg by 2-bone LBS with a hard weight step; \
             rest = straight tube, alpha 1"
        ),
        counts: topology.counts,
        indices: topology.indices,
        rest,
        pose,
        ground_truth: None,
        orientation_reference: Some(orientation),
        rest_settings: RestSettings::default(),
        settings,
        variants: vec![(FOLD_FREE.to_string(), guarded)],
        iterations,
        up_axis: UpAxis::Y,
        view: ViewDir::Orbit { azimuth_deg: 0.0, elevation_deg: 35.0 },
        regions: Some(regions),
    }
}
