//! Open round tubes along +x: `rings` rings of `segments` points, ring spacing graded towards the middle by a power
//! law (the CLI demo's and the skinned-tube scene's shape); the ring lattice closed around its columns.

use crate::grid::{Wrap, grid_points, quad_grid};
use crate::mesh::Mesh;
use crate::torus::turn;
use glam::DVec3;

/// Points of the tube of `length` and `radius` along +x: vertex `j * segments + i` at
/// `(x_j, radius cos φ_i, radius sin φ_i)`, `φ_i = 2π i / segments`, with ring `j` at
/// `x_j = length / 2 · (1 + sign(s) |s|^grading)`, `s = 2 j / (rings − 1) − 1`: `grading` 1 spaces the rings evenly,
/// more than 1 packs them towards the middle.
pub fn tube_points(segments: usize, rings: usize, length: f64, radius: f64, grading: f64) -> Vec<DVec3> {
    grid_points(segments, rings, |i, j| {
        let s = 2.0 * j as f64 / (rings - 1) as f64 - 1.0;
        let x = 0.5 * length * (1.0 + s.signum() * s.abs().powf(grading));
        let a = turn(i, segments);
        DVec3::new(x, radius * a.cos(), radius * a.sin())
    })
}

/// The open tube of [`tube_points`] with the [`Wrap::Columns`] lattice: quads wind counter-clockwise seen from
/// outside.
pub fn tube(segments: usize, rings: usize, length: f64, radius: f64, grading: f64) -> Mesh {
    Mesh::new(quad_grid(segments, rings, Wrap::Columns), tube_points(segments, rings, length, radius, grading))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tube_is_an_open_cylinder_wound_outward() {
        let (segments, rings) = (16, 9);
        let m = tube(segments, rings, 6.0, 0.5, 1.3);
        let t = m.topology();
        assert_eq!((m.points.len(), t.face_count()), (segments * rings, segments * (rings - 1)));
        assert!(t.is_consistently_wound());
        assert_eq!((m.euler_characteristic(), t.boundary_edge_count()), (0, 2 * segments));
        for face in t.faces() {
            let p: Vec<DVec3> = face.iter().map(|&v| m.points[v as usize]).collect();
            let normal = (p[1] - p[0]).cross(p[3] - p[0]);
            let centre = p.iter().sum::<DVec3>() / 4.0;
            assert!(normal.dot(DVec3::new(0.0, centre.y, centre.z)) > 0.0, "face {face:?} points inwards");
        }
    }

    #[test]
    fn grading_packs_rings_towards_the_middle_and_keeps_the_ends() {
        let x = |grading| -> Vec<f64> { tube_points(4, 9, 6.0, 0.5, grading).iter().step_by(4).map(|p| p.x).collect() };
        let (even, graded) = (x(1.0), x(1.3));
        assert_eq!((even[0], even[8], graded[0], graded[8]), (0.0, 6.0, 0.0, 6.0));
        assert!((even[4] - 3.0).abs() < 1e-15 && (graded[4] - 3.0).abs() < 1e-15);
        assert!(even.windows(2).all(|w| (w[1] - w[0] - 0.75).abs() < 1e-12));
        assert!(graded[5] - graded[4] < graded[8] - graded[7], "middle spans shorter than end spans");
        assert!(tube_points(8, 2, 1.0, 2.0, 1.0).iter().all(|p| (p.y.hypot(p.z) - 2.0).abs() < 1e-15));
    }
}
