//! A skinned limb, the rigging mode's test scene: an open tube with an elliptic, bulging cross-section and edge loops
//! that densify at the joints, posed by three-bone linear-blend skinning — an elbow bent 125° with a smooth blend
//! zone and a wrist twisted 150° about the forearm blended along the forearm (the candy-wrapper). Rest = the straight
//! limb, α = 1. Every vertex knows its skin weights, so the scene also says which edges lie in a joint (inside a blend
//! zone) and which vertices are rigid (three rings or more from any blend zone); inversions are counted against the
//! rest posed by dual-quaternion skinning, which folds nowhere. With `noise` the pose also carries cache noise of
//! 0.1 mean rest edges (RMS), and the clean pose is kept to measure what a relaxation moves.

use crate::rng::cache_noise;
use crate::scenario::{Regions, Scenario, Size};
use glam::{DQuat, DVec3};
use patchrelax::{RestSettings, Settings, Stencils};
use patchrelax_meshgen::{Wrap, grid_points, quad_grid, turn};
use patchrelax_render::{UpAxis, ViewDir};

/// Elbow bend in degrees.
pub const ELBOW_DEGREES: f64 = 125.0;
/// Wrist twist about the forearm in degrees.
pub const TWIST_DEGREES: f64 = 150.0;
/// RMS cache noise of the noisy variant, in mean rest edge lengths.
pub const CACHE_NOISE: f64 = 0.1;

/// x of the elbow and of the wrist; the limb runs from −2 to 2.
const ELBOW: f64 = 0.0;
const WRIST: f64 = 1.3;
const BLEND: f64 = 0.55;

/// A rigid transform: rotation about `pivot`, then the parent's transform.
#[derive(Clone, Copy)]
struct Bone {
    rotation: DQuat,
    translation: DVec3,
}

impl Bone {
    fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }
    /// `self ∘ rotation about pivot`.
    fn then_rotate_about(&self, pivot: DVec3, q: DQuat) -> Bone {
        let local = Bone { rotation: q, translation: pivot - q * pivot };
        Bone {
            rotation: self.rotation * local.rotation,
            translation: self.rotation * local.translation + self.translation,
        }
    }
}

fn smoothstep(lo: f64, hi: f64, x: f64) -> f64 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Skin weights of the three bones at x along the rest limb.
fn weights(x: f64) -> [f64; 3] {
    let elbow = smoothstep(ELBOW - BLEND, ELBOW + BLEND, x);
    let wrist = smoothstep(0.6, WRIST + 0.2, x);
    [1.0 - elbow, elbow * (1.0 - wrist), elbow * wrist]
}

/// Linear-blend skinning of `p` with `w` over `bones`.
fn lbs(bones: &[Bone; 3], w: [f64; 3], p: DVec3) -> DVec3 {
    bones.iter().zip(w).map(|(b, w)| w * b.apply(p)).sum()
}

/// Dual-quaternion skinning of `p` (Kavan et al. 2007): the blended unit dual quaternion's rigid motion.
fn dqs(bones: &[Bone; 3], w: [f64; 3], p: DVec3) -> DVec3 {
    let pivot = bones[0].rotation;
    let (mut real, mut dual) = (DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0));
    for (b, w) in bones.iter().zip(w) {
        let q = if b.rotation.dot(pivot) < 0.0 { -b.rotation } else { b.rotation };
        let t = DQuat::from_xyzw(b.translation.x, b.translation.y, b.translation.z, 0.0);
        real += q * w;
        dual += (t * q) * (0.5 * w);
    }
    let norm = real.length();
    let (real, dual) = (real * (1.0 / norm), dual * (1.0 / norm));
    let t = (dual * 2.0) * real.conjugate();
    real * p + DVec3::new(t.x, t.y, t.z)
}

/// The skinned limb at `size`; `seed` perturbs the bulges and draws the noise.
pub fn limb(size: Size, seed: u64, noise: bool) -> Scenario {
    limb_posed(size, seed, noise, ELBOW_DEGREES, TWIST_DEGREES)
}

/// [`limb`] with another elbow bend and wrist twist (degrees).
pub fn limb_posed(size: Size, seed: u64, noise: bool, elbow_degrees: f64, twist_degrees: f64) -> Scenario {
    limb_grid(size.pick(33, 81), size.pick(12, 24), seed, noise, elbow_degrees, twist_degrees)
}

/// [`limb`] with about `points` points (at least the small size's): the large size's loops and segments scaled
/// alike, so the quads keep their shape (100 000 points: 585 loops of 171 segments), for timing runs.
pub fn limb_with_points(points: usize, seed: u64, noise: bool) -> Scenario {
    let scale = (points as f64 / (81.0 * 24.0)).sqrt();
    let rings = ((81.0 * scale).round() as usize).max(33);
    let segments = ((24.0 * scale).round() as usize).max(12);
    limb_grid(rings, segments, seed, noise, ELBOW_DEGREES, TWIST_DEGREES)
}

/// The limb with `rings` edge loops of `segments` segments.
fn limb_grid(
    rings: usize,
    segments: usize,
    seed: u64,
    noise: bool,
    elbow_degrees: f64,
    twist_degrees: f64,
) -> Scenario {
    // The peers' iterations: near their best joint error (10-20, measured); the method runs its defaults to its
    // limit (the cap of 200 is its `settings.iterations`).
    let iterations = 20;
    let phase = (seed % 1000) as f64 * 1e-3;
    // Ring positions: denser at the elbow and the wrist.
    let ring_x = |k: usize| {
        let t = 2.0 * k as f64 / (rings - 1) as f64 - 1.0;
        let x = 2.0 * (0.55 * t + 0.45 * t * t * t);
        x - 0.12 * (std::f64::consts::PI * (x - WRIST) / 0.7).sin() * (-(x - WRIST).powi(2) / 0.3).exp()
    };
    let radius = |x: f64| 0.38 * (1.0 + 0.14 * (2.6 * x + phase).cos()) * (1.0 - 0.18 * smoothstep(0.4, 2.0, x));
    let rest = grid_points(segments, rings, |s, k| {
        let (x, phi) = (ring_x(k), turn(s, segments));
        let r = radius(x);
        DVec3::new(x, r * phi.cos(), 0.78 * r * phi.sin())
    });
    let upper = Bone { rotation: DQuat::IDENTITY, translation: DVec3::ZERO };
    let fore = upper.then_rotate_about(DVec3::new(ELBOW, 0.0, 0.0), DQuat::from_rotation_z(elbow_degrees.to_radians()));
    let hand = fore.then_rotate_about(DVec3::new(WRIST, 0.0, 0.0), DQuat::from_rotation_x(twist_degrees.to_radians()));
    let bones = [upper, fore, hand];
    let skin: Vec<[f64; 3]> = rest.iter().map(|p| weights(p.x)).collect();
    let clean: Vec<DVec3> = rest.iter().zip(&skin).map(|(&p, &w)| lbs(&bones, w, p)).collect();
    let orientation: Vec<DVec3> = rest.iter().zip(&skin).map(|(&p, &w)| dqs(&bones, w, p)).collect();
    let topology = quad_grid(segments, rings, Wrap::Columns);
    let stencils = Stencils::from_polygons(&topology.counts, &topology.indices, rest.len()).expect("valid tube");
    let unit = stencils.mean_edge_length(&rest);
    let pose = if noise { cache_noise(&clean, CACHE_NOISE * unit, seed ^ 0x11b) } else { clean.clone() };
    let regions = Regions::from_skin(&stencils, &skin);
    let settings = Settings::default();
    Scenario {
        name: if noise { "limb_noisy" } else { "limb" }.into(),
        description: format!(
            "open limb ({rings} loops, denser at the joints) by 3-bone LBS: elbow {elbow_degrees} deg, wrist twist \
             {twist_degrees} deg{}; rest = straight limb, alpha 1",
            if noise { ", cache noise 0.1 mean edges" } else { "" }
        ),
        counts: topology.counts,
        indices: topology.indices,
        rest,
        pose,
        ground_truth: None,
        orientation_reference: Some(orientation),
        rest_settings: RestSettings::default(),
        settings,
        variants: Vec::new(),
        iterations,
        up_axis: UpAxis::Y,
        view: ViewDir::Orbit { azimuth_deg: 0.0, elevation_deg: 35.0 },
        regions: Some(regions.with_clean_pose(clean)),
    }
}
