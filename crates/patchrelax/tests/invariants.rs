//! The invariants of docs/method.md §10, end to end through `Stencils`, `Rest` and `relax`.

mod common;

use common::{Config, Mesh, Rng, graded, grid, mean_edge};
use glam::{DMat3, DQuat, DVec3};
use patchrelax::{Acceleration, Rest, RestSettings, RotationMode, Settings, Stencils, relax};

fn stencils(m: &Mesh) -> Stencils {
    Stencils::from_polygons(&m.counts, &m.indices, m.points.len()).unwrap()
}

fn run(m: &Mesh, rest: &[DVec3], pose: &[DVec3], c: &Config) -> Vec<DVec3> {
    let st = stencils(m);
    let r = Rest::new(&st, rest, &c.rest).unwrap();
    let mut x = pose.to_vec();
    relax(&st, &r, &mut x, &c.run).unwrap();
    x
}

fn max_diff(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (*p - *q).length()).fold(0.0, f64::max)
}

/// A bumpy graded quad grid (non-planar, non-uniform spans) with an irregular patch of triangles.
fn bumpy() -> Mesh {
    grid(&graded(8, 1.15), &graded(7, 0.9), |x, y| 0.3 * (0.7 * x).sin() * (0.5 * y).cos())
}

fn noisy(m: &Mesh, sigma: f64, seed: u64) -> Vec<DVec3> {
    let st = stencils(m);
    let l = mean_edge(&st, &m.points);
    let mut rng = Rng::new(seed);
    m.points.iter().map(|p| *p + sigma * l * rng.gaussian3()).collect()
}

fn all_settings() -> Vec<Config> {
    let mut out = Vec::new();
    for base in [Config::default(), Config::literal()] {
        for rotation_mode in [RotationMode::Frames, RotationMode::Fit] {
            for surface_blend in [0.0, 0.8, 1.0] {
                for pin_boundary in [false, true] {
                    let run = Settings { surface_blend, pin_boundary, iterations: 7, ..base.run.clone() };
                    out.push(base.rotation(rotation_mode).with(run));
                }
            }
        }
    }
    out
}

fn rotation() -> DMat3 {
    DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(0.3, -0.8, 0.5).normalize(), 1.3))
}

#[test]
fn pose_equal_to_rest_is_a_fixed_point_for_alpha_one() {
    let m = bumpy();
    for s in all_settings() {
        let out = run(&m, &m.points, &m.points, &s);
        assert!(max_diff(&out, &m.points) < 1e-13, "{s:?}: {}", max_diff(&out, &m.points));
    }
}

#[test]
fn rigidly_moved_rest_is_a_fixed_point_for_alpha_one() {
    let m = bumpy();
    let (q, t) = (rotation(), DVec3::new(3.0, -1.0, 2.0));
    let pose: Vec<DVec3> = m.points.iter().map(|p| q * *p + t).collect();
    for s in all_settings() {
        let out = run(&m, &m.points, &pose, &s);
        assert!(max_diff(&out, &pose) < 1e-12, "{s:?}: {}", max_diff(&out, &pose));
    }
}

#[test]
fn relaxation_is_equivariant_under_rigid_motion_scale_and_mirroring() {
    let m = bumpy();
    let pose = noisy(&m, 0.1, 3);
    let (q, t) = (rotation(), DVec3::new(-2.0, 0.5, 1.0));
    let mirror = DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0));
    for s in all_settings() {
        for alpha in [0.0, 0.5, 1.0] {
            let s = s.with(Settings { alpha, ..s.run.clone() });
            let base = run(&m, &m.points, &pose, &s);
            let moved_pose: Vec<DVec3> = pose.iter().map(|p| q * *p + t).collect();
            let out = run(&m, &m.points, &moved_pose, &s);
            let expected: Vec<DVec3> = base.iter().map(|p| q * *p + t).collect();
            assert!(max_diff(&out, &expected) < 1e-11, "pose motion {s:?}: {}", max_diff(&out, &expected));

            let moved_rest: Vec<DVec3> = m.points.iter().map(|p| q * *p + t).collect();
            let out = run(&m, &moved_rest, &pose, &s);
            assert!(max_diff(&out, &base) < 1e-11, "rest motion {s:?}: {}", max_diff(&out, &base));

            let scaled = |v: &[DVec3]| v.iter().map(|p| 2.5 * *p).collect::<Vec<_>>();
            let out = run(&m, &scaled(&m.points), &scaled(&pose), &s);
            assert!(max_diff(&out, &scaled(&base)) < 1e-11, "scale {s:?}");

            // Same topology, mirrored geometry (the stars' winding now runs clockwise).
            let mm = m.clone();
            let mir = |v: &[DVec3]| v.iter().map(|p| mirror * *p).collect::<Vec<_>>();
            let out = run(&mm, &mir(&m.points), &mir(&pose), &s);
            assert!(max_diff(&out, &mir(&base)) < 1e-11, "mirror {s:?}: {}", max_diff(&out, &mir(&base)));
        }
    }
}

#[test]
fn alpha_zero_step_is_half_way_to_the_weighted_average() {
    let m = bumpy();
    let pose = noisy(&m, 0.2, 4);
    let st = stencils(&m);
    for base in [Config::default(), Config::literal()] {
        let s = Settings { alpha: 0.0, iterations: 1, ..base.run };
        let rest = Rest::new(&st, &m.points, &base.rest).unwrap();
        let mut out = pose.clone();
        relax(&st, &rest, &mut out, &s).unwrap();
        for i in 0..pose.len() {
            let w = rest.weights(&st, i);
            let avg: DVec3 = st.ring(i).iter().zip(w).map(|(&j, w)| pose[j as usize] * *w).sum();
            let expected = 0.5 * pose[i] + 0.5 * avg;
            assert!((out[i] - expected).length() < 1e-14, "vertex {i}");
        }
    }
}

#[test]
fn one_step_is_affine_in_alpha() {
    let m = bumpy();
    let pose = noisy(&m, 0.2, 5);
    for rotation_mode in [RotationMode::Frames, RotationMode::Fit] {
        let s = |alpha| {
            Config::default().rotation(rotation_mode).with(Settings { alpha, iterations: 1, ..Settings::default() })
        };
        let (y0, y1, yh) = (
            run(&m, &m.points, &pose, &s(0.0)),
            run(&m, &m.points, &pose, &s(1.0)),
            run(&m, &m.points, &pose, &s(0.3)),
        );
        for i in 0..pose.len() {
            assert!((yh[i] - (y0[i] + 0.3 * (y1[i] - y0[i]))).length() < 1e-14);
        }
    }
}

#[test]
fn tensor_product_grid_is_a_fixed_point_of_span_aware_smoothing() {
    let m = grid(&graded(9, 1.3), &[0.0, 0.2, 1.0, 1.1, 3.0, 3.5, 3.6], |_, _| 0.0);
    let st = stencils(&m);
    let s = Config::default().with(Settings { alpha: 0.0, pin_boundary: true, iterations: 50, ..Settings::default() });
    let rest = Rest::new(&st, &m.points, &s.rest).unwrap();
    // v_i = 0 at every interior and straight-boundary vertex (corners excepted).
    for i in 0..m.points.len() {
        let v: DVec3 =
            st.ring(i).iter().zip(rest.weights(&st, i)).map(|(&j, w)| (m.points[j as usize] - m.points[i]) * *w).sum();
        if st.ring(i).len() > 2 {
            assert!(v.length() < 1e-14, "vertex {i}: {v}");
        }
    }
    let out = run(&m, &m.points, &m.points, &s);
    assert_eq!(max_diff(&out, &m.points), 0.0);
    // A uniform Laplacian evens the spans out.
    let mut x = m.points.clone();
    for _ in 0..50 {
        let y: Vec<DVec3> = (0..x.len())
            .map(|i| {
                if st.is_boundary(i) {
                    return x[i];
                }
                let ring = st.ring(i);
                x[i] + 0.5 * (ring.iter().map(|&j| x[j as usize]).sum::<DVec3>() / ring.len() as f64 - x[i])
            })
            .collect();
        x = y;
    }
    assert!(max_diff(&x, &m.points) > 0.1);
}

#[test]
fn planar_surface_mode_equals_the_3d_update_inside() {
    let m = grid(&graded(8, 1.2), &graded(6, 0.85), |_, _| 0.0);
    let st = stencils(&m);
    let pose: Vec<DVec3> = noisy(&m, 0.1, 6).into_iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect();
    for base in [Config::default(), Config::literal()] {
        for rotation_mode in [RotationMode::Frames, RotationMode::Fit] {
            let s =
                |b| base.rotation(rotation_mode).with(Settings { surface_blend: b, iterations: 1, ..base.run.clone() });
            let (a, b) = (run(&m, &m.points, &pose, &s(0.0)), run(&m, &m.points, &pose, &s(1.0)));
            for i in (0..pose.len()).filter(|&i| !st.is_boundary(i)) {
                assert!((a[i] - b[i]).length() < 1e-13, "{rotation_mode:?} vertex {i}: {}", (a[i] - b[i]).length());
            }
        }
    }
}

#[test]
fn literal_surface_target_lies_on_a_wedge_triangle_of_its_star() {
    let m = bumpy();
    let st = stencils(&m);
    let pose = noisy(&m, 0.15, 8);
    let s = Config::literal().with(Settings { surface_blend: 1.0, iterations: 1, ..Settings::literal() });
    let out = run(&m, &m.points, &pose, &s);
    for i in 0..pose.len() {
        let ring = st.ring(i);
        let wedges = if st.is_boundary(i) { ring.len() - 1 } else { ring.len() };
        let d = (0..wedges)
            .map(|k| {
                let (a, b) = (pose[ring[k] as usize], pose[ring[(k + 1) % ring.len()] as usize]);
                triangle_distance(out[i], pose[i], a, b)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-12, "vertex {i}: {d}");
    }
}

/// Distance from `p` to triangle (a, b, c) (only needs to be exact when `p` is on it).
fn triangle_distance(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let n = (b - a).cross(c - a);
    if n.length() < 1e-300 {
        return f64::INFINITY;
    }
    let nn = n.normalize();
    let h = (p - a).dot(nn);
    let q = p - h * nn;
    let inside = [(a, b), (b, c), (c, a)].iter().all(|&(u, v)| (v - u).cross(q - u).dot(n) >= -1e-12 * n.length());
    if inside { h.abs() } else { f64::INFINITY }
}

#[test]
fn restoration_error_falls_by_orders_of_magnitude_with_pinned_boundary() {
    let m = grid(&graded(8, 1.1), &graded(8, 0.95), |x, y| {
        0.4 * (-(x - 3.0).powi(2) / 4.0 - (y - 3.0).powi(2) / 4.0).exp()
    });
    let st = stencils(&m);
    let mut rng = Rng::new(11);
    let pose: Vec<DVec3> = m
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| if st.is_boundary(i) { *p } else { *p + 0.05 * rng.gaussian3() })
        .collect();
    let err = |k| {
        // The talk's restoration property: every iteration run (no tolerance stop), nothing of the noisy pose held.
        let s =
            Settings { iterations: k, pin_boundary: true, tolerance: None, hold_rigid: false, ..Settings::default() };
        max_diff(&run(&m, &m.points, &pose, &Config::default().with(s)), &m.points)
    };
    let (e0, e50, e200, e1000) = (max_diff(&pose, &m.points), err(50), err(200), err(1000));
    assert!(e50 < e0 / 20.0 && e200 < e50 / 50.0 && e1000 < 1e-12, "{e0} {e50} {e200} {e1000}");
}

#[test]
fn face_order_and_face_rotation_do_not_change_the_result() {
    let m = bumpy();
    let pose = noisy(&m, 0.1, 9);
    let mut faces: Vec<Vec<i32>> = m.indices.chunks(4).map(|f| f.to_vec()).collect();
    faces.reverse();
    let n = faces.len();
    faces.swap(0, n / 2);
    for (k, f) in faces.iter_mut().enumerate() {
        f.rotate_left(k % 4);
    }
    let shuffled = Mesh { indices: faces.concat(), ..m.clone() };
    for s in all_settings() {
        let (a, b) = (run(&m, &m.points, &pose, &s), run(&shuffled, &m.points, &pose, &s));
        assert_eq!(max_diff(&a, &b), 0.0, "{s:?}");
    }
}

#[test]
fn masked_and_frozen_vertices_never_move() {
    let mut m = bumpy();
    // Append a dangling fan that shares vertex 0 with the grid through a second fan: vertex 0 becomes frozen.
    let base = m.points.len() as i32;
    m.points.push(DVec3::new(-1.0, -1.0, 0.0));
    m.points.push(DVec3::new(-1.0, -2.0, 0.0));
    m.points.push(DVec3::new(5.0, 5.0, 5.0)); // isolated
    m.counts.push(3);
    m.indices.extend_from_slice(&[0, base, base + 1]);
    let st = stencils(&m);
    assert!(st.is_frozen(0) && st.is_frozen(base as usize + 2));
    let pose = noisy(&m, 0.2, 10);
    let mut mask = vec![1.0; pose.len()];
    mask[20] = 0.0;
    mask[21] = 0.5;
    for s in all_settings() {
        let s = s.with(Settings { mask: Some(mask.clone()), alpha: 0.3, ..s.run.clone() });
        let out = run(&m, &m.points, &pose, &s);
        for i in [0usize, 20, base as usize + 2] {
            assert_eq!(out[i], pose[i], "vertex {i} {s:?}");
        }
        assert_ne!(out[21], pose[21]);
    }
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    // Over 4096 vertices, so every parallel loop and sum (mean edge length, the Nesterov restart test) has several
    // blocks; the sums are added in a fixed order, so each thread count gives the same bits.
    let m = grid(&graded(90, 1.01), &graded(70, 0.99), |x, y| (0.1 * x).sin() + (0.13 * y).cos());
    assert!(m.points.len() > 4096);
    let pose = noisy(&m, 0.1, 12);
    let st = stencils(&m);
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let length = |n| pool(n).install(|| st.mean_edge_length(&pose)).to_bits();
    assert_eq!(length(1), length(2));
    assert_eq!(length(1), length(3));
    for s in [
        Config::default(),
        Config::default().rotation(RotationMode::Fit).with(Settings { surface_blend: 0.8, ..Settings::default() }),
        Config::default().with(Settings { acceleration: Acceleration::Nesterov, ..Settings::default() }),
    ] {
        let one = pool(1).install(|| run(&m, &m.points, &pose, &s));
        for n in [2, 3] {
            let many = pool(n).install(|| run(&m, &m.points, &pose, &s));
            assert_eq!(max_diff(&one, &many), 0.0, "{n} threads, {s:?}");
        }
    }
}

#[test]
fn grid_vertex_weights_match_the_worked_example() {
    // Vertex 4 of a 3×3 grid with spans E = 1, W = 2, N = 0.5, S = 3 (§9).
    let m = grid(&[-2.0, 0.0, 1.0], &[-3.0, 0.0, 0.5], |_, _| 0.0);
    let st = stencils(&m);
    let rest = Rest::new(&st, &m.points, &RestSettings::default()).unwrap();
    assert_eq!(st.ring(4), &[1, 5, 7, 3]); // S, E, N, W
    let w = rest.weights(&st, 4);
    let expected = [1.0 / 14.0, 1.0 / 3.0, 3.0 / 7.0, 1.0 / 6.0];
    for k in 0..4 {
        assert!((w[k] - expected[k]).abs() < 1e-15, "{w:?}");
    }
    // Boundary corner (valence 2): 1D interpolation of its two spans.
    let w0 = rest.weights(&st, 0);
    assert!((w0[0] - 3.0 / 5.0).abs() < 1e-12 && (w0[1] - 2.0 / 5.0).abs() < 1e-12, "{w0:?}");
}

#[test]
fn bad_input_is_rejected_with_the_vertex_named() {
    let m = bumpy();
    let st = stencils(&m);
    let mut bad = m.points.clone();
    bad[7].y = f64::NAN;
    let e = Rest::new(&st, &bad, &RestSettings::default()).unwrap_err();
    assert!(e.to_string().contains("point 7"), "{e}");
    let rest = Rest::new(&st, &m.points, &RestSettings::default()).unwrap();
    let e = relax(&st, &rest, &mut bad, &Settings::default()).unwrap_err();
    assert!(e.to_string().contains("pose point 7"), "{e}");
    let mut short = m.points[..10].to_vec();
    assert!(relax(&st, &rest, &mut short, &Settings::default()).is_err());
    let s = Settings { surface_blend: 2.0, ..Settings::default() };
    assert!(relax(&st, &rest, &mut m.points.clone(), &s).unwrap_err().to_string().contains("surfaceBlend"));
    // (A rotation mode the rest was not built for cannot be asked for: the rest owns it.)
    assert_eq!(rest.settings(), RestSettings::default());
    let s = Settings { mask: Some(vec![2.0; m.points.len()]), ..Settings::default() };
    assert!(relax(&st, &rest, &mut m.points.clone(), &s).unwrap_err().to_string().contains("mask"));
}
