//! Surface-constrained (volume control) update: lifting a 2D chart target back onto the star (docs/method.md §7, A14).
//!
//! The target `p` (relative to the vertex, in the pose chart) is located in its angular wedge and interpolated
//! barycentrically on the triangle (centre, j_k, j_{k+1}), so the lifted point lies on the star's surface.

use crate::decal::EPS;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;

/// Lift chart target `p` onto the star of a vertex at `center` whose neighbours are `neighbours` (chart points `u`,
/// angles `phi`, degeneracy flags). Returns the lifted 3D point.
#[allow(clippy::too_many_arguments)]
pub fn lift(
    p: DVec2,
    center: DVec3,
    neighbours: &[DVec3],
    u: &[DVec2],
    phi: &[f64],
    degenerate: &[bool],
    boundary: bool,
    mean_length: f64,
) -> DVec3 {
    if p.length() <= 1e-12 * mean_length {
        return center;
    }
    // Non-degenerate spokes in ring order; wedges join consecutive ones (and the last to the first inside).
    let live = |k: usize| !degenerate[k];
    let n = u.len();
    let count = (0..n).filter(|&k| live(k)).count();
    if count < 2 {
        return center;
    }
    let wedges = if boundary { count - 1 } else { count };
    // k-th live spoke index.
    let nth = |w: usize| (0..n).filter(|&k| live(k)).nth(w % count).unwrap_or(0);
    let mut theta = p.y.atan2(p.x);
    if theta < 0.0 {
        theta += TAU;
    }
    let last_angle = phi[nth(count - 1)];
    if boundary && theta > last_angle {
        return slide(p, center, neighbours, u, nth(0), nth(count - 1));
    }
    // Wedge containing theta: the last live spoke whose angle is <= theta.
    let mut wedge = wedges - 1;
    for w in 0..count {
        if phi[nth(w)] <= theta {
            wedge = w;
        } else {
            break;
        }
    }
    let wedge = wedge.min(wedges - 1);
    let tiny = EPS * mean_length * mean_length;
    let det = |w: usize| {
        let (a, b) = (nth(w), nth(w + 1));
        u[a].perp_dot(u[b])
    };
    if det(wedge) > tiny {
        return on_wedge(p, center, neighbours, u, nth(wedge), nth(wedge + 1), false);
    }
    // §7 step 5: degenerate wedge, try the neighbouring wedges with clamped barycentrics.
    let mut candidates = Vec::with_capacity(2);
    if boundary {
        if wedge + 1 < wedges {
            candidates.push(wedge + 1);
        }
        if wedge > 0 {
            candidates.push(wedge - 1);
        }
    } else {
        candidates.push((wedge + 1) % wedges);
        candidates.push((wedge + wedges - 1) % wedges);
    }
    for w in candidates {
        if det(w) > tiny {
            return on_wedge(p, center, neighbours, u, nth(w), nth(w + 1), true);
        }
    }
    if boundary {
        // §7 step 6: a corner whose only wedge is degenerate slides along its boundary spokes.
        return slide(p, center, neighbours, u, nth(0), nth(count - 1));
    }
    center
}

/// Barycentric interpolation on the triangle (0, u_a, u_b) ↦ (center, x_a, x_b); beyond the outer edge the centre
/// weight is clamped to 0; `clamp_all` also clamps negative spoke weights (for a wedge not containing `p`).
fn on_wedge(p: DVec2, center: DVec3, nb: &[DVec3], u: &[DVec2], a: usize, b: usize, clamp_all: bool) -> DVec3 {
    let det = u[a].perp_dot(u[b]);
    let mut l1 = p.perp_dot(u[b]) / det;
    let mut l2 = u[a].perp_dot(p) / det;
    if clamp_all {
        l1 = l1.max(0.0);
        l2 = l2.max(0.0);
    }
    let mut l0 = 1.0 - l1 - l2;
    if l0 < 0.0 {
        let s = l1 + l2;
        l1 /= s;
        l2 /= s;
        l0 = 0.0;
    }
    l0 * center + l1 * nb[a] + l2 * nb[b]
}

/// Project `p` onto the nearer of the two boundary spoke segments `[0, u_first]`, `[0, u_last]` (§7 steps 4, 6).
fn slide(p: DVec2, center: DVec3, nb: &[DVec3], u: &[DVec2], first: usize, last: usize) -> DVec3 {
    let project = |k: usize| {
        let t = (p.dot(u[k]) / u[k].length_squared()).clamp(0.0, 1.0);
        (t, (p - t * u[k]).length_squared())
    };
    let (t0, d0) = project(first);
    let (t1, d1) = project(last);
    if d0 <= d1 { center + t0 * (nb[first] - center) } else { center + t1 * (nb[last] - center) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar_star() -> (Vec<DVec3>, Vec<DVec2>, Vec<f64>) {
        let nb = vec![
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, -1.0, 0.0),
        ];
        let u: Vec<DVec2> = nb.iter().map(|p| p.truncate()).collect();
        let phi: Vec<f64> = (0..4).map(|k| k as f64 * std::f64::consts::FRAC_PI_2).collect();
        (nb, u, phi)
    }

    #[test]
    fn planar_lift_is_the_identity_inside_the_star() {
        let (nb, u, phi) = planar_star();
        for p in [DVec2::new(0.2, 0.1), DVec2::new(-0.3, 0.25), DVec2::new(-0.1, -0.4), DVec2::new(0.3, -0.2)] {
            let x = lift(p, DVec3::ZERO, &nb, &u, &phi, &[false; 4], false, 1.0);
            assert!((x - p.extend(0.0)).length() < 1e-15, "{p} -> {x}");
        }
    }

    #[test]
    fn targets_beyond_the_outer_edge_are_clamped_onto_it() {
        let (nb, u, phi) = planar_star();
        let x = lift(DVec2::new(2.0, 2.0), DVec3::ZERO, &nb, &u, &phi, &[false; 4], false, 1.0);
        assert!((x - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-15);
    }

    #[test]
    fn boundary_targets_in_the_empty_half_plane_slide_along_the_boundary() {
        let (nb, u, phi) = planar_star();
        let x = lift(DVec2::new(0.4, -0.3), DVec3::ZERO, &nb[..3], &u[..3], &phi[..3], &[false; 3], true, 1.0);
        assert!((x - DVec3::new(0.4, 0.0, 0.0)).length() < 1e-15);
    }

    #[test]
    fn valence_two_corner_slides_along_its_spokes() {
        let nb = vec![DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 2.0, 0.0)];
        let u = vec![DVec2::new(1.0, 0.0), DVec2::new(-2.0, 0.0)];
        let phi = vec![0.0, std::f64::consts::PI];
        let x = lift(DVec2::new(-0.5, 0.3), DVec3::ZERO, &nb, &u, &phi, &[false; 2], true, 1.5);
        assert!((x - DVec3::new(0.0, 0.5, 0.0)).length() < 1e-15);
    }
}
