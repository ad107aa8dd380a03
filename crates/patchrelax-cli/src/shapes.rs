//! Procedural input geometry for `demo` and `bench`: a graded quad tube posed by two-bone linear blend skinning,
//! and a noisy quad torus (lattices and parametrisations from `patchrelax-meshgen`). Deterministic (no random
//! state), so runs are comparable.

use glam::DVec3;
use patchrelax_meshgen::{grid_points, to_f32, torus_point, tube_points, turn};

/// A tube along +x of `length` and `radius`, `nu` points around and `nv` rings along (vertex `j * nu + i`, the
/// lattice of `patchrelax_meshgen::tube`); rings are graded (denser near the middle, where the joint is), so spans
/// are uneven.
pub fn tube(nu: usize, nv: usize, length: f64, radius: f64) -> Vec<[f32; 3]> {
    to_f32(&tube_points(nu, nv, length, radius, 1.3))
}

/// Two-bone linear blend skinning of `rest` (a shape along +x): bone 2 starts at `joint` on the x axis and is
/// bent by `bend` radians about z and twisted by `twist` radians about x; its weight ramps smoothly from 0 to 1
/// over `joint ± blend`. LBS collapses and shears the blend region: the artefact relaxation cleans up.
pub fn skin(rest: &[[f32; 3]], joint: f64, blend: f64, bend: f64, twist: f64) -> Vec<[f32; 3]> {
    let (cb, sb, ct, st) = (bend.cos(), bend.sin(), twist.cos(), twist.sin());
    rest.iter()
        .map(|p| {
            let (x, y, z) = (p[0] as f64 - joint, p[1] as f64, p[2] as f64);
            // Twist about x, then bend about z, around the joint.
            let (y1, z1) = (ct * y - st * z, st * y + ct * z);
            let (x2, y2) = (cb * x - sb * y1, sb * x + cb * y1);
            let moved = [x2 + joint, y2, z1];
            let t = ((x + blend) / (2.0 * blend)).clamp(0.0, 1.0);
            let w = t * t * (3.0 - 2.0 * t);
            let still = [p[0] as f64, y, z];
            [
                ((1.0 - w) * still[0] + w * moved[0]) as f32,
                ((1.0 - w) * still[1] + w * moved[1]) as f32,
                ((1.0 - w) * still[2] + w * moved[2]) as f32,
            ]
        })
        .collect()
}

/// A torus with `nu × nv` points (major radius 1, minor radius 0.35) and a deterministic bumpy minor radius: vertex
/// `j * nu + i` at tube angle `2π i / nu` and axis angle `2π j / nv` (the lattice of
/// `patchrelax_meshgen::torus_topology(nv, nu)`).
pub fn torus(nu: usize, nv: usize) -> Vec<[f32; 3]> {
    let points: Vec<DVec3> = grid_points(nu, nv, |i, j| {
        let (a, b) = (turn(i, nu), turn(j, nv));
        torus_point(1.0, 0.35 * (1.0 + 0.08 * (5.0 * b).sin() * (3.0 * a).cos()), b, a)
    });
    to_f32(&points)
}

/// Frame `k` of an animated torus: a travelling wave plus per-vertex noise of amplitude `noise`.
pub fn torus_pose(rest: &[[f32; 3]], k: usize, noise: f64) -> Vec<[f32; 3]> {
    let phase = 0.3 * k as f64;
    rest.iter()
        .enumerate()
        .map(|(i, p)| {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let wave = 0.1 * (3.0 * x.atan2(y) + phase).sin();
            [
                (x + noise * hash(i, k, 1)) as f32,
                (y + noise * hash(i, k, 2)) as f32,
                (z + wave + noise * hash(i, k, 3)) as f32,
            ]
        })
        .collect()
}

/// A deterministic value in [-1, 1] for (i, k, s).
pub fn hash(i: usize, k: usize, s: usize) -> f64 {
    let mut v =
        (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (k as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ s as u64;
    v ^= v >> 31;
    v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    v ^= v >> 29;
    (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}
