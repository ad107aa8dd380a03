//! The block kernels against the reference implementation: for every mode, `relax` (plan, block kernels
//! and exact path) and `reference::relax` (the scalar per-vertex code) agree to ≤ 1e-6 mean edge lengths after 20
//! iterations, on generated meshes (closed quads, open quads with graded spans, triangles, mixed valences), a real
//! mesh and random polygon meshes. Each case also checks that the block kernels did the work (a test of a fast path
//! that is never taken could not fail).

mod common;

use common::{Config, Mesh, Rng, grid, mean_edge, read_usda, tri_lattice};
use glam::DVec3;
use patchrelax::{Acceleration, Rest, RestSettings, RotationMode, Settings, Stencils, SurfaceMode, reference, relax};
use patchrelax_meshgen::FaceEdit;
use proptest::prelude::*;

/// Largest allowed deviation between the two paths, in mean edge lengths (the bound).
const TOLERANCE: f64 = 1e-6;

/// Quad torus `nu × nv` (closed, valence 4 everywhere).
fn torus(nu: usize, nv: usize) -> Mesh {
    patchrelax_meshgen::torus(nu, nv, 2.0, 0.7)
}

/// Every mode the kernels cover, plus the ones that run the reference loop throughout.
fn modes() -> Vec<(&'static str, Config)> {
    let mut out = Vec::new();
    for (name, base) in [("default", Config::default()), ("literal", Config::literal())] {
        for alpha in [1.0, 0.5, 0.0] {
            for beta in [0.0, 0.8, 1.0] {
                out.push((
                    name,
                    base.with(Settings { alpha, surface_blend: beta, iterations: 20, ..base.run.clone() }),
                ));
            }
        }
        out.push((
            name,
            base.with(Settings { pin_boundary: true, surface_blend: 0.8, iterations: 20, ..base.run.clone() }),
        ));
        out.push((name, base.rotation(RotationMode::Fit).with(Settings { iterations: 20, ..base.run.clone() })));
    }
    let d = Config::default();
    out.push(("no smoothing", d.with(Settings { rotation_smoothing: false, iterations: 20, ..Settings::default() })));
    out.push(("lift", d.with(Settings { surface_mode: SurfaceMode::Lift, surface_blend: 0.5, ..Settings::default() })));
    out.push(("step", d.with(Settings { step: 0.8, ..Settings::default() })));
    // The iteration end (fold guard, momentum) is shared by both loops.
    let nesterov = Settings { acceleration: Acceleration::Nesterov, ..Settings::default() };
    out.push(("nesterov", d.with(nesterov.clone())));
    out.push(("fold-free", d.with(Settings { max_face_turn: Some(45.0), ..Settings::default() })));
    out.push((
        "nesterov fold-free",
        d.rotation(RotationMode::Fit).with(Settings { max_face_turn: Some(30.0), ..nesterov }),
    ));
    out
}

/// Relax `pose` both ways; return (max deviation in mean edges, block vertices).
fn compare(mesh: &Mesh, rest_points: &[DVec3], pose: &[DVec3], config: &Config) -> (f64, usize) {
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let rest = Rest::new(&stencils, rest_points, &config.rest).unwrap();
    let settings = &config.run;
    let (mut fast, mut slow) = (pose.to_vec(), pose.to_vec());
    let a = relax(&stencils, &rest, &mut fast, settings).unwrap();
    let b = reference::relax(&stencils, &rest, &mut slow, settings).unwrap();
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.skipped_updates, b.skipped_updates, "{settings:?}");
    assert_eq!(a.frozen_vertices, b.frozen_vertices);
    let unit = mean_edge(&stencils, rest_points);
    let dev = fast.iter().zip(&slow).map(|(p, q)| (*p - *q).length() / unit).fold(0.0, f64::max);
    (dev, rest.block_vertices())
}

fn noisy(points: &[DVec3], sigma: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = Rng::new(seed);
    points.iter().map(|p| *p + rng.gaussian3() * sigma).collect()
}

/// A rest (the mesh with noise), a pose (the mesh bent, twisted and with more noise, so rotations vary from vertex
/// to vertex) and a mask with every kind of value, for `mesh` of mean edge `edge`.
fn rest_pose_mask(mesh: &Mesh, edge: f64) -> (Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
    let rest = noisy(&mesh.points, 0.05 * edge, 1);
    let pose: Vec<DVec3> = noisy(&mesh.points, 0.2 * edge, 2)
        .iter()
        .map(|p| {
            let a = 0.3 * p.z;
            DVec3::new(p.x * a.cos() - p.y * a.sin(), p.x * a.sin() + p.y * a.cos(), p.z + 0.05 * p.x * p.x)
        })
        .collect();
    let mask: Vec<f64> = (0..mesh.points.len()).map(|i| [1.0, 0.5, 0.0, 1.0, 0.25][i % 5]).collect();
    (rest, pose, mask)
}

/// Every mode on `mesh`, masked and not, against the reference.
fn check_mesh(name: &str, mesh: &Mesh, edge: f64) {
    let (rest, pose, mask) = rest_pose_mask(mesh, edge);
    for (mode, s) in modes() {
        for masked in [false, true] {
            let s = s.with(Settings { mask: masked.then(|| mask.clone()), ..s.run.clone() });
            let (dev, blocks) = compare(mesh, &rest, &pose, &s);
            let covered = !patchrelax::has_block_kernels(&s.run) || blocks > 0;
            assert!(covered, "{name} {mode}: no vertex ran on the block kernels");
            assert!(dev <= TOLERANCE, "{name} {mode} masked={masked}: fast path {dev:e} mean edges from the reference");
        }
    }
}

#[test]
fn closed_quad_torus_agrees_in_every_mode() {
    check_mesh("torus", &torus(24, 16), 0.5);
}

#[test]
fn open_graded_grid_agrees_in_every_mode() {
    let xs = common::graded(14, 1.1);
    let ys = common::graded(11, 0.93);
    check_mesh("grid", &grid(&xs, &ys, |x, y| 0.1 * (x * 0.7).sin() * (y * 0.5).cos()), 1.0);
}

#[test]
fn triangle_lattice_agrees_in_every_mode() {
    let mut m = tri_lattice(14, 12);
    for p in &mut m.points {
        p.z = 0.3 * (p.x * 0.6).sin() + 0.2 * (p.y * 0.4).cos();
    }
    check_mesh("triangles", &m, 1.0);
}

#[test]
fn real_mesh_with_mixed_valences_agrees_in_every_mode() {
    let m = read_usda("suzanne_cc1.usda");
    let stencils = Stencils::from_polygons(&m.counts, &m.indices, m.points.len()).unwrap();
    let edge = mean_edge(&stencils, &m.points);
    check_mesh("suzanne_cc1", &m, edge);
}

#[test]
fn kernels_cover_every_interior_valence_they_claim() {
    // Suzanne (subdivided once): interior valences 3 to 6 with open eye rims.
    let m = read_usda("suzanne_cc1.usda");
    let stencils = Stencils::from_polygons(&m.counts, &m.indices, m.points.len()).unwrap();
    let rest = Rest::new(&stencils, &m.points, &RestSettings::default()).unwrap();
    let interior = (0..stencils.len()).filter(|&i| !stencils.is_boundary(i) && !stencils.is_frozen(i)).count();
    // All but the last partial block of each valence run on the kernels.
    assert!(rest.block_vertices() + 6 * 8 >= interior, "{} of {interior}", rest.block_vertices());
}

/// A random quad/triangle mesh (a jittered grid, some quads split, some dropped) and its rest and pose.
fn random_mesh() -> impl Strategy<Value = (Mesh, Vec<DVec3>, u64)> {
    (3usize..9, 3usize..9, proptest::collection::vec(0u8..6, 64), any::<u64>()).prop_map(|(nx, ny, kinds, seed)| {
        let xs: Vec<f64> = (0..nx).map(|i| i as f64).collect();
        let ys: Vec<f64> = (0..ny).map(|i| i as f64).collect();
        let g = grid(&xs, &ys, |x, y| 0.3 * (x + 2.0 * y).sin());
        let topology = g.topology().edited(|f| match kinds[f % kinds.len()] {
            0 if f > 0 => FaceEdit::Drop,
            1 => FaceEdit::Split,
            _ => FaceEdit::Keep,
        });
        let mesh = Mesh::new(topology, g.points);
        let pose = noisy(&mesh.points, 0.3, seed);
        (mesh, pose, seed)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn random_meshes_agree(case in random_mesh(), mode in 0usize..20) {
        let (mesh, pose, seed) = case;
        let rest = noisy(&mesh.points, 0.05, seed ^ 1);
        let modes = modes();
        let (_, s) = &modes[mode % modes.len()];
        let (dev, _) = compare(&mesh, &rest, &pose, s);
        prop_assert!(dev <= TOLERANCE, "{dev:e} mean edges ({s:?})");
    }
}

/// The spoke transfer (the defaults' rigging mode) on the block kernels against the reference: every iteration run,
/// with and without rotation smoothing, the tangent surface mode, the `fit` rotation and a mask, on the torus (all
/// blocks) and Suzanne (mixed valences, boundaries, exact vertices): the two paths agree to [`SPOKE_TOLERANCE`]
/// mean edge lengths, round-off of the f64 arithmetic (the reference's own order of sums and `1/√x`).
#[test]
fn spoke_transfer_kernels_agree_with_the_reference_to_round_off() {
    let suzanne = read_usda("suzanne_cc1.usda");
    let st = Stencils::from_polygons(&suzanne.counts, &suzanne.indices, suzanne.points.len()).unwrap();
    let edge = mean_edge(&st, &suzanne.points);
    let mut worst: f64 = 0.0;
    for (name, mesh, edge) in [("torus", torus(24, 16), 0.5), ("suzanne_cc1", suzanne, edge)] {
        let (rest, pose, mask) = rest_pose_mask(&mesh, edge);
        let every = Settings { iterations: 40, tolerance: None, ..Settings::default() };
        let d = Config::default();
        for (mode, config) in [
            ("defaults", d.with(every.clone())),
            ("no smoothing", d.with(Settings { rotation_smoothing: false, ..every.clone() })),
            ("surface 0.8", d.with(Settings { surface_blend: 0.8, ..every.clone() })),
            ("alpha 0.5", d.with(Settings { alpha: 0.5, ..every.clone() })),
            ("fit", d.rotation(RotationMode::Fit).with(every.clone())),
            ("masked", d.with(Settings { mask: Some(mask.clone()), ..every.clone() })),
        ] {
            assert!(patchrelax::has_block_kernels(&config.run), "{mode}");
            let (dev, blocks) = compare(&mesh, &rest, &pose, &config);
            assert!(blocks > 0, "{name} {mode}: no vertex ran on the block kernels");
            assert!(dev <= SPOKE_TOLERANCE, "{name} {mode}: fast path {dev:e} mean edges from the reference");
            worst = worst.max(dev);
        }
    }
    eprintln!("spoke transfer: worst deviation {worst:e} mean edges");
}

/// Bound of [`spoke_transfer_kernels_agree_with_the_reference_to_round_off`], in mean edge lengths.
const SPOKE_TOLERANCE: f64 = 1e-12;
