//! The core never hands back non-finite points, and α is checked against its documented range [0, 1].

use glam::DVec3;
use patchrelax::{Error, Rest, RestSettings, Settings, Stencils, relax};

/// An n × n grid of quads with spacing `h` (coordinates multiplied in f32).
fn grid(n: usize, h: f32) -> (Vec<i32>, Vec<i32>, Vec<[f32; 3]>) {
    let at = |k: usize| f64::from(k as f32 * h);
    let m = patchrelax_meshgen::grid(n, n, |i, j| DVec3::new(at(i), at(j), 0.0));
    let points = m.points_f32();
    (m.counts, m.indices, points)
}

#[test]
fn a_result_beyond_f32_is_refused_naming_the_vertex() {
    // The pose spans almost the whole f32 range; its rest is twice as large, so restoring the rest layout
    // (α = 1) moves points past f32::MAX: finite in the f64 computation, infinite once written back as f32.
    let n = 5;
    let (counts, indices, pose) = grid(n, f32::MAX / 4.5);
    let rest: Vec<[f64; 3]> = pose.iter().map(|p| p.map(|c| 2.0 * f64::from(c))).collect();
    let stencils = Stencils::from_polygons(&counts, &indices, pose.len()).unwrap();
    let settings = Settings { iterations: 40, ..Settings::default() };
    let prepared = Rest::new(&stencils, &rest, &RestSettings::default()).unwrap();
    let mut points = pose.clone();
    let err = relax(&stencils, &prepared, &mut points, &settings).expect_err("points past f32::MAX must be refused");
    match err {
        Error::NonFiniteResult { vertex, iterations, .. } => {
            assert!(vertex < points.len());
            assert_eq!(iterations, 40);
            assert!(!points[vertex].iter().all(|c| c.is_finite()), "vertex {vertex} is the first non-finite one");
            assert!(points[..vertex].iter().all(|p| p.iter().all(|c| c.is_finite())));
        }
        other => panic!("expected NonFiniteResult, got {other}"),
    }
    // The same case in f64 stays finite and is returned.
    let mut wide: Vec<[f64; 3]> = pose.iter().map(|p| p.map(f64::from)).collect();
    relax(&stencils, &prepared, &mut wide, &settings).unwrap();
}

#[test]
fn alpha_outside_zero_one_is_refused() {
    let (counts, indices, pose) = grid(4, 1.0);
    let stencils = Stencils::from_polygons(&counts, &indices, pose.len()).unwrap();
    for alpha in [-0.5, 1.0 + 1e-9, 1e10, 1e12] {
        let settings = Settings { alpha, ..Settings::default() };
        let err = settings.validate(pose.len()).expect_err("alpha out of range");
        assert!(matches!(err, Error::BadSetting { name: "alpha", .. }), "{err}");
        let prepared = Rest::new(&stencils, &pose, &RestSettings::default()).unwrap();
        let mut p = pose.clone();
        assert!(relax(&stencils, &prepared, &mut p, &settings).is_err());
        assert_eq!(p, pose, "a refused run leaves the points untouched");
    }
    for alpha in [0.0, 0.5, 1.0] {
        Settings { alpha, ..Settings::default() }.validate(pose.len()).unwrap();
    }
}
