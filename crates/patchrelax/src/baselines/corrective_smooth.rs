//! Blender's Corrective Smooth modifier (`MOD_correctivesmooth.cc`), the Delta Mush variant artists compare
//! against, in both of its smooth types; a peer of the method in `compare`, not part of the method.
//!
//! 1. **Smooth** (`smooth_iter__simple` / `smooth_iter__length_weight`), Jacobi over the mesh edges:
//!    - `Simple`: `x_i ← x_i + λ (1/n_i) Σ_j (x_j − x_i)`, the uniform Laplacian;
//!    - `LengthWeighted`: `x_i ← x_i + 2λ Σ_j |x_j − x_i| (x_j − x_i) / (n_i Σ_j |x_j − x_i|)` — each neighbour
//!      weighted by its edge's length, with Blender's doubled factor ("approx half as strong as the simple-smooth")
//!      and its extra division by the valence `n_i`.
//! 2. **Corner frames** (`calc_tangent_spaces`): at each face corner `c` of vertex `i` with previous and next corners
//!    `p`, `q`: `a = (x_p − x_i)/|·|`, `b = (x_i − x_q)/|·|`, normal `n = a × b / |·|`, tangent `t = (a + b)/|·|`,
//!    bitangent `n × t`; the corner weight is the corner angle `|acos(a · b)|`.
//! 3. **Bind** on the rest `x̂`: `ŝ = Smooth(x̂)`, per corner `δ_c = G_cᵀ (x̂_i − ŝ_i)` in the corner frame of `ŝ`.
//! 4. **Deform** a pose `x`: `s = Smooth(x)`, `y_i = s_i + γ Σ_c w_c G_c δ_c / Σ_c w_c` over the corners of `i`, with
//!    frames and weights measured on `s`.
//!
//! Corners whose frame vanishes (a zero-length edge or collinear edges, `≤ 1e-12` relative) take no part; a vertex
//! left without a corner adds its rest detail unrotated, so the output is finite for finite input. Frozen vertices
//! never move and get no detail. Parameters ([`CorrectiveSmoothParams`]): Blender's defaults except the
//! iterations, which `compare` matches to the method's.

use super::{SmoothParams, finite, jacobi, uniform_laplacian};
use crate::error::{Error, Result};
use crate::points::{Point, check_points};
use crate::stencil::Stencils;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Relative tolerance of a vanishing edge direction, normal or tangent.
const TINY: f64 = 1e-12;

/// Blender's `smooth_type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum SmoothType {
    /// Uniform Laplacian (`SIMPLE`, Blender's default).
    #[default]
    Simple,
    /// Neighbours weighted by edge length (`LENGTH_WEIGHTED`).
    LengthWeighted,
}

/// Parameters of Corrective Smooth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct CorrectiveSmoothParams {
    /// Smoothing iterations (Blender's `repeat`, default 5).
    pub iterations: u32,
    /// Smoothing factor λ (Blender's `factor`, default ½).
    pub lambda: f64,
    /// How neighbours are weighted (default `Simple`).
    pub smooth_type: SmoothType,
    /// Blender's "Pin Boundaries": boundary vertices are not smoothed (default false).
    pub pin_boundary: bool,
    /// Detail scale γ (Blender's `scale`, default 1; 0 gives the plain smoothed pose).
    pub scale: f64,
}

impl Default for CorrectiveSmoothParams {
    fn default() -> Self {
        CorrectiveSmoothParams {
            iterations: 5,
            lambda: 0.5,
            smooth_type: SmoothType::Simple,
            pin_boundary: false,
            scale: 1.0,
        }
    }
}

/// A Corrective Smooth binding: the rest detail of every face corner in its smoothed-rest corner frame.
#[derive(Debug, Clone)]
pub struct CorrectiveSmooth {
    params: CorrectiveSmoothParams,
    /// `δ_c` per face corner (face after face, as [`Stencils::face`]); `None` where the rest corner frame vanishes.
    corner_deltas: Vec<Option<DVec3>>,
    /// `x̂_i − ŝ_i`, used unrotated by a vertex left without a corner frame.
    world_deltas: Vec<DVec3>,
}

impl CorrectiveSmooth {
    /// Bind to `rest` (step 3). Fails on a wrong point count, non-finite points or non-finite parameters.
    pub fn bind<P: Point>(stencils: &Stencils, rest: &[P], params: &CorrectiveSmoothParams) -> Result<Self> {
        finite("lambda", params.lambda)?;
        finite("scale", params.scale)?;
        let rest = check_points("rest", rest, stencils.len())?;
        let smoothed = smooth(stencils, &rest, params);
        let world_deltas: Vec<DVec3> = (0..stencils.len())
            .map(|i| if stencils.is_frozen(i) { DVec3::ZERO } else { rest[i] - smoothed[i] })
            .collect();
        let corner_deltas = corners(stencils)
            .map(|(face, k)| {
                let v = stencils.face(face)[k] as usize;
                corner_frame(&smoothed, stencils.face(face), k).map(|(g, _)| g.transpose() * world_deltas[v])
            })
            .collect();
        Ok(CorrectiveSmooth { params: *params, corner_deltas, world_deltas })
    }

    /// Deform `pose` (step 4). Fails on a wrong point count (including stencils other than the ones bound to) or
    /// non-finite points.
    pub fn deform<P: Point>(&self, stencils: &Stencils, pose: &[P]) -> Result<Vec<P>> {
        if self.world_deltas.len() != stencils.len() || self.corner_deltas.len() != corners(stencils).count() {
            return Err(Error::PointCountMismatch {
                what: "corrective smooth binding",
                expected: stencils.len(),
                got: self.world_deltas.len(),
            });
        }
        let pose = check_points("pose", pose, stencils.len())?;
        let smoothed = smooth(stencils, &pose, &self.params);
        let mut sum = vec![DVec3::ZERO; stencils.len()];
        let mut weight = vec![0.0f64; stencils.len()];
        for ((face, k), delta) in corners(stencils).zip(&self.corner_deltas) {
            let ring = stencils.face(face);
            let v = ring[k] as usize;
            if let (Some(d), Some((g, w))) = (delta, corner_frame(&smoothed, ring, k)) {
                sum[v] += w * (g * *d);
                weight[v] += w;
            }
        }
        let gamma = self.params.scale;
        Ok((0..stencils.len())
            .into_par_iter()
            .map(|i| {
                let offset = if weight[i] > 0.0 { sum[i] / weight[i] } else { self.world_deltas[i] };
                let y = smoothed[i] + gamma * offset;
                P::from_dvec3(if y.is_finite() { y } else { smoothed[i] })
            })
            .collect())
    }

    /// The parameters this binding was made with.
    pub fn params(&self) -> &CorrectiveSmoothParams {
        &self.params
    }
}

/// Every face corner as `(face, position in the face)`, face after face.
fn corners(stencils: &Stencils) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..stencils.face_count()).flat_map(move |f| (0..stencils.face(f).len()).map(move |k| (f, k)))
}

/// Step 1 on a copy of `x`.
fn smooth(stencils: &Stencils, x: &[DVec3], params: &CorrectiveSmoothParams) -> Vec<DVec3> {
    let mut s = x.to_vec();
    let simple =
        SmoothParams { iterations: params.iterations, lambda: params.lambda, pin_boundary: params.pin_boundary };
    let lambda = params.lambda;
    let steps = simple.iterations as usize;
    match params.smooth_type {
        SmoothType::Simple => jacobi(stencils, &mut s, steps, simple.pin_boundary, |_: &mut (), _, x, i| {
            x[i] + lambda * uniform_laplacian(stencils, x, i)
        }),
        SmoothType::LengthWeighted => jacobi(stencils, &mut s, steps, simple.pin_boundary, |_: &mut (), _, x, i| {
            let ring = stencils.ring(i);
            let (mut delta, mut lengths) = (DVec3::ZERO, 0.0);
            for &j in ring {
                let e = x[j as usize] - x[i];
                let l = e.length();
                delta += l * e;
                lengths += l;
            }
            let div = lengths * ring.len() as f64;
            if div > 0.0 { x[i] + (2.0 * lambda / div) * delta } else { x[i] }
        }),
    }
    s
}

/// Corner frame `[t b n]` and corner-angle weight of corner `k` of the polygon `ring` on `s` (step 2), or `None`
/// when an edge, the normal or the tangent vanishes.
fn corner_frame(s: &[DVec3], ring: &[u32], k: usize) -> Option<(DMat3, f64)> {
    let n = ring.len();
    let (p, c, q) = (s[ring[(k + n - 1) % n] as usize], s[ring[k] as usize], s[ring[(k + 1) % n] as usize]);
    let scale = (p - c).length().max((c - q).length());
    let unit = |v: DVec3| {
        let l = v.length();
        (l > TINY * scale).then(|| v / l)
    };
    let a = unit(p - c)?;
    let b = unit(c - q)?;
    let normal = a.cross(b);
    let tangent = a + b;
    let (nl, tl) = (normal.length(), tangent.length());
    if !(nl > TINY && tl > TINY) {
        return None;
    }
    let (normal, tangent) = (normal / nl, tangent / tl);
    let weight = a.dot(b).clamp(-1.0, 1.0).acos().abs();
    Some((DMat3::from_cols(tangent, normal.cross(tangent), normal), weight))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::{grid, uv_sphere};
    use glam::DQuat;

    fn bumpy() -> (Stencils, Vec<DVec3>) {
        grid(8, 7, |c, r| {
            let (x, y) = (c as f64 * 0.7, r as f64 * 0.6);
            DVec3::new(x, y, 0.3 * (2.1 * x).sin() * (1.7 * y).cos() + 0.05 * x * y)
        })
    }

    fn both() -> [CorrectiveSmoothParams; 2] {
        let simple = CorrectiveSmoothParams { iterations: 10, ..CorrectiveSmoothParams::default() };
        [simple, CorrectiveSmoothParams { smooth_type: SmoothType::LengthWeighted, ..simple }]
    }

    #[test]
    fn pose_equal_to_rest_returns_the_rest() {
        for (stencils, rest) in [bumpy(), uv_sphere(8, 12)] {
            for params in both() {
                let cs = CorrectiveSmooth::bind(&stencils, &rest, &params).unwrap();
                let out = cs.deform(&stencils, &rest).unwrap();
                for (a, b) in out.iter().zip(&rest) {
                    assert!((*a - *b).length() < 1e-12, "{:?}: {a} vs {b}", params.smooth_type);
                }
            }
        }
    }

    #[test]
    fn output_moves_rigidly_with_a_rigidly_moved_pose() {
        let (stencils, rest) = bumpy();
        let pose: Vec<DVec3> = rest.iter().map(|p| *p + DVec3::new(0.0, 0.0, 0.15 * p.x * p.x)).collect();
        let q = DQuat::from_axis_angle(DVec3::new(0.2, -1.0, 0.7).normalize(), 1.9);
        let t = DVec3::new(3.0, -2.0, 5.5);
        let moved: Vec<DVec3> = pose.iter().map(|p| q * *p + t).collect();
        for params in both() {
            let cs = CorrectiveSmooth::bind(&stencils, &rest, &params).unwrap();
            let (a, b) = (cs.deform(&stencils, &pose).unwrap(), cs.deform(&stencils, &moved).unwrap());
            for (a, b) in a.iter().zip(&b) {
                assert!((q * *a + t - *b).length() < 1e-9, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn length_weighted_step_follows_blenders_formula() {
        // One interior vertex of a 3×3 grid whose right neighbour is twice as far: the longer edge pulls harder.
        let (stencils, mut x) = grid(3, 3, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        x[5] = DVec3::new(3.0, 1.0, 0.0);
        let params =
            CorrectiveSmoothParams { iterations: 1, smooth_type: SmoothType::LengthWeighted, ..Default::default() };
        let s = smooth(&stencils, &x, &params);
        // Σ|e|(x_j − x_i) = 2·(2, 0, 0) + (−1, 0, 0) + (0, −1, 0) + (0, 1, 0) = (3, 0, 0); Σ|e| = 5; n = 4; step 2·½/(5·4).
        let expected = DVec3::new(1.0, 1.0, 0.0) + (1.0 / 20.0) * DVec3::new(3.0, 0.0, 0.0);
        assert!((s[4] - expected).length() < 1e-15, "{} vs {expected}", s[4]);
        let simple = smooth(&stencils, &x, &CorrectiveSmoothParams { iterations: 1, ..Default::default() });
        assert!((simple[4] - DVec3::new(1.125, 1.0, 0.0)).length() < 1e-15, "{}", simple[4]);
    }

    #[test]
    fn detail_comes_back_after_a_translation_and_not_without_it() {
        let (stencils, rest) = bumpy();
        let moved: Vec<DVec3> = rest.iter().map(|p| *p + DVec3::X).collect();
        for params in both() {
            let out = CorrectiveSmooth::bind(&stencils, &rest, &params).unwrap().deform(&stencils, &moved).unwrap();
            let flat = CorrectiveSmooth::bind(&stencils, &rest, &CorrectiveSmoothParams { scale: 0.0, ..params })
                .unwrap()
                .deform(&stencils, &moved)
                .unwrap();
            let err = |y: &[DVec3]| y.iter().zip(&moved).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max);
            assert!(err(&out) < 1e-12 && err(&flat) > 0.05, "{} {}", err(&out), err(&flat));
        }
    }

    #[test]
    fn no_nan_on_degenerate_input() {
        let (stencils, rest) = bumpy();
        let collapsed = vec![DVec3::splat(2.0); stencils.len()];
        for params in both() {
            let cs = CorrectiveSmooth::bind(&stencils, &collapsed, &params).unwrap();
            assert!(cs.deform(&stencils, &rest).unwrap().iter().all(|p| p.is_finite()));
            let cs = CorrectiveSmooth::bind(&stencils, &rest, &params).unwrap();
            assert!(cs.deform(&stencils, &collapsed).unwrap().iter().all(|p| p.is_finite()));
            let other = Stencils::from_polygons(&[3], &[0, 1, 2], 3).unwrap();
            assert!(cs.deform(&other, &[DVec3::ZERO; 3]).is_err());
        }
    }
}
