//! Explicit, normalised cotangent smoothing (docs/method.md §11; the cotangent weights of Pinkall & Polthier 1993 /
//! Desbrun et al. 1999, used here in an explicit step).
//!
//! `x_i ← x_i + λ Σ_j c_ij (x_j − x_i) / Σ_j c_ij`, with `c_ij = cot α_ij + cot β_ij` over the angles opposite edge
//! `ij` in the two triangles containing it; a boundary edge has one term. Weights are recomputed from the current
//! points at every iteration. Parameters ([`CotangentParams`]): `iterations` K (default 20), `lambda` λ (default ½),
//! `pin_boundary` (default false), `clamp_negative` (default false).
//!
//! * Polygons are triangulated by a fan from their first corner (as listed in `faceVertexIndices`): the edge
//!   `c_k c_{k+1}` of face `c_0 … c_{m−1}` sits in fan triangle `(c_0, c_k, c_{k+1})`, the first edge in `(c_0, c_1,
//!   c_2)` and the last in `(c_0, c_{m−2}, c_{m−1})`. Fan diagonals are not mesh edges: their weights are dropped, so
//!   neighbours stay the §1 edge neighbours. Triangle meshes get the exact cotangent operator (a planar triangle mesh
//!   with pinned boundary is a fixed point); for polygons the result depends on the face's first corner.
//! * Obtuse triangles give negative cotangents. By default they are kept as they are (the textbook operator, which
//!   can overshoot); `clamp_negative` replaces each negative cotangent by 0 (a positive, convex-combination step).
//! * A vertex falls back to uniform weights (§11 `L_u`) when one of its triangles is degenerate (zero area, i.e.
//!   `‖a × b‖ ≤ 1e-12 ‖a‖‖b‖` at the opposite corner) or when `Σ c_ij ≤ 1e-12 Σ |c_ij|` (all-zero or negative sum),
//!   so the step never divides by zero and never produces NaN.

use super::{finite, jacobi, uniform_laplacian};
use crate::error::Result;
use crate::points::{Point, check_points, write_points};
use crate::stencil::Stencils;
use glam::DVec3;

/// Relative tolerance for degenerate triangles and vanishing weight sums.
const TINY: f64 = 1e-12;

/// Parameters of cotangent smoothing (§11).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct CotangentParams {
    /// Number of Jacobi iterations `K` (default 20).
    pub iterations: u32,
    /// Step `λ ∈ (0, 1]` (default ½).
    pub lambda: f64,
    /// Keep boundary vertices where they are (default false).
    pub pin_boundary: bool,
    /// Replace negative cotangents by 0 (default false: keep them, the textbook operator).
    pub clamp_negative: bool,
}

impl Default for CotangentParams {
    fn default() -> Self {
        CotangentParams { iterations: 20, lambda: 0.5, pin_boundary: false, clamp_negative: false }
    }
}

/// Smooth `points` in place with `params.iterations` normalised cotangent steps (§11). Fails on a wrong point count,
/// non-finite points or a non-finite λ.
pub fn smooth_cotangent<P: Point>(stencils: &Stencils, points: &mut [P], params: &CotangentParams) -> Result<()> {
    finite("lambda", params.lambda)?;
    let mut x = check_points("points", points, stencils.len())?;
    let (lambda, clamp) = (params.lambda, params.clamp_negative);
    jacobi(stencils, &mut x, params.iterations as usize, params.pin_boundary, |w: &mut Vec<f64>, _, x, i| {
        let step = match cotangent_weights(stencils, x, i, clamp, w) {
            Some(sum) => {
                let xi = x[i];
                let weighted: DVec3 =
                    stencils.ring(i).iter().zip(w.iter()).map(|(&j, &c)| c * (x[j as usize] - xi)).sum();
                weighted / sum
            }
            None => uniform_laplacian(stencils, x, i),
        };
        x[i] + lambda * step
    });
    write_points(points, &x);
    Ok(())
}

/// Cotangent weights `c_ij` of vertex `i`, in ring order, into `w`; returns `Σ c_ij`, or `None` when the vertex must
/// fall back to uniform weights (a degenerate triangle or a vanishing / negative sum).
pub fn cotangent_weights(stencils: &Stencils, x: &[DVec3], i: usize, clamp: bool, w: &mut Vec<f64>) -> Option<f64> {
    let ring = stencils.ring(i);
    w.clear();
    w.resize(ring.len(), 0.0);
    let xi = x[i];
    for &f in stencils.vertex_faces(i) {
        let corners = stencils.face(f as usize);
        let m = corners.len();
        let k = corners.iter().position(|&v| v as usize == i)?;
        // The two face edges at corner k: (c_k, c_{k+1}) and (c_{k−1}, c_k).
        for (edge, j) in [(k, corners[(k + 1) % m]), ((k + m - 1) % m, corners[(k + m - 1) % m])] {
            let o = x[corners[fan_opposite(edge, m)] as usize];
            let (a, b) = (xi - o, x[j as usize] - o);
            let area = a.cross(b).length();
            if area.is_nan() || area <= TINY * a.length() * b.length() {
                return None;
            }
            let cot = a.dot(b) / area;
            let cot = if clamp { cot.max(0.0) } else { cot };
            if let Some(p) = ring.iter().position(|&r| r == j) {
                w[p] += cot;
            }
        }
    }
    let sum: f64 = w.iter().sum();
    let scale: f64 = w.iter().map(|c| c.abs()).sum();
    (sum.is_finite() && sum > TINY * scale).then_some(sum)
}

/// Corner opposite the face edge `c_s c_{s+1}` in the fan triangulation from `c_0` of an `m`-gon.
#[inline]
fn fan_opposite(s: usize, m: usize) -> usize {
    if s == 0 {
        2
    } else if s == m - 1 {
        m - 2
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::{graded, triangle_grid, triangulated_grid};
    use glam::{DMat3, DQuat};

    fn params(pin_boundary: bool) -> CotangentParams {
        CotangentParams { pin_boundary, ..CotangentParams::default() }
    }

    #[test]
    fn cotangent_keeps_a_planar_triangulated_graded_grid_planar() {
        // A graded grid in a tilted plane through the origin.
        let tilt = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7));
        let (stencils, rest) = triangulated_grid(7, 6, |c, r| tilt * DVec3::new(graded(c), graded(r), 0.0));
        let normal = tilt * DVec3::Z;
        for clamp in [false, true] {
            let mut x = rest.clone();
            smooth_cotangent(&stencils, &mut x, &CotangentParams { clamp_negative: clamp, ..params(false) }).unwrap();
            assert!(x.iter().all(|p| p.dot(normal).abs() < 1e-9), "left the plane (clamp {clamp})");
        }
        // Linear precision of the exact operator: with a pinned boundary the interior does not move at all.
        let mut x = rest.clone();
        smooth_cotangent(&stencils, &mut x, &params(true)).unwrap();
        for (a, b) in x.iter().zip(&rest) {
            assert!((*a - *b).length() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn cotangent_fixes_a_regular_planar_triangle_grid() {
        let (stencils, rest) = triangle_grid(7, 7);
        let mut x = rest.clone();
        smooth_cotangent(&stencils, &mut x, &params(true)).unwrap();
        for (a, b) in x.iter().zip(&rest) {
            assert!((*a - *b).length() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn cotangent_weights_of_an_equilateral_star_are_equal() {
        let (stencils, rest) = triangle_grid(5, 5);
        let mut w = Vec::new();
        let sum = cotangent_weights(&stencils, &rest, 12, false, &mut w).unwrap();
        let expected = 2.0 / 3f64.sqrt();
        assert_eq!(w.len(), 6);
        assert!(w.iter().all(|c| (c - expected).abs() < 1e-12), "{w:?}");
        assert!((sum - 6.0 * expected).abs() < 1e-12);
    }

    #[test]
    fn no_nan_on_degenerate_triangles() {
        // Every point on one line (zero-area triangles), plus a vertex on top of its neighbour.
        let (stencils, mut x) = triangulated_grid(4, 4, |c, r| DVec3::new(c as f64 + r as f64, 0.0, 0.0));
        x[5] = x[6];
        let mut w = Vec::new();
        assert!(cotangent_weights(&stencils, &x, 5, false, &mut w).is_none());
        smooth_cotangent(&stencils, &mut x, &params(false)).unwrap();
        assert!(x.iter().all(|p| p.is_finite()));
        let mut collapsed = vec![DVec3::ONE; stencils.len()];
        smooth_cotangent(&stencils, &mut collapsed, &CotangentParams { clamp_negative: true, ..params(false) })
            .unwrap();
        assert!(collapsed.iter().all(|p| *p == DVec3::ONE));
    }
}
