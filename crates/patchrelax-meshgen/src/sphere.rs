//! Unit spheres: the UV sphere about the y axis (latitude bands of quads, triangle fans at the poles), and an
//! evenly spread point set on the sphere (a Fibonacci spiral) for tests that need points, not faces.

use crate::mesh::Mesh;
use crate::torus::turn;
use glam::DVec3;

/// A closed UV sphere of radius 1 about the y axis: `rings` latitude bands, `segments` longitudes. Vertex 0 is the
/// north pole (+y), 1 the south pole, then ring `r` (1 ≤ r < rings, polar angle `π r / rings`) from vertex
/// `2 + (r − 1) · segments`, longitude `k` at `(sin θ cos φ, cos θ, −sin θ sin φ)`. Faces: the two pole triangles of
/// each longitude first, then the bands' quads; all wind counter-clockwise seen from outside.
pub fn uv_sphere(rings: usize, segments: usize) -> Mesh {
    let mut points = vec![DVec3::Y, -DVec3::Y];
    for r in 1..rings {
        let theta = std::f64::consts::PI * r as f64 / rings as f64;
        for k in 0..segments {
            let phi = turn(k, segments);
            points.push(DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()));
        }
    }
    let at = |r: usize, k: usize| (2 + (r - 1) * segments + k % segments) as i32;
    let (mut counts, mut indices) = (Vec::new(), Vec::new());
    for k in 0..segments {
        counts.extend([3, 3]);
        indices.extend([0, at(1, k), at(1, k + 1), 1, at(rings - 1, k + 1), at(rings - 1, k)]);
    }
    for r in 1..rings - 1 {
        for k in 0..segments {
            counts.push(4);
            indices.extend([at(r, k), at(r + 1, k), at(r + 1, k + 1), at(r, k + 1)]);
        }
    }
    Mesh { counts, indices, points }
}

/// `n` points spread evenly over the unit sphere along a Fibonacci spiral about y (heights
/// `1 − (2k + 1) / n`, golden-angle steps of longitude).
pub fn fibonacci_sphere(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let y = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let t = golden * k as f64;
            DVec3::new(r * t.cos(), y, r * t.sin())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uv_sphere_is_closed_outward_with_pole_fans() {
        let (rings, segments) = (8, 12);
        let m = uv_sphere(rings, segments);
        assert_eq!(m.points.len(), 2 + (rings - 1) * segments);
        assert_eq!(m.counts.iter().filter(|&&n| n == 3).count(), 2 * segments);
        assert_eq!(m.counts.iter().filter(|&&n| n == 4).count(), (rings - 2) * segments);
        let t = m.topology();
        assert!(t.is_consistently_wound());
        assert_eq!(t.boundary_edge_count(), 0);
        assert_eq!(m.euler_characteristic(), 2);
        assert!(m.points.iter().all(|p| (p.length() - 1.0).abs() < 1e-15));
        // Outward: a positive volume, a little under the ball's (the polyhedron is inscribed).
        let v = m.signed_volume();
        assert!(v > 0.85 * 4.0 / 3.0 * std::f64::consts::PI && v < 4.0 / 3.0 * std::f64::consts::PI, "{v}");
        // Each pole has valence `segments`.
        let north = t.edges().iter().filter(|e| e.0 == 0).count();
        assert_eq!(north, segments);
    }

    #[test]
    fn fibonacci_points_are_on_the_sphere_and_balanced() {
        let p = fibonacci_sphere(400);
        assert!(p.iter().all(|q| (q.length() - 1.0).abs() < 1e-12));
        let centroid = p.iter().sum::<DVec3>() / p.len() as f64;
        assert!(centroid.length() < 0.01, "{centroid}");
        assert!(p.iter().all(|q| q.y.abs() < 1.0), "no point sits on a pole");
    }
}
