//! Delta Mush (Mancewicz, Derksen, Rijpkema, Wilson 2014, "Delta Mush: smoothing deformations while preserving
//! detail"), exactly as docs/method.md §11 describes it.
//!
//! 1. **Bind** on the rest `x̂`: `ŝ = Smooth^{K_s}(x̂)` (uniform Laplacian, [`SmoothParams`]); for each vertex a frame
//!    `Ĝ_i = [t b n]` on the smoothed rest; store `δ_i = Ĝ_iᵀ (x̂_i − ŝ_i)`, the detail lost by smoothing, in local
//!    coordinates.
//! 2. **Deform** a pose `x`: `s = Smooth^{K_s}(x)` with the same settings, frames `G_i` on `s` built identically,
//!    output `y_i = s_i + γ G_i δ_i`.
//!
//! Frame of vertex `i` on a point set `s`: normal `n` = normalised `Σ_k e_k × e_{k+1}` over consecutive ring spokes
//! `e_k = s_{j_k} − s_i` (cyclic for interior stars, open for boundary stars); tangent `t` = the first ring spoke
//! projected onto the plane ⟂ `n`, normalised (the next spoke in ring order when the first one projects to nothing);
//! bitangent `b = n × t`. One frame per vertex, no averaging over wedges, so the baseline is deterministic.
//! A vertex whose smoothed rest has no frame (vanishing normal or tangent, `≤ 1e-12` relative to its mean spoke
//! length) stores `δ_i` in world coordinates and adds it back unrotated; so does a vertex whose smoothed pose has no
//! frame (its rest frame is used instead). Frozen vertices have `δ_i = 0` and are never moved by the smoothing.
//!
//! Parameters ([`DeltaMushParams`]): `smoothing_iterations` `K_s` (default 10), `lambda` λ (default ½),
//! `pin_boundary` (default false), `scale` γ (default 1) — Maya's deltaMush defaults. Invariants: pose = rest gives
//! the rest back, and the output moves rigidly with a rigidly moved pose. It restores detail but cannot restore edge
//! spacing: the smoothed pose has already redistributed the spans (the talk's Fig. 2).

use super::{SmoothParams, finite, jacobi, uniform_laplacian};
use crate::error::{Error, Result};
use crate::points::{Point, check_points};
use crate::stencil::Stencils;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Relative tolerance of a vanishing normal or tangent.
const TINY: f64 = 1e-12;

/// Parameters of Delta Mush (§11).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct DeltaMushParams {
    /// Uniform Laplacian smoothing iterations `K_s` (default 10).
    pub smoothing_iterations: u32,
    /// Smoothing step λ (default ½).
    pub lambda: f64,
    /// Keep boundary vertices fixed while smoothing (default false).
    pub pin_boundary: bool,
    /// Displacement scale γ (default 1; 0 gives the plain smoothed pose).
    pub scale: f64,
}

impl Default for DeltaMushParams {
    fn default() -> Self {
        DeltaMushParams { smoothing_iterations: 10, lambda: 0.5, pin_boundary: false, scale: 1.0 }
    }
}

impl DeltaMushParams {
    fn smoothing(&self) -> SmoothParams {
        SmoothParams { iterations: self.smoothing_iterations, lambda: self.lambda, pin_boundary: self.pin_boundary }
    }
}

/// A Delta Mush binding: the rest detail `δ_i` of every vertex, in its smoothed-rest frame.
#[derive(Debug, Clone)]
pub struct DeltaMush {
    params: DeltaMushParams,
    /// `δ_i`: local coordinates `(t, b, n)` where the rest frame exists, world coordinates otherwise.
    deltas: Vec<DVec3>,
    /// Smoothed rest frame per vertex (`None`: world-coordinate δ).
    rest_frames: Vec<Option<DMat3>>,
}

impl DeltaMush {
    /// Bind to `rest` (step 1). Fails on a wrong point count, non-finite points or non-finite parameters.
    pub fn bind<P: Point>(stencils: &Stencils, rest: &[P], params: &DeltaMushParams) -> Result<Self> {
        finite("lambda", params.lambda)?;
        finite("scale", params.scale)?;
        let rest = check_points("rest", rest, stencils.len())?;
        let smoothed = smooth(stencils, &rest, &params.smoothing());
        let rest_frames: Vec<Option<DMat3>> =
            (0..stencils.len()).into_par_iter().map(|i| frame(stencils, &smoothed, i)).collect();
        let deltas = rest_frames
            .par_iter()
            .enumerate()
            .map(|(i, f)| {
                let d = rest[i] - smoothed[i];
                f.map_or(d, |g| g.transpose() * d)
            })
            .collect();
        Ok(DeltaMush { params: *params, deltas, rest_frames })
    }

    /// Deform `pose` (step 2): smooth it, rebuild the frames and add back `γ G_i δ_i`. Fails on a wrong point count
    /// (including stencils other than the ones bound to) or non-finite points.
    pub fn deform<P: Point>(&self, stencils: &Stencils, pose: &[P]) -> Result<Vec<P>> {
        if self.deltas.len() != stencils.len() {
            return Err(Error::PointCountMismatch {
                what: "delta mush binding",
                expected: stencils.len(),
                got: self.deltas.len(),
            });
        }
        let pose = check_points("pose", pose, stencils.len())?;
        let smoothed = smooth(stencils, &pose, &self.params.smoothing());
        let gamma = self.params.scale;
        Ok((0..stencils.len())
            .into_par_iter()
            .map(|i| {
                let d = self.deltas[i];
                let offset = match (self.rest_frames[i], frame(stencils, &smoothed, i)) {
                    (Some(_), Some(g)) => g * d,
                    (Some(g_rest), None) => g_rest * d,
                    (None, _) => d,
                };
                P::from_dvec3(smoothed[i] + gamma * offset)
            })
            .collect())
    }

    /// The parameters this binding was made with.
    pub fn params(&self) -> &DeltaMushParams {
        &self.params
    }

    /// The stored rest detail `δ_i` (local frame coordinates where the rest frame exists).
    pub fn deltas(&self) -> &[DVec3] {
        &self.deltas
    }
}

/// `Smooth^{K_s}`: uniform Laplacian Jacobi iterations on a copy of `x`.
fn smooth(stencils: &Stencils, x: &[DVec3], params: &SmoothParams) -> Vec<DVec3> {
    let mut s = x.to_vec();
    let lambda = params.lambda;
    jacobi(stencils, &mut s, params.iterations as usize, params.pin_boundary, |_: &mut (), _, x, i| {
        x[i] + lambda * uniform_laplacian(stencils, x, i)
    });
    s
}

/// Frame `[t b n]` of vertex `i` on `s` (see the module doc), or `None` when the normal or tangent vanishes.
fn frame(stencils: &Stencils, s: &[DVec3], i: usize) -> Option<DMat3> {
    let ring = stencils.ring(i);
    if ring.len() < 2 {
        return None;
    }
    let si = s[i];
    let spoke = |k: usize| s[ring[k] as usize] - si;
    let pairs = if stencils.is_boundary(i) { ring.len() - 1 } else { ring.len() };
    let normal: DVec3 = (0..pairs).map(|k| spoke(k).cross(spoke((k + 1) % ring.len()))).sum();
    let mean = (0..ring.len()).map(|k| spoke(k).length()).sum::<f64>() / ring.len() as f64;
    let len = normal.length();
    if !(mean > 0.0 && len > TINY * mean * mean) {
        return None;
    }
    let n = normal / len;
    (0..ring.len()).find_map(|k| {
        let e = spoke(k);
        let t = e - e.dot(n) * n;
        let l = t.length();
        (l > TINY * mean).then(|| {
            let t = t / l;
            DMat3::from_cols(t, n.cross(t), n)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::{grid, uv_sphere};
    use glam::DQuat;

    /// A bumpy open grid: detail that smoothing removes.
    fn bumpy() -> (Stencils, Vec<DVec3>) {
        grid(8, 7, |c, r| {
            let (x, y) = (c as f64 * 0.7, r as f64 * 0.6);
            DVec3::new(x, y, 0.3 * (2.1 * x).sin() * (1.7 * y).cos() + 0.05 * x * y)
        })
    }

    #[test]
    fn delta_mush_with_pose_equal_to_rest_returns_the_rest() {
        for (stencils, rest) in [bumpy(), uv_sphere(8, 12)] {
            for pin_boundary in [false, true] {
                let params = DeltaMushParams { pin_boundary, ..DeltaMushParams::default() };
                let mush = DeltaMush::bind(&stencils, &rest, &params).unwrap();
                let out = mush.deform(&stencils, &rest).unwrap();
                for (a, b) in out.iter().zip(&rest) {
                    assert!((*a - *b).length() < 1e-12, "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn delta_mush_is_rigid_motion_equivariant() {
        let (stencils, rest) = bumpy();
        let mush = DeltaMush::bind(&stencils, &rest, &DeltaMushParams::default()).unwrap();
        // A non-rigid pose: bend the grid upwards along x.
        let pose: Vec<DVec3> = rest.iter().map(|p| *p + DVec3::new(0.0, 0.0, 0.15 * p.x * p.x)).collect();
        let q = DQuat::from_axis_angle(DVec3::new(0.2, -1.0, 0.7).normalize(), 1.9);
        let t = DVec3::new(3.0, -2.0, 5.5);
        let moved: Vec<DVec3> = pose.iter().map(|p| q * *p + t).collect();
        let a = mush.deform(&stencils, &pose).unwrap();
        let b = mush.deform(&stencils, &moved).unwrap();
        for (a, b) in a.iter().zip(&b) {
            assert!((q * *a + t - *b).length() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn delta_mush_restores_detail_that_plain_smoothing_loses() {
        let (stencils, rest) = bumpy();
        let params = DeltaMushParams::default();
        let mush = DeltaMush::bind(&stencils, &rest, &params).unwrap();
        let translated: Vec<DVec3> = rest.iter().map(|p| *p + DVec3::X).collect();
        let out = mush.deform(&stencils, &translated).unwrap();
        let flat = DeltaMush::bind(&stencils, &rest, &DeltaMushParams { scale: 0.0, ..params }).unwrap();
        let smoothed = flat.deform(&stencils, &translated).unwrap();
        let err = |y: &[DVec3]| y.iter().zip(&translated).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
        assert!(err(&out) < 1e-12 && err(&smoothed) > 0.05, "{} {}", err(&out), err(&smoothed));
    }

    #[test]
    fn no_nan_on_degenerate_input() {
        let (stencils, rest) = bumpy();
        let collapsed = vec![DVec3::splat(2.0); stencils.len()];
        let mush = DeltaMush::bind(&stencils, &collapsed, &DeltaMushParams::default()).unwrap();
        assert!(mush.deform(&stencils, &rest).unwrap().iter().all(|p| p.is_finite()));
        let mush = DeltaMush::bind(&stencils, &rest, &DeltaMushParams::default()).unwrap();
        let out = mush.deform(&stencils, &collapsed).unwrap();
        assert!(out.iter().all(|p| p.is_finite()));
        let other = Stencils::from_polygons(&[3], &[0, 1, 2], 3).unwrap();
        assert!(mush.deform(&other, &[DVec3::ZERO; 3]).is_err());
    }
}
