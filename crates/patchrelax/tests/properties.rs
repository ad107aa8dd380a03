//! Property tests over random polygon meshes and random points: weights are finite, non-negative and sum to 1;
//! the relaxation never panics and never produces a non-finite point (docs/method.md §10.3).

use glam::DVec3;
use patchrelax::{Rest, RestSettings, RotationMode, Settings, Stencils, SurfaceMode, relax};
use patchrelax_meshgen::{FaceEdit, Wrap, quad_grid};
use proptest::prelude::*;

/// A random quad/triangle grid mesh with some faces dropped, split or fanned, and random (possibly degenerate) points.
/// Face vertex counts, face vertex indices, rest points, pose points.
type RandomMesh = (Vec<i32>, Vec<i32>, Vec<[f64; 3]>, Vec<[f64; 3]>);

fn mesh() -> impl Strategy<Value = RandomMesh> {
    (2usize..6, 2usize..6).prop_flat_map(|(nx, ny)| {
        let n = (nx + 1) * (ny + 1);
        let faces = nx * ny;
        (
            proptest::collection::vec(0u8..4, faces),
            proptest::collection::vec(prop::array::uniform3(-2.0f64..2.0), n),
            proptest::collection::vec(prop::array::uniform3(-2.0f64..2.0), n),
            proptest::collection::vec(0u8..8, n),
        )
            .prop_map(move |(kinds, rest, pose, snap)| {
                let id = |r: usize, c: usize| (r * (nx + 1) + c) as i32;
                let faces = quad_grid(nx + 1, ny + 1, Wrap::Open).edited(|f| match kinds[f] {
                    0 => FaceEdit::Drop,
                    1 => FaceEdit::Split,
                    _ => FaceEdit::Keep,
                });
                let (mut counts, mut indices) = faces.into_parts();
                if counts.is_empty() {
                    counts.push(3);
                    indices.extend([0, 1, id(1, 0)]);
                }
                // Snap some points onto others: zero-length edges and coincident stars.
                let mut rest = rest;
                let mut pose = pose;
                for (v, s) in snap.iter().enumerate() {
                    if *s == 0 && v > 0 {
                        rest[v] = rest[v - 1];
                    }
                    if *s == 1 && v > 0 {
                        pose[v] = pose[v - 1];
                    }
                }
                (counts, indices, rest, pose)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn weights_are_finite_non_negative_and_sum_to_one((counts, indices, rest, _pose) in mesh()) {
        let st = Stencils::from_polygons(&counts, &indices, rest.len()).unwrap();
        let r = Rest::new(&st, &rest, &RestSettings::default()).unwrap();
        for i in 0..rest.len() {
            if st.is_frozen(i) || !r.has_chart(i) {
                continue;
            }
            for w in [r.weights(&st, i), r.transfer_weights(&st, i)] {
                prop_assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "vertex {}: {:?}", i, w);
                prop_assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12, "vertex {}: {:?}", i, w);
            }
        }
    }

    #[test]
    fn relaxation_output_is_finite_for_any_settings(
        (counts, indices, rest, pose) in mesh(),
        alpha in 0.0f64..1.0,
        beta in 0.0f64..1.0,
        fit in any::<bool>(),
        literal in any::<bool>(),
        lift in any::<bool>(),
    ) {
        let st = Stencils::from_polygons(&counts, &indices, rest.len()).unwrap();
        let (rest_base, base) =
            if literal { (RestSettings::literal(), Settings::literal()) } else { (RestSettings::default(), Settings::default()) };
        let rest_settings = RestSettings { rotation_mode: if fit { RotationMode::Fit } else { RotationMode::Frames }, ..rest_base };
        let s = Settings {
            iterations: 5,
            alpha,
            surface_blend: beta,
            surface_mode: if lift { SurfaceMode::Lift } else { SurfaceMode::Tangent },
            ..base
        };
        let r = Rest::new(&st, &rest, &rest_settings).unwrap();
        let mut x = pose.clone();
        relax(&st, &r, &mut x, &s).unwrap();
        prop_assert!(x.iter().all(|p| DVec3::from_array(*p).is_finite()));
    }
}
