//! Cubes: the unit cube `[0, 1]³` as six quads, and the cube-sphere (each cube face an `n × n` lattice, warped by
//! equal angles and projected onto the unit sphere), both closed and wound outward.

use crate::mesh::{Mesh, Topology};
use glam::DVec3;
use std::collections::HashMap;

/// The unit cube `[0, 1]³`: vertex `v` at `(v & 1, (v >> 1) & 1, (v >> 2) & 1)`; face `f` is perpendicular to axis
/// `f / 2`, at coordinate `f % 2`, and winds counter-clockwise seen from outside.
pub fn unit_cube() -> Mesh {
    let points = (0..8).map(|v| DVec3::new((v & 1) as f64, ((v >> 1) & 1) as f64, ((v >> 2) & 1) as f64)).collect();
    let indices = vec![0, 4, 6, 2, 1, 3, 7, 5, 0, 1, 5, 4, 2, 6, 7, 3, 0, 2, 3, 1, 4, 5, 7, 6];
    Mesh { counts: vec![4; 6], indices, points }
}

/// A closed cube-sphere of radius 1: each cube face split into `n × n` quads, the lattice mapped with the
/// equal-angle (tangent) warp and normalised onto the sphere (`6 n² + 2` vertices, shared along the cube's edges);
/// faces wind outward.
pub fn cube_sphere(n: usize) -> (Topology, Vec<DVec3>) {
    let mut index: HashMap<[i64; 3], i32> = HashMap::new();
    let mut points = Vec::new();
    let mut t = Topology::default();
    let n_i = n as i64;
    let warp = |k: i64| (std::f64::consts::FRAC_PI_4 * (2.0 * k as f64 / n as f64 - 1.0)).tan();
    // Each face: fixed axis, fixed side, and the two lattice axes (u, v) with u × v pointing outward.
    let faces: [(usize, i64, usize, usize); 6] =
        [(0, n_i, 1, 2), (0, 0, 2, 1), (1, n_i, 2, 0), (1, 0, 0, 2), (2, n_i, 0, 1), (2, 0, 1, 0)];
    for (axis, side, ua, va) in faces {
        let mut vertex = |a: i64, b: i64| {
            let mut key = [0i64; 3];
            key[axis] = side;
            key[ua] = a;
            key[va] = b;
            *index.entry(key).or_insert_with(|| {
                points.push(DVec3::new(warp(key[0]), warp(key[1]), warp(key[2])).normalize());
                (points.len() - 1) as i32
            })
        };
        for b in 0..n_i {
            for a in 0..n_i {
                let quad = [vertex(a, b), vertex(a + 1, b), vertex(a + 1, b + 1), vertex(a, b + 1)];
                t.indices.extend_from_slice(&quad);
                t.counts.push(4);
            }
        }
    }
    // Orient outward: flip any face whose normal points towards the centre.
    for f in 0..t.counts.len() {
        let q = &mut t.indices[4 * f..4 * f + 4];
        let p: Vec<DVec3> = q.iter().map(|&v| points[v as usize]).collect();
        let normal = (p[1] - p[0]).cross(p[3] - p[0]);
        if normal.dot(p[0] + p[2]) < 0.0 {
            q.reverse();
        }
    }
    (t, points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_is_closed_outward_with_volume_one_and_faces_by_axis() {
        let m = unit_cube();
        let t = m.topology();
        assert!(t.is_consistently_wound());
        assert_eq!((t.boundary_edge_count(), t.edges().len(), m.euler_characteristic()), (0, 12, 2));
        assert_eq!(m.signed_volume(), 1.0);
        for (f, face) in t.faces().enumerate() {
            let (axis, side) = (f / 2, (f % 2) as f64);
            assert!(face.iter().all(|&v| m.points[v as usize][axis] == side), "face {f}");
        }
    }

    #[test]
    fn cube_sphere_is_closed_outward_and_near_the_ball_volume() {
        let (t, p) = cube_sphere(6);
        assert_eq!(p.len(), 6 * 36 + 2);
        assert_eq!(t.face_count(), 6 * 36);
        assert!(t.is_consistently_wound());
        assert_eq!((t.boundary_edge_count(), t.euler_characteristic(p.len())), (0, 2));
        assert!(p.iter().all(|q| (q.length() - 1.0).abs() < 1e-15));
        let v = Mesh::new(t, p).signed_volume();
        assert!(v > 0.9 * 4.0 / 3.0 * std::f64::consts::PI && v < 4.0 / 3.0 * std::f64::consts::PI, "{v}");
    }
}
