//! Nesterov acceleration reaches the plain loop's result in far fewer iterations and lands on
//! the same fixed point; the fold guard keeps every face within its cone of the input orientation; both keep pinned
//! and masked-out vertices where they are and do not depend on the thread count.

mod common;

use common::{Rng, grid, mean_edge};
use glam::DVec3;
use patchrelax::metrics::edge_length_error;
use patchrelax::polygon::newell_normal;
use patchrelax::{Acceleration, Rest, RestSettings, Settings, Stencils, relax};

/// A wavy 24×24 grid (rest) and a strongly noisy pose of it (σ = 0.4 mean edges, in plane and out of it).
fn noisy_grid() -> (Stencils, Vec<DVec3>, Vec<DVec3>) {
    let xs: Vec<f64> = (0..24).map(|i| i as f64).collect();
    let mesh = grid(&xs, &xs, |x, y| 2.0 * (0.3 * x).sin() * (0.2 * y).cos());
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let unit = mean_edge(&stencils, &mesh.points);
    let mut rng = Rng::new(12);
    let pose = mesh.points.iter().map(|p| *p + 0.4 * unit * rng.gaussian3()).collect();
    (stencils, mesh.points, pose)
}

fn relaxed(stencils: &Stencils, rest: &[DVec3], pose: &[DVec3], s: &Settings) -> Vec<DVec3> {
    let prepared = Rest::new(stencils, rest, &RestSettings::default()).unwrap();
    let mut x = pose.to_vec();
    relax(stencils, &prepared, &mut x, s).unwrap();
    assert!(x.iter().all(|p| p.is_finite()));
    x
}

fn error(stencils: &Stencils, x: &[DVec3], rest: &[DVec3]) -> f64 {
    edge_length_error(stencils, x, rest).unwrap().mean
}

/// The noisy grid's rest and a wide clump: every point pulled towards the centre, strongest there (a low-frequency
/// error, the slow mode of a Jacobi iteration).
fn clumped_grid() -> (Stencils, Vec<DVec3>, Vec<DVec3>) {
    let (stencils, rest, _) = noisy_grid();
    let centre = DVec3::new(11.5, 11.5, 0.0);
    let pull = |p: DVec3| {
        let d = centre - DVec3::new(p.x, p.y, 0.0);
        p + 0.6 * d * (-d.length_squared() / 50.0).exp()
    };
    let pose = rest.iter().map(|&p| pull(p)).collect();
    (stencils, rest, pose)
}

#[test]
fn nesterov_reaches_the_plain_result_in_a_third_of_the_iterations() {
    let (stencils, rest, pose) = clumped_grid();
    // Every iteration run, nothing held: the acceleration's effect alone.
    let base = Settings { tolerance: None, hold_rigid: false, ..Settings::default() };
    let plain = |k| {
        let s = Settings { iterations: k, acceleration: Acceleration::Off, ..base.clone() };
        error(&stencils, &relaxed(&stencils, &rest, &pose, &s), &rest)
    };
    let fast = Settings { iterations: 30, acceleration: Acceleration::Nesterov, ..base.clone() };
    let accelerated = error(&stencils, &relaxed(&stencils, &rest, &pose, &fast), &rest);
    let (start, plain30, plain90) = (error(&stencils, &pose, &rest), plain(30), plain(90));
    assert!(plain90 < 0.5 * start, "the plain loop must make progress: {plain90} vs {start}");
    assert!(accelerated < 0.7 * plain30, "nesterov 30 iterations {accelerated} vs plain 30 iterations {plain30}");
    assert!(accelerated < 1.1 * plain90, "nesterov 30 iterations {accelerated} vs plain 90 iterations {plain90}");
}

#[test]
fn nesterov_converges_to_a_fixed_point_as_good_as_the_plain_one() {
    let (stencils, rest, pose) = clumped_grid();
    let long = |acceleration| {
        // The plain loop's slowest mode decays by ~0.1 % per iteration here: 1e-5 is near its fixed point. Nothing
        // held, so the fixed point is the rest's (with the rigid hold the clump's surroundings keep the pose).
        let s = Settings {
            iterations: 8000,
            tolerance: Some(1e-5),
            acceleration,
            hold_rigid: false,
            ..Settings::default()
        };
        let prepared = Rest::new(&stencils, &rest, &RestSettings::default()).unwrap();
        let mut x = pose.clone();
        let stats = relax(&stencils, &prepared, &mut x, &s).unwrap();
        (error(&stencils, &x, &rest), stats)
    };
    let ((plain, plain_stats), (fast, fast_stats)) = (long(Acceleration::Off), long(Acceleration::Nesterov));
    assert!(plain_stats.converged && fast_stats.converged, "{plain_stats:?} {fast_stats:?}");
    assert!(fast_stats.iterations * 3 < plain_stats.iterations, "{fast_stats:?} vs {plain_stats:?}");
    // The fixed points are the rest up to a rigid motion: the same (near-zero) edge error.
    assert!(fast < 1e-3 && plain < 1e-3, "edge errors {fast} and {plain}");
}

#[test]
fn no_face_turns_beyond_its_cone_of_the_input() {
    let (stencils, rest, pose) = noisy_grid();
    // A pose with a hard fold: the right half of the noisy grid flipped over the line x = 11.5; relaxing towards
    // the flat-ish rest turns faces along the crease a long way.
    let pose: Vec<DVec3> =
        pose.iter().map(|p| if p.x > 11.5 { DVec3::new(23.0 - p.x, p.y, p.z + 3.0) } else { *p }).collect();
    let normal =
        |x: &[DVec3], f: usize| newell_normal(stencils.face(f).iter().map(|&v| x[v as usize])).normalize_or_zero();
    let worst_turn = |x: &[DVec3]| {
        (0..stencils.face_count())
            .map(|f| normal(x, f).dot(normal(&pose, f)).clamp(-1.0, 1.0).acos().to_degrees())
            .fold(0.0, f64::max)
    };
    let free = relaxed(&stencils, &rest, &pose, &Settings { iterations: 60, ..Settings::default() });
    assert!(worst_turn(&free) > 60.0, "the test needs a pose whose relaxation turns faces: {}", worst_turn(&free));
    for acceleration in [Acceleration::Off, Acceleration::Nesterov] {
        let s = Settings { iterations: 60, max_face_turn: Some(30.0), acceleration, ..Settings::default() };
        let guarded = relaxed(&stencils, &rest, &pose, &s);
        assert!(worst_turn(&guarded) <= 30.0 + 1e-9, "{acceleration:?}: a face turned {}", worst_turn(&guarded));
        assert!(error(&stencils, &guarded, &rest) < error(&stencils, &pose, &rest), "{acceleration:?}: no progress");
    }
}

#[test]
fn pinned_and_masked_vertices_stay_and_threads_do_not_matter() {
    let (stencils, rest, pose) = noisy_grid();
    let mask: Vec<f64> = (0..pose.len()).map(|i| if i % 7 == 0 { 0.0 } else { 1.0 }).collect();
    let s = Settings {
        iterations: 40,
        pin_boundary: true,
        mask: Some(mask.clone()),
        acceleration: Acceleration::Nesterov,
        max_face_turn: Some(60.0),
        ..Settings::default()
    };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| relaxed(&stencils, &rest, &pose, &s))
    };
    let one = run(1);
    assert_eq!(one, run(3), "thread count changed the result");
    for i in 0..pose.len() {
        if mask[i] == 0.0 || stencils.is_boundary(i) {
            assert_eq!(one[i], pose[i], "vertex {i} moved");
        }
    }
    assert!(one.iter().zip(&pose).any(|(a, b)| a != b));
}

#[test]
fn a_turn_limit_outside_its_range_is_refused() {
    let (stencils, rest, pose) = noisy_grid();
    let prepared = Rest::new(&stencils, &rest, &RestSettings::default()).unwrap();
    for bad in [0.0, -5.0, 181.0, f64::NAN] {
        let mut x = pose.clone();
        let e = relax(&stencils, &prepared, &mut x, &Settings { max_face_turn: Some(bad), ..Settings::default() });
        assert!(e.unwrap_err().to_string().contains("maxFaceTurn"), "{bad}");
    }
}
