//! Quad tori: a doubly wrapped lattice whose tube (minor) angle runs fastest, wound outward, on the standard
//! parametrisation about the z axis; the angle of step `k` of `n` and the point at two angles, for tori with
//! bumps or twists of their own.

use crate::grid::{Wrap, grid_points, quad_grid};
use crate::mesh::{Mesh, Topology};
use glam::DVec3;

/// Angle of step `k` of `n` around a full turn, `2π k / n`.
pub fn turn(k: usize, n: usize) -> f64 {
    std::f64::consts::TAU * k as f64 / n as f64
}

/// The point of the torus about z of `major_radius` and tube `minor_radius` at angle `major` about z and `minor`
/// around the tube: `((R + r cos minor) cos major, (R + r cos minor) sin major, r sin minor)`.
pub fn torus_point(major_radius: f64, minor_radius: f64, major: f64, minor: f64) -> DVec3 {
    let ring = major_radius + minor_radius * minor.cos();
    DVec3::new(ring * major.cos(), ring * major.sin(), minor_radius * minor.sin())
}

/// Quads of a torus with `major` steps about its axis and `minor` around its tube, vertex
/// `major_step * minor + minor_step`: the [`Wrap::Both`] lattice of `minor` columns and `major` rows, flipped so that
/// faces wind counter-clockwise seen from outside on [`torus_point`]'s parametrisation.
pub fn torus_topology(major: usize, minor: usize) -> Topology {
    quad_grid(minor, major, Wrap::Both).flipped()
}

/// A closed quad torus ([`torus_topology`]) with vertex `j * minor + i` at
/// `torus_point(major_radius, minor_radius, turn(j, major), turn(i, minor))`.
pub fn torus(major: usize, minor: usize, major_radius: f64, minor_radius: f64) -> Mesh {
    let points =
        grid_points(minor, major, |i, j| torus_point(major_radius, minor_radius, turn(j, major), turn(i, minor)));
    Mesh::new(torus_topology(major, minor), points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torus_is_closed_genus_one_and_encloses_its_volume_outward() {
        let (major, minor, big, small) = (48, 24, 2.0, 0.5);
        let m = torus(major, minor, big, small);
        assert_eq!((m.points.len(), m.counts.len()), (major * minor, major * minor));
        let t = m.topology();
        assert!(t.is_consistently_wound());
        assert_eq!(t.boundary_edge_count(), 0);
        assert_eq!(m.euler_characteristic(), 0);
        // Positive volume means outward winding; the polyhedron is inscribed, so a little under 2π² R r².
        let exact = 2.0 * std::f64::consts::PI.powi(2) * big * small * small;
        let v = m.signed_volume();
        assert!(v > 0.98 * exact && v < exact, "{v} vs {exact}");
    }

    #[test]
    fn the_tube_angle_runs_fastest() {
        let m = torus(8, 4, 3.0, 1.0);
        assert!((m.points[0] - DVec3::new(4.0, 0.0, 0.0)).length() < 1e-15);
        assert!((m.points[1] - DVec3::new(3.0, 0.0, 1.0)).length() < 1e-15, "minor step 1 is a quarter turn");
        assert!((m.points[4] - DVec3::new(4.0, 4.0, 0.0) / 2f64.sqrt()).length() < 1e-15, "major step 1");
        assert_eq!(turn(3, 4), 1.5 * std::f64::consts::PI);
    }
}
