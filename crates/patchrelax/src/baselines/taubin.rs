//! Taubin λ|μ smoothing (Taubin 1995, "A signal processing approach to fair surface design"; docs/method.md §11).
//!
//! One iteration is a shrinking step `x ← x + λ L_u x` followed by an inflating step `x ← x + μ L_u x`, each a full
//! Jacobi sweep with the uniform Laplacian `L_u x_i = (1/n_i) Σ_j (x_j − x_i)`. With `λ > 0` and `μ < −λ` the pair is
//! a low-pass filter with pass-band `k_PB = 1/λ + 1/μ` (≈ 0.11 for the defaults) that shrinks far less than plain
//! Laplacian smoothing — and, like it, knows nothing about spans.
//! Parameters ([`TaubinParams`]): `iterations` K (default 20, i.e. 40 sweeps), `lambda` λ (default 0.5), `mu` μ
//! (default −0.53), `pin_boundary` (default false). Any finite λ, μ are accepted; `μ < −λ < 0` is the useful range.

use super::{finite, jacobi, uniform_laplacian};
use crate::error::Result;
use crate::points::{Point, check_points, write_points};
use crate::stencil::Stencils;

/// Parameters of Taubin λ|μ smoothing (§11).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct TaubinParams {
    /// Number of λ|μ pairs `K` (default 20).
    pub iterations: u32,
    /// Shrinking step λ > 0 (default 0.5).
    pub lambda: f64,
    /// Inflating step μ < −λ (default −0.53).
    pub mu: f64,
    /// Keep boundary vertices where they are (default false).
    pub pin_boundary: bool,
}

impl Default for TaubinParams {
    fn default() -> Self {
        TaubinParams { iterations: 20, lambda: 0.5, mu: -0.53, pin_boundary: false }
    }
}

/// Smooth `points` in place with `params.iterations` λ|μ pairs (§11). Fails on a wrong point count, non-finite
/// points or a non-finite λ or μ.
pub fn smooth_taubin<P: Point>(stencils: &Stencils, points: &mut [P], params: &TaubinParams) -> Result<()> {
    finite("lambda", params.lambda)?;
    finite("mu", params.mu)?;
    let mut x = check_points("points", points, stencils.len())?;
    let (lambda, mu) = (params.lambda, params.mu);
    jacobi(stencils, &mut x, 2 * params.iterations as usize, params.pin_boundary, |_: &mut (), step, x, i| {
        let factor = if step % 2 == 0 { lambda } else { mu };
        x[i] + factor * uniform_laplacian(stencils, x, i)
    });
    write_points(points, &x);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::uv_sphere;
    use crate::baselines::{SmoothParams, smooth_uniform};
    use crate::metrics::signed_volume;

    #[test]
    fn taubin_shrinks_a_sphere_far_less_than_laplacian() {
        let (stencils, rest) = uv_sphere(16, 24);
        let v0 = signed_volume(&stencils, &rest).unwrap();
        let mut laplacian = rest.clone();
        smooth_uniform(&stencils, &mut laplacian, &SmoothParams::default()).unwrap();
        let mut taubin = rest.clone();
        smooth_taubin(&stencils, &mut taubin, &TaubinParams::default()).unwrap();
        let loss_laplacian = 1.0 - signed_volume(&stencils, &laplacian).unwrap() / v0;
        let loss_taubin = (1.0 - signed_volume(&stencils, &taubin).unwrap() / v0).abs();
        assert!(loss_laplacian > 0.1, "Laplacian volume loss {loss_laplacian}");
        assert!(loss_taubin < 0.2 * loss_laplacian, "Taubin {loss_taubin} vs Laplacian {loss_laplacian}");
    }

    #[test]
    fn zero_iterations_leave_points_untouched_and_nan_mu_is_refused() {
        let (stencils, rest) = uv_sphere(4, 6);
        let mut x = rest.clone();
        smooth_taubin(&stencils, &mut x, &TaubinParams { iterations: 0, ..TaubinParams::default() }).unwrap();
        assert_eq!(x, rest);
        assert!(smooth_taubin(&stencils, &mut x, &TaubinParams { mu: f64::NAN, ..TaubinParams::default() }).is_err());
    }
}
