//! Real third-party meshes (the repository's `tests/data/`) deformed and relaxed back toward their rest: a
//! twisted Suzanne and a twisted OpenSubdiv pawn, both with noise, recover their rest edge lengths with the defaults.

mod common;

use common::{Rng, mean_edge, read_usda};
use glam::{DQuat, DVec3};
use patchrelax::metrics::edge_length_error;
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};

/// Twist about `axis` through the mesh centroid, angle growing linearly along the axis (`degrees` end to end).
fn twist(points: &[DVec3], axis: DVec3, degrees: f64) -> Vec<DVec3> {
    let (lo, hi) =
        points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.dot(axis)), h.max(p.dot(axis))));
    let centre = points.iter().sum::<DVec3>() / points.len() as f64;
    points
        .iter()
        .map(|p| {
            let t = (p.dot(axis) - lo) / (hi - lo) - 0.5;
            centre + DQuat::from_axis_angle(axis, t * degrees.to_radians()) * (*p - centre)
        })
        .collect()
}

fn relaxed_error(name: &str, deform: impl Fn(&[DVec3]) -> Vec<DVec3>, settings: &Settings) -> (f64, f64) {
    let mesh = read_usda(name);
    let st = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let l = mean_edge(&st, &mesh.points);
    let mut rng = Rng::new(3);
    let mut pose: Vec<DVec3> = deform(&mesh.points).into_iter().map(|p| p + 0.08 * l * rng.gaussian3()).collect();
    let before = edge_length_error(&st, &pose, &mesh.points).unwrap().mean;
    let rest = Rest::new(&st, &mesh.points, &RestSettings::default()).unwrap();
    relax(&st, &rest, &mut pose, settings).unwrap();
    assert!(pose.iter().all(|p| p.is_finite()));
    let after = edge_length_error(&st, &pose, &mesh.points).unwrap().mean;
    eprintln!("{name}: mean edge error {before:.4} -> {after:.4}");
    (before, after)
}

#[test]
fn twisted_suzanne_recovers_its_edge_lengths() {
    let s = Settings { iterations: 100, ..Settings::default() };
    let (before, after) = relaxed_error("suzanne_cc1.usda", |p| twist(p, DVec3::Y, 60.0), &s);
    assert!(after < 0.25 * before, "edge error {before} -> {after}");
}

#[test]
fn twisted_pawn_recovers_its_edge_lengths_in_surface_mode_too() {
    for surface_blend in [0.0, 0.8] {
        let s = Settings { iterations: 100, surface_blend, ..Settings::default() };
        let (before, after) = relaxed_error("osd_catmark_pawn.usda", |p| twist(p, DVec3::Z, 45.0), &s);
        assert!(after < 0.25 * before, "beta {surface_blend}: edge error {before} -> {after}");
    }
}
