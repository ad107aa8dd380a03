//! The talk's displacement: 3D `d_i = v_i − α R_i v̂_i` (docs/method.md §6), the surface-constrained target and
//! its blend (§7, A15), and the pieces the §13 stabilisations in `stabilise` reuse. It imports no stabilisation:
//! `update` puts the two together per vertex.
//!
//! With mirrored boundary weights a boundary vertex uses the transfer weights `W'` for the rest-layout term and
//! keeps the literal half-disk weights `W` for the smoothing term: `d = (1 − α) v_W + α (v_W' − R v̂_W')`, still
//! affine in α and equal to §6 at every interior vertex.

use crate::frame::{fit_rotation, frame, star_normal, wedge_normal};
use crate::rest::{FitRest, Rest, face_normal_sum};
use crate::settings::{RotationMode, Settings};
use crate::star::Star;
use crate::stencil::Stencils;
use crate::surface::lift;
use glam::{DMat3, DQuat, DVec2, DVec3};

/// Per-iteration context shared by all vertices.
pub struct Pass<'a> {
    /// Current points (read only: Jacobi).
    pub x: &'a [DVec3],
    /// Unit normals of the input pose, for the tangent surface mode (empty otherwise).
    pub input_normals: &'a [DVec3],
    /// Per-vertex pose rotations `R_j` for rotation smoothing (empty when off; zero quaternion = none).
    pub rotations: &'a [DQuat],
}

/// The weighted Laplacian `v = Σ w'_k e_k` of the measured star plus the boundary smoothing share
/// `(1 − α)(v_W − v)` where the literal half-disk weights differ from the transfer weights.
#[inline]
pub(crate) fn laplacian(stencils: &Stencils, rest: &Rest, i: usize, s: &Settings, star: &Star) -> DVec3 {
    let weighted = |w: &[f64]| -> DVec3 { star.spokes.iter().zip(w).map(|(e, w)| *e * *w).sum() };
    let v = weighted(rest.transfer_weights(stencils, i));
    match rest.half_disk_weights(stencils, i) {
        Some(lw) if s.alpha != 1.0 => v + (1.0 - s.alpha) * (weighted(lw) - v),
        _ => v,
    }
}

/// Position blend `(1 − β) x^3D + β x^S` (A15), written as offsets from the vertex.
#[inline]
pub(crate) fn blend(xi: DVec3, x3: DVec3, xs: DVec3, beta: f64) -> DVec3 {
    xi + (1.0 - beta) * (x3 - xi) + beta * (xs - xi)
}

/// `R_i F̂_i` of the unsmoothed rotation: the pose frame `F_i` (`frames`) or `R_fit F̂_i` (`fit`).
#[inline(always)]
pub(crate) fn pose_rotation_frame(
    stencils: &Stencils,
    rest: &Rest,
    x: &[DVec3],
    i: usize,
    star: &Star,
) -> Option<DMat3> {
    let boundary = stencils.is_boundary(i);
    let l = star.mean_length;
    let n = star_normal(wedge_normal(&star.spokes, &star.degenerate, boundary), l, || face_normal_sum(stencils, x, i))?;
    match (&rest.fit, rest.rotation_mode) {
        (Some(fit), RotationMode::Fit) => {
            let rest_frame = DMat3::from_quat(rest.frames[i]);
            Some(fit_rotation(fit_covariance(stencils, fit, i, &star.spokes, n, rest_frame.z_axis)) * rest_frame)
        }
        _ => frame(n, star.spokes[rest.anchor(i)], l),
    }
}

/// §7: the same displacement computed in the pose decal chart and lifted onto the star (absolute position).
#[allow(clippy::too_many_arguments)]
pub(crate) fn surface_lift(
    stencils: &Stencils,
    rest: &Rest,
    i: usize,
    s: &Settings,
    star: &mut Star,
    w: &[f64],
    literal: Option<&[f64]>,
    boundary: bool,
) -> DVec3 {
    let xi = star.center;
    if !star.decal(boundary) {
        return xi;
    }
    let weighted = |w: &[f64]| -> DVec2 { star.chart.iter().zip(w).map(|(u, w)| *u * *w).sum() };
    let v2 = weighted(w);
    let smoothing = match literal {
        Some(lw) if s.alpha != 1.0 => (1.0 - s.alpha) * (weighted(lw) - v2),
        _ => DVec2::ZERO,
    };
    let rv2 = if s.alpha == 0.0 {
        DVec2::ZERO
    } else {
        match (&rest.fit, rest.rotation_mode) {
            (Some(fit), RotationMode::Fit) => {
                let rest_chart = &fit.chart[stencils.ring_offset(i)..stencils.ring_offset(i + 1)];
                let (mut cross, mut dot) = (0.0, 0.0);
                for (a, b) in rest_chart.iter().zip(&star.chart) {
                    cross += a.perp_dot(*b);
                    dot += a.dot(*b);
                }
                DVec2::from_angle(cross.atan2(dot)).rotate(rest.offset2d[i])
            }
            // Both charts are anchored on the same spoke: R^2D = rotation by the pose anchor angle.
            _ => DVec2::from_angle(star.angles[rest.anchor(i)]).rotate(rest.offset2d[i]),
        }
    };
    let p = s.step * (v2 - s.alpha * rv2 + smoothing);
    xi + lift(p, DVec3::ZERO, &star.spokes, &star.chart, &star.angles, &star.degenerate, boundary, star.mean_length)
}

/// Cross-covariance `C = Σ e_k ê_kᵀ + ℓ̂² n n̂ᵀ` of the `fit` rotation (§5), uniform spoke weights.
fn fit_covariance(
    stencils: &Stencils,
    fit: &FitRest,
    i: usize,
    spokes: &[DVec3],
    n: DVec3,
    rest_normal: DVec3,
) -> DMat3 {
    let rest_center = fit.points[i];
    let mut c = DMat3::ZERO;
    let mut rest_length = 0.0;
    for (e, &j) in spokes.iter().zip(stencils.ring(i)) {
        let r = fit.points[j as usize] - rest_center;
        rest_length += r.length();
        c += outer(*e, r);
    }
    let l = rest_length / spokes.len().max(1) as f64;
    c + outer(n, rest_normal) * (l * l)
}

#[inline]
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
