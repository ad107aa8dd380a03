//! The per-vertex update: 3D displacement `d_i = v_i − α R_i v̂_i` (ALGORITHM.md §6) and its blend with the
//! surface-constrained target (§7, A15).

use crate::frame::{fit_rotation, frame, star_normal, wedge_normal};
use crate::rest::{NO_CHART, NO_FRAME, Rest, face_normal_sum};
use crate::settings::{RotationMode, Settings};
use crate::star::Star;
use crate::stencil::Stencils;
use crate::surface::lift;
use glam::{DMat3, DVec2, DVec3};

/// New position of vertex `i` before the mask is applied, or `None` when the vertex does not move this iteration
/// (frozen star, no rest chart, or — when α ≠ 0 — no pose frame, A29).
#[inline]
pub fn update(stencils: &Stencils, rest: &Rest, x: &[DVec3], i: usize, s: &Settings, star: &mut Star) -> Option<DVec3> {
    if stencils.is_frozen(i) || rest.flags[i] & NO_CHART != 0 {
        return None;
    }
    if !star.measure(stencils, x, i) {
        return None;
    }
    let boundary = stencils.is_boundary(i);
    let w = rest.weights(stencils, i);
    let xi = x[i];
    let v: DVec3 = star.spokes.iter().zip(w).map(|(e, w)| *e * *w).sum();
    let rotate = s.alpha != 0.0;
    if rotate && rest.flags[i] & NO_FRAME != 0 {
        return None;
    }
    let l = star.mean_length;
    let anchor = rest.anchor(i);
    // R v̂ (3D) and, for the fit mode, the rotation itself (its normal also regularises the 2D fit).
    let rv = if rotate {
        let n =
            star_normal(wedge_normal(&star.spokes, &star.degenerate, boundary), l, || face_normal_sum(stencils, x, i))?;
        match (&rest.fit, s.rotation_mode) {
            (Some(fit), RotationMode::Fit) => {
                fit_rotation(fit_covariance(stencils, fit, i, &star.spokes, n)) * rest.offset[i]
            }
            _ => frame(n, star.spokes[anchor], l)? * rest.offset[i],
        }
    } else {
        DVec3::ZERO
    };
    let x3 = xi + s.step * (v - s.alpha * rv);
    let beta = s.surface_blend;
    if beta == 0.0 {
        return Some(x3);
    }
    let xs = if star.decal(boundary) {
        let v2: DVec2 = star.chart.iter().zip(w).map(|(u, w)| *u * *w).sum();
        let rv2 = if !rotate {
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
                _ => DVec2::from_angle(star.angles[anchor]).rotate(rest.offset2d[i]),
            }
        };
        let p = s.step * (v2 - s.alpha * rv2);
        xi + lift(p, DVec3::ZERO, &star.spokes, &star.chart, &star.angles, &star.degenerate, boundary, l)
    } else {
        xi
    };
    Some((1.0 - beta) * x3 + beta * xs)
}

/// Cross-covariance `C = Σ e_k ê_kᵀ + ℓ̂² n n̂ᵀ` of the `fit` rotation (§5), uniform spoke weights.
fn fit_covariance(stencils: &Stencils, fit: &crate::rest::FitRest, i: usize, spokes: &[DVec3], n: DVec3) -> DMat3 {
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
