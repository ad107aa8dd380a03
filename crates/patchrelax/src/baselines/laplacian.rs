//! Uniform Laplacian ("umbrella") smoothing, the simplest baseline of docs/method.md §11.
//!
//! `x ← x + λ L_u x` with `L_u x_i = (1/n_i) Σ_j (x_j − x_i)` over the edge neighbours of `i`, `K` Jacobi iterations.
//! Parameters ([`SmoothParams`]): `iterations` K (default 20), `lambda` λ (default ½), `pin_boundary` (default false).
//! It shrinks the surface and equalises spans: every vertex drifts to the centroid of its ring.

use super::{SmoothParams, finite, jacobi, uniform_laplacian};
use crate::error::Result;
use crate::points::{Point, check_points, write_points};
use crate::stencil::Stencils;

/// Smooth `points` in place with `params.iterations` uniform Laplacian steps (§11). Fails on a wrong point count,
/// non-finite points or a non-finite λ.
pub fn smooth_uniform<P: Point>(stencils: &Stencils, points: &mut [P], params: &SmoothParams) -> Result<()> {
    finite("lambda", params.lambda)?;
    let mut x = check_points("points", points, stencils.len())?;
    let lambda = params.lambda;
    jacobi(stencils, &mut x, params.iterations as usize, params.pin_boundary, |_: &mut (), _, x, i| {
        x[i] + lambda * uniform_laplacian(stencils, x, i)
    });
    write_points(points, &x);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::{graded_grid, grid, uv_sphere};
    use crate::metrics::{is_closed, signed_volume};
    use glam::DVec3;

    #[test]
    fn planar_uniform_grid_interior_is_a_fixed_point_with_pinned_boundary() {
        let (stencils, rest) = grid(6, 5, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        let mut x = rest.clone();
        smooth_uniform(&stencils, &mut x, &SmoothParams { pin_boundary: true, ..SmoothParams::default() }).unwrap();
        for (a, b) in x.iter().zip(&rest) {
            assert!((*a - *b).length() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn uniform_laplacian_moves_a_graded_grid() {
        let (stencils, rest) = graded_grid(6, 6);
        let mut x = rest.clone();
        smooth_uniform(&stencils, &mut x, &SmoothParams { pin_boundary: true, ..SmoothParams::default() }).unwrap();
        let moved = x.iter().zip(&rest).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
        assert!(moved > 0.05, "graded grid moved only {moved}");
        assert!(x.iter().all(|p| p.z.abs() < 1e-12), "planar grid left its plane");
    }

    #[test]
    fn uniform_laplacian_shrinks_a_sphere() {
        let (stencils, rest) = uv_sphere(16, 24);
        assert!(is_closed(&stencils));
        let mut x = rest.clone();
        smooth_uniform(&stencils, &mut x, &SmoothParams::default()).unwrap();
        let (v0, v1) = (signed_volume(&stencils, &rest).unwrap(), signed_volume(&stencils, &x).unwrap());
        assert!(v0 > 0.0 && v1 < 0.9 * v0, "volume {v0} -> {v1}");
    }

    #[test]
    fn frozen_vertices_never_move_and_wrong_counts_are_refused() {
        // Bow tie: vertex 0 joins two fans and is frozen.
        let stencils = Stencils::from_polygons(&[3, 3], &[0, 1, 2, 0, 3, 4], 5).unwrap();
        let mut x = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.3]];
        smooth_uniform(&stencils, &mut x, &SmoothParams::default()).unwrap();
        assert_eq!(x[0], [0.0, 0.0, 0.0]);
        assert!(smooth_uniform(&stencils, &mut x[..3], &SmoothParams::default()).is_err());
        let bad = SmoothParams { lambda: f64::NAN, ..SmoothParams::default() };
        assert!(smooth_uniform(&stencils, &mut x, &bad).is_err());
    }
}
