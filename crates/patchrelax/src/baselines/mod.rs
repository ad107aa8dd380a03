//! Baselines the method is compared against (docs/method.md §11), on the same [`Stencils`] as the method.
//!
//! | file | baseline |
//! |---|---|
//! | [`laplacian`] | uniform Laplacian smoothing `x ← x + λ L_u x` |
//! | [`cotangent`] | explicit normalised cotangent smoothing `x_i ← x_i + λ Σ c_ij (x_j − x_i) / Σ c_ij` |
//! | [`taubin`] | Taubin λ\|μ smoothing (alternating shrink and inflate steps of `L_u`) |
//! | [`delta_mush`] | Delta Mush (Mancewicz et al. 2014): smooth, then add back the rest detail in local frames |
//! | [`corrective_smooth`] | Blender's Corrective Smooth (simple or length-weighted smoothing, angle-weighted corner frames) |
//!
//! All of them run like the method's loop (§8): f64 inside, Jacobi iterations (read `x`, write `y`, swap), parallel
//! over vertices with rayon. Frozen vertices (§2 step 3) never move; with `pin_boundary` neither do boundary vertices.
//! Points are any [`Point`](crate::Point) type, validated like the method's input (one per mesh point, finite).
//!
//! ```
//! use patchrelax::Stencils;
//! use patchrelax::baselines::{SmoothParams, smooth_uniform};
//! // A 3×3 grid with its centre pushed up: uniform smoothing with a pinned border pulls it back towards the plane.
//! let counts = [4, 4, 4, 4];
//! let indices = [0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7];
//! let mut points: Vec<[f64; 3]> = (0..9).map(|v| [(v % 3) as f64, (v / 3) as f64, 0.0]).collect();
//! points[4][2] = 1.0;
//! let stencils = Stencils::from_polygons(&counts, &indices, points.len()).unwrap();
//! let params = SmoothParams { iterations: 1, lambda: 0.5, pin_boundary: true };
//! smooth_uniform(&stencils, &mut points, &params).unwrap();
//! assert_eq!(points[4], [1.0, 1.0, 0.5]);
//! ```

pub mod corrective_smooth;
pub mod cotangent;
pub mod delta_mush;
pub mod laplacian;
pub mod taubin;

#[cfg(test)]
pub(crate) mod fixtures;

pub use corrective_smooth::{CorrectiveSmooth, CorrectiveSmoothParams, SmoothType};
pub use cotangent::{CotangentParams, smooth_cotangent};
pub use delta_mush::{DeltaMush, DeltaMushParams};
pub use laplacian::smooth_uniform;
pub use taubin::{TaubinParams, smooth_taubin};

use crate::error::{Error, Result};
use crate::stencil::Stencils;
use glam::DVec3;
use rayon::prelude::*;

/// Vertices per rayon task (as in the method's loop).
const CHUNK: usize = 1024;

/// Parameters of uniform Laplacian smoothing (§11), shared by the Delta Mush smoothing pass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct SmoothParams {
    /// Number of Jacobi iterations `K` (default 20, the method's default).
    pub iterations: u32,
    /// Step `λ ∈ (0, 1]` (default ½, the method's `τ`). Values outside still run, but only finite ones are accepted.
    pub lambda: f64,
    /// Keep boundary vertices where they are (default false, like the method).
    pub pin_boundary: bool,
}

impl Default for SmoothParams {
    fn default() -> Self {
        SmoothParams { iterations: 20, lambda: 0.5, pin_boundary: false }
    }
}

/// Refuse a non-finite parameter.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() { Ok(()) } else { Err(Error::BadSetting { name, value, reason: "must be finite" }) }
}

/// True when vertex `i` keeps its position: frozen (or ring-less), or a pinned boundary vertex.
#[inline]
pub(crate) fn is_fixed(stencils: &Stencils, i: usize, pin_boundary: bool) -> bool {
    stencils.is_frozen(i) || stencils.ring(i).is_empty() || (pin_boundary && stencils.is_boundary(i))
}

/// `L_u x_i = (1/n_i) Σ_j (x_j − x_i)` over the ring of `i` (zero for an empty ring).
#[inline]
pub(crate) fn uniform_laplacian(stencils: &Stencils, x: &[DVec3], i: usize) -> DVec3 {
    let ring = stencils.ring(i);
    if ring.is_empty() {
        return DVec3::ZERO;
    }
    let sum: DVec3 = ring.iter().map(|&j| x[j as usize]).sum();
    sum / ring.len() as f64 - x[i]
}

/// Run `steps` Jacobi steps on `x`: step `s` writes `y_i = update(scratch, s, x, i)` for every movable vertex and
/// `y_i = x_i` for fixed ones, then swaps. A non-finite update keeps `x_i` (never NaN out of finite input).
pub(crate) fn jacobi<S, F>(stencils: &Stencils, x: &mut Vec<DVec3>, steps: usize, pin_boundary: bool, update: F)
where
    S: Default + Send,
    F: Fn(&mut S, usize, &[DVec3], usize) -> DVec3 + Sync,
{
    if steps == 0 {
        return;
    }
    let mut y = x.clone();
    for step in 0..steps {
        let current: &[DVec3] = x;
        y.par_chunks_mut(CHUNK).enumerate().for_each_init(S::default, |scratch, (c, out)| {
            for (k, yi) in out.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let xi = current[i];
                *yi = if is_fixed(stencils, i, pin_boundary) {
                    xi
                } else {
                    let p = update(scratch, step, current, i);
                    if p.is_finite() { p } else { xi }
                };
            }
        });
        std::mem::swap(x, &mut y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::triangulated_grid;

    #[test]
    fn no_baseline_produces_nan_on_degenerate_input() {
        // Collinear points (zero-area faces), a vertex on top of its neighbour, and a mesh collapsed to a point.
        let (stencils, mut line) = triangulated_grid(5, 4, |c, r| DVec3::new(c as f64 + 2.0 * r as f64, 0.0, 0.0));
        line[6] = line[7];
        let collapsed = vec![DVec3::splat(-3.0); stencils.len()];
        for input in [line, collapsed] {
            let mut x = input.clone();
            smooth_uniform(&stencils, &mut x, &SmoothParams::default()).unwrap();
            smooth_cotangent(&stencils, &mut x, &CotangentParams::default()).unwrap();
            smooth_taubin(&stencils, &mut x, &TaubinParams::default()).unwrap();
            let mush = DeltaMush::bind(&stencils, &input, &DeltaMushParams::default()).unwrap();
            let y = mush.deform(&stencils, &x).unwrap();
            assert!(x.iter().chain(&y).all(|p| p.is_finite()));
        }
    }
}
