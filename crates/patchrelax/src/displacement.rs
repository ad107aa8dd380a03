//! The per-vertex update: 3D displacement `d_i = v_i − α R_i v̂_i` (ALGORITHM.md §6) and its blend with the
//! surface-constrained target (§7, A15).
//!
//! With mirrored boundary weights (the stable default, see `rest.rs`) a boundary vertex uses the transfer weights
//! `W'` for the rest-layout term and keeps the literal half-disk weights `W` for the smoothing term:
//! `d = (1 − α) v_W + α (v_W' − R v̂_W')`, which is still affine in α and equals §6 for every interior vertex.

use crate::frame::{fit_rotation, frame, star_normal, wedge_normal};
use crate::rest::{FitRest, NO_CHART, NO_FRAME, Rest, face_normal_sum};
use crate::settings::{RotationMode, Settings, SurfaceMode};
use crate::star::Star;
use crate::stencil::Stencils;
use crate::surface::lift;
use glam::{DMat3, DVec2, DVec3};

/// New position of vertex `i` before the mask is applied, or `None` when the vertex does not move this iteration
/// (frozen star, no rest chart, or — when α ≠ 0 — no pose frame, A29).
#[inline]
pub fn update(stencils: &Stencils, rest: &Rest, x: &[DVec3], i: usize, s: &Settings, star: &mut Star) -> Option<DVec3> {
    if stencils.is_frozen(i) || rest.flags[i] & NO_CHART != 0 || !star.measure(stencils, x, i) {
        return None;
    }
    let rotate = s.alpha != 0.0;
    if rotate && rest.flags[i] & NO_FRAME != 0 {
        return None;
    }
    let boundary = stencils.is_boundary(i);
    let w = rest.transfer_weights(stencils, i);
    let literal = rest.half_disk_weights(i);
    let xi = x[i];
    let l = star.mean_length;
    let weighted = |w: &[f64]| -> DVec3 { star.spokes.iter().zip(w).map(|(e, w)| *e * *w).sum() };
    let v = weighted(w);
    // Smoothing term with the literal weights where they differ from the transfer weights (boundary stars).
    let smoothing = match literal {
        Some(lw) if s.alpha != 1.0 => (1.0 - s.alpha) * (weighted(lw) - v),
        _ => DVec3::ZERO,
    };
    let needs_normal = rotate || (s.surface_blend > 0.0 && s.surface_mode == SurfaceMode::Tangent);
    let normal = if needs_normal {
        star_normal(wedge_normal(&star.spokes, &star.degenerate, boundary), l, || face_normal_sum(stencils, x, i))
    } else {
        None
    };
    let rv = if rotate {
        let n = normal?;
        match (&rest.fit, s.rotation_mode) {
            (Some(fit), RotationMode::Fit) => {
                fit_rotation(fit_covariance(stencils, fit, i, &star.spokes, n)) * rest.offset[i]
            }
            _ => frame(n, star.spokes[rest.anchor(i)], l)? * rest.offset[i],
        }
    } else {
        DVec3::ZERO
    };
    let d = v - s.alpha * rv + smoothing;
    let x3 = xi + s.step * d;
    let beta = s.surface_blend;
    if beta == 0.0 {
        return Some(x3);
    }
    let xs = match s.surface_mode {
        // Stable surface mode: the 3D step without its normal component (moves in the tangent plane).
        SurfaceMode::Tangent => match normal {
            Some(n) => x3 - (s.step * d.dot(n)) * n,
            None => x3,
        },
        SurfaceMode::Lift => surface_lift(stencils, rest, i, s, star, w, literal, boundary),
    };
    Some(xi + (1.0 - beta) * (x3 - xi) + beta * (xs - xi))
}

/// §7: the same displacement computed in the pose decal chart and lifted onto the star (absolute position).
#[allow(clippy::too_many_arguments)]
fn surface_lift(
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
        match (&rest.fit, s.rotation_mode) {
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
fn fit_covariance(stencils: &Stencils, fit: &FitRest, i: usize, spokes: &[DVec3], n: DVec3) -> DMat3 {
    let rest_center = fit.points[i];
    let mut c = DMat3::ZERO;
    let mut rest_length = 0.0;
    for (e, &j) in spokes.iter().zip(stencils.ring(i)) {
        let r = fit.points[j as usize] - rest_center;
        rest_length += r.length();
        c += outer(*e, r);
    }
    let l = rest_length / spokes.len().max(1) as f64;
    c + outer(n, fit.normals[i]) * (l * l)
}

#[inline]
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
