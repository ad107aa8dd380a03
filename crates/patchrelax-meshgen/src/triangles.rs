//! Triangle lattices: the equilateral (hexagonal) lattice, rows offset by half a step so that every interior vertex
//! has valence 6. (A quad grid split along one diagonal is [`crate::Topology::triangulated`] of [`crate::quad_grid`].)

use crate::mesh::Mesh;
use glam::DVec3;

/// `nx × ny` vertices of unit spacing, vertex `r * nx + c` at `(c + (r mod 2) / 2, r √3/2, 0)`; two triangles per
/// lattice cell, counter-clockwise seen from +z.
pub fn tri_lattice(nx: usize, ny: usize) -> Mesh {
    let h = 3f64.sqrt() / 2.0;
    let mut points = Vec::new();
    for r in 0..ny {
        for c in 0..nx {
            points.push(DVec3::new(c as f64 + 0.5 * (r % 2) as f64, r as f64 * h, 0.0));
        }
    }
    let mut indices = Vec::new();
    let id = |r: usize, c: usize| (r * nx + c) as i32;
    for r in 0..ny - 1 {
        for c in 0..nx - 1 {
            if r % 2 == 0 {
                indices.extend_from_slice(&[id(r, c), id(r, c + 1), id(r + 1, c)]);
                indices.extend_from_slice(&[id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)]);
            } else {
                indices.extend_from_slice(&[id(r, c), id(r + 1, c + 1), id(r + 1, c)]);
                indices.extend_from_slice(&[id(r, c), id(r, c + 1), id(r + 1, c + 1)]);
            }
        }
    }
    let faces = indices.len() / 3;
    Mesh { counts: vec![3; faces], indices, points }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_a_disc_of_unit_equilateral_triangles_facing_plus_z() {
        let (nx, ny) = (7, 6);
        let m = tri_lattice(nx, ny);
        let t = m.topology();
        assert_eq!(t.face_count(), 2 * (nx - 1) * (ny - 1));
        assert!(t.is_consistently_wound());
        assert_eq!(m.euler_characteristic(), 1);
        for face in t.faces() {
            let p: Vec<DVec3> = face.iter().map(|&v| m.points[v as usize]).collect();
            for k in 0..3 {
                assert!(((p[(k + 1) % 3] - p[k]).length() - 1.0).abs() < 1e-12, "{face:?}");
            }
            assert!((p[1] - p[0]).cross(p[2] - p[0]).z > 0.0, "{face:?}");
        }
        // Interior vertices have valence 6.
        let edges = t.edges();
        for v in [nx + 2, 2 * nx + 3] as [usize; 2] {
            let valence = edges.iter().filter(|e| e.0 as usize == v || e.1 as usize == v).count();
            assert_eq!(valence, 6, "vertex {v}");
        }
    }
}
