//! Decal maps: the length-preserving, angle-normalised polar chart of a vertex star (docs/method.md §3).
//!
//! Spoke `k` lands at `u_k = ‖e_k‖ (cos φ_k, sin φ_k)`, with `φ_0 = 0` and consecutive angles proportional to the 3D
//! gap angles, scaled so they sum to 2π (interior) or π (boundary, a half-disk). Zero-length spokes (A26/A7) sit at
//! the origin and are left out of the angle sums.

use glam::{DVec2, DVec3};

/// Relative tolerance ε of A26 (relative to the star's mean spoke length).
pub const EPS: f64 = 1e-6;

/// Which spokes of a star are non-degenerate, and the star's mean spoke length ℓ (A26).
///
/// ℓ is the mean over the non-degenerate spokes; a spoke is degenerate when `‖e‖ ≤ ε·ℓ₀`, with ℓ₀ the mean over all
/// spokes (a first estimate that zero-length spokes can only lower).
#[inline]
pub fn classify(lengths: &[f64], degenerate: &mut [bool]) -> Option<f64> {
    let n = lengths.len();
    if n == 0 {
        return None;
    }
    let l0 = lengths.iter().sum::<f64>() / n as f64;
    if l0.is_nan() || l0 <= 0.0 {
        degenerate.iter_mut().for_each(|d| *d = true);
        return None;
    }
    let (mut sum, mut count) = (0.0, 0usize);
    for (d, &l) in degenerate.iter_mut().zip(lengths) {
        *d = l <= EPS * l0;
        if !*d {
            sum += l;
            count += 1;
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// Unsigned angle between two vectors, `atan2(‖a×b‖, a·b)` (robust near 0 and π).
#[inline]
pub fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Compute the decal map of one star.
///
/// Inputs: the spokes, their lengths and degeneracy flags (from [`classify`]), and whether the star is a boundary
/// star. Outputs: chart points `u` and polar angles `phi` (a degenerate spoke gets `u = 0` and the angle of the spoke
/// before it). Returns `false` when there is no chart (fewer than two usable spokes or all gaps ~0, A27).
pub fn decal_map(
    spokes: &[DVec3],
    lengths: &[f64],
    degenerate: &[bool],
    boundary: bool,
    u: &mut [DVec2],
    phi: &mut [f64],
) -> bool {
    let n = spokes.len();
    let Some(first) = degenerate.iter().position(|d| !d) else {
        return false;
    };
    // Raw gap angles: phi[k] temporarily holds the unnormalised cumulative angle.
    let mut total = 0.0;
    let mut previous = first;
    for k in 0..n {
        if k > first && !degenerate[k] {
            total += angle(spokes[previous], spokes[k]);
            previous = k;
        }
        phi[k] = if k < first { 0.0 } else { total };
    }
    let target = if boundary {
        std::f64::consts::PI
    } else {
        total += angle(spokes[previous], spokes[first]);
        std::f64::consts::TAU
    };
    if total <= EPS || previous == first {
        return false;
    }
    let s = target / total;
    for k in 0..n {
        phi[k] *= s;
        u[k] = if degenerate[k] { DVec2::ZERO } else { lengths[k] * DVec2::new(phi[k].cos(), phi[k].sin()) };
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn chart(spokes: &[DVec3], boundary: bool) -> (Vec<DVec2>, Vec<f64>) {
        let lengths: Vec<f64> = spokes.iter().map(|e| e.length()).collect();
        let mut deg = vec![false; spokes.len()];
        classify(&lengths, &mut deg).unwrap();
        let mut u = vec![DVec2::ZERO; spokes.len()];
        let mut phi = vec![0.0; spokes.len()];
        assert!(decal_map(spokes, &lengths, &deg, boundary, &mut u, &mut phi));
        (u, phi)
    }

    fn bumpy_star() -> Vec<DVec3> {
        vec![
            DVec3::new(1.0, 0.1, 0.3),
            DVec3::new(0.2, 0.9, -0.2),
            DVec3::new(-1.3, 0.2, 0.4),
            DVec3::new(-0.1, -0.8, 0.1),
            DVec3::new(0.7, -0.7, -0.5),
        ]
    }

    #[test]
    fn chart_keeps_lengths_and_normalises_angles_to_a_full_turn() {
        let e = bumpy_star();
        let (u, phi) = chart(&e, false);
        for k in 0..e.len() {
            assert!((u[k].length() - e[k].length()).abs() < 1e-14);
        }
        assert_eq!(phi[0], 0.0);
        assert!(u[0].y.abs() < 1e-15 && u[0].x > 0.0);
        let gaps: Vec<f64> = (0..5).map(|k| angle(e[k], e[(k + 1) % 5])).collect();
        let s = TAU / gaps.iter().sum::<f64>();
        for k in 0..4 {
            assert!((phi[k + 1] - phi[k] - s * gaps[k]).abs() < 1e-13);
        }
        assert!((phi[4] + s * gaps[4] - TAU).abs() < 1e-13);
    }

    #[test]
    fn boundary_chart_is_a_half_disk_with_boundary_spokes_at_zero_and_pi() {
        let e = bumpy_star();
        let (u, phi) = chart(&e[..4], true);
        assert!((phi[3] - PI).abs() < 1e-14);
        assert!(u.iter().all(|p| p.y >= -1e-14));
    }

    #[test]
    fn chart_is_invariant_under_rigid_motion_and_scales_with_the_star() {
        let e = bumpy_star();
        let (u, _) = chart(&e, false);
        let q = glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.1);
        let moved: Vec<DVec3> = e.iter().map(|&s| 2.5 * (q * s)).collect();
        let (u2, _) = chart(&moved, false);
        for k in 0..e.len() {
            assert!((u2[k] - 2.5 * u[k]).length() < 1e-13);
        }
    }

    #[test]
    fn zero_length_spoke_sits_at_the_origin_and_is_skipped_in_the_angles() {
        let mut e = bumpy_star();
        e.insert(2, DVec3::ZERO);
        let (u, phi) = chart(&e, false);
        assert_eq!(u[2], DVec2::ZERO);
        let (u_ref, _) = chart(&bumpy_star(), false);
        assert!((u[3] - u_ref[2]).length() < 1e-14);
        assert!(phi.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn coincident_spokes_have_no_chart() {
        let e = vec![DVec3::X; 4];
        let lengths = vec![1.0; 4];
        let deg = vec![false; 4];
        let mut u = vec![DVec2::ZERO; 4];
        let mut phi = vec![0.0; 4];
        assert!(!decal_map(&e, &lengths, &deg, false, &mut u, &mut phi));
        let zero = vec![DVec3::ZERO; 3];
        let mut d = vec![false; 3];
        assert!(classify(&[0.0; 3], &mut d).is_none());
        assert!(!decal_map(&zero, &[0.0; 3], &d, false, &mut u[..3], &mut phi[..3]));
    }
}
