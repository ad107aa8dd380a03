//! Span-aware weights `w_k ∝ |c̲_k| (f̄_k − f̲_k)` computed on the rest decal map (docs/method.md §4, A1–A4).
//!
//! For spoke `k` the other chart points are measured in the edge frame (tangent along `û_k`, normal rotated +90°):
//! circulation `c_m = û_m·t`, flux `f_m = û_m·ν`, with the extremes clamped by the origin (the centre vertex).
//! `|c̲|` is how far the star reaches backwards along the edge, `f̄ − f̲` its width across the edge.

use crate::decal::EPS;
use glam::DVec2;

/// Extremes of one spoke's edge frame: `(c̲, c̄, f̲, f̄)`, each clamped by 0.
#[inline]
pub fn extremes(u: &[DVec2], k: usize) -> (f64, f64, f64, f64) {
    let t = u[k].normalize_or_zero();
    let nu = t.perp();
    let (mut c_lo, mut c_hi, mut f_lo, mut f_hi) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (m, p) in u.iter().enumerate() {
        if m == k {
            continue;
        }
        let (c, f) = (p.dot(t), p.dot(nu));
        c_lo = c_lo.min(c);
        c_hi = c_hi.max(c);
        f_lo = f_lo.min(f);
        f_hi = f_hi.max(f);
    }
    (c_lo, c_hi, f_lo, f_hi)
}

/// Normalised span-aware weights of one star from its rest chart `u`.
///
/// `degenerate` marks zero-length spokes (weight 0); `mean_length` is ℓ of A26. Fallbacks (A4): if `Σŵ ≤ (εℓ)²`
/// use `ŵ_k = |c̲_k|` (1D span interpolation); if that is also ~0, uniform over the non-degenerate spokes.
/// The result is non-negative and sums to 1 whenever one spoke is non-degenerate.
pub fn span_weights(u: &[DVec2], degenerate: &[bool], mean_length: f64, w: &mut [f64]) {
    let mut sum = 0.0;
    for k in 0..u.len() {
        w[k] = if degenerate[k] {
            0.0
        } else {
            let (c_lo, _, f_lo, f_hi) = extremes(u, k);
            c_lo.abs() * (f_hi - f_lo)
        };
        sum += w[k];
    }
    let tiny = EPS * mean_length;
    if sum <= tiny * tiny {
        sum = 0.0;
        for k in 0..u.len() {
            w[k] = if degenerate[k] { 0.0 } else { extremes(u, k).0.abs() };
            sum += w[k];
        }
        if sum <= tiny {
            let live = degenerate.iter().filter(|d| !**d).count().max(1) as f64;
            for k in 0..u.len() {
                w[k] = if degenerate[k] { 0.0 } else { 1.0 / live };
            }
            return;
        }
    }
    w.iter_mut().for_each(|x| *x /= sum);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights(u: &[DVec2]) -> Vec<f64> {
        let deg: Vec<bool> = u.iter().map(|p| p.length() == 0.0).collect();
        let l = u.iter().map(|p| p.length()).sum::<f64>() / u.len() as f64;
        let mut w = vec![0.0; u.len()];
        span_weights(u, &deg, l, &mut w);
        w
    }

    #[test]
    fn grid_star_gets_half_the_1d_interpolation_weights_of_each_span() {
        // §9: E = a, N = c, W = b, S = e with a=1, b=2, c=0.5, e=3.
        let u = [DVec2::new(1.0, 0.0), DVec2::new(0.0, 0.5), DVec2::new(-2.0, 0.0), DVec2::new(0.0, -3.0)];
        let w = weights(&u);
        let expected = [1.0 / 3.0, 3.0 / 7.0, 1.0 / 6.0, 1.0 / 14.0];
        for k in 0..4 {
            assert!((w[k] - expected[k]).abs() < 1e-15, "{w:?}");
        }
        let v: DVec2 = u.iter().zip(&w).map(|(p, w)| *p * *w).sum();
        assert!(v.length() < 1e-15);
    }

    #[test]
    fn straight_boundary_gives_the_inward_spoke_no_weight() {
        let u = [DVec2::new(1.0, 0.0), DVec2::new(0.0, 0.5), DVec2::new(-2.0, 0.0)];
        let w = weights(&u);
        assert!((w[0] - 2.0 / 3.0).abs() < 1e-15 && (w[2] - 1.0 / 3.0).abs() < 1e-15 && w[1] == 0.0);
    }

    #[test]
    fn boundary_corner_falls_back_to_1d_interpolation() {
        let u = [DVec2::new(1.0, 0.0), DVec2::new(-0.5, 1e-17)];
        let w = weights(&u);
        assert!((w[0] - 1.0 / 3.0).abs() < 1e-12 && (w[1] - 2.0 / 3.0).abs() < 1e-12, "{w:?}");
    }

    #[test]
    fn regular_valence_six_star_is_uniform() {
        let u: Vec<DVec2> = (0..6).map(|k| DVec2::from_angle(k as f64 * std::f64::consts::TAU / 6.0)).collect();
        assert!(weights(&u).iter().all(|w| (w - 1.0 / 6.0).abs() < 1e-14));
    }

    #[test]
    fn cube_corner_chart_is_uniform() {
        let u: Vec<DVec2> = (0..3).map(|k| DVec2::from_angle(k as f64 * std::f64::consts::TAU / 3.0)).collect();
        assert!(weights(&u).iter().all(|w| (w - 1.0 / 3.0).abs() < 1e-14));
    }

    #[test]
    fn weights_do_not_depend_on_chart_rotation_mirroring_or_start_spoke() {
        let u = [DVec2::new(1.0, 0.2), DVec2::new(0.1, 0.7), DVec2::new(-1.4, 0.1), DVec2::new(-0.2, -0.9)];
        let w = weights(&u);
        let rot = DVec2::from_angle(0.77);
        let rotated: Vec<DVec2> = u.iter().map(|p| rot.rotate(*p)).collect();
        let mirrored: Vec<DVec2> = u.iter().map(|p| DVec2::new(p.x, -p.y)).collect();
        let mut shifted = u.to_vec();
        shifted.rotate_left(1);
        let (wr, wm, mut ws) = (weights(&rotated), weights(&mirrored), weights(&shifted));
        ws.rotate_right(1);
        for k in 0..4 {
            assert!((wr[k] - w[k]).abs() < 1e-14 && (wm[k] - w[k]).abs() < 1e-14 && (ws[k] - w[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn skewed_star_keeps_linear_precision_when_opposite_spokes_reach_furthest_back() {
        let g = std::f64::consts::FRAC_PI_3;
        let dir = |a: f64, l: f64| l * DVec2::from_angle(a);
        let u = [dir(0.0, 1.0), dir(g, 1.0), dir(std::f64::consts::PI, 1.0), dir(g + std::f64::consts::PI, 1.0)];
        let w = weights(&u);
        assert!(w.iter().all(|x| (x - 0.25).abs() < 1e-14));
        let u2 = [dir(0.0, 1.0), dir(g, 2.0), dir(std::f64::consts::PI, 0.3), dir(g + std::f64::consts::PI, 1.5)];
        let w2 = weights(&u2);
        let v: DVec2 = u2.iter().zip(&w2).map(|(p, w)| *p * *w).sum();
        assert!(v.length() > 1e-3);
    }

    #[test]
    fn degenerate_stars_get_finite_weights_that_sum_to_one() {
        for u in [
            vec![DVec2::ZERO, DVec2::new(1.0, 0.0), DVec2::new(-1.0, 0.0)],
            vec![DVec2::new(1.0, 0.0), DVec2::new(2.0, 0.0), DVec2::new(3.0, 0.0)],
            vec![DVec2::new(1.0, 0.0); 3],
        ] {
            let w = weights(&u);
            assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0));
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14, "{w:?}");
        }
    }
}
