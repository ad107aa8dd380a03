//! Quad-mesh builders shared by the scenario generators: a (optionally column-wrapped) vertex grid, an annulus, an
//! open tube and a cube-sphere, all in USD layout (`faceVertexCounts`, `faceVertexIndices`).

use glam::DVec3;
use std::collections::HashMap;

/// Polygon topology in USD layout.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Topology {
    /// Corners per face.
    pub counts: Vec<i32>,
    /// Corner vertex indices, face after face.
    pub indices: Vec<i32>,
}

/// `cols × rows` vertex grid (vertex `r * cols + c`) of quads `(c, r) (c+1, r) (c+1, r+1) (c, r+1)`, counter-clockwise
/// when `c` grows along +x and `r` along +y. With `wrap`, column `cols − 1` connects back to column 0 (a ring).
pub fn grid_topology(cols: usize, rows: usize, wrap: bool) -> Topology {
    let mut t = Topology::default();
    let quad_cols = if wrap { cols } else { cols - 1 };
    for r in 0..rows - 1 {
        for c in 0..quad_cols {
            let c1 = (c + 1) % cols;
            let v = |c: usize, r: usize| (r * cols + c) as i32;
            t.indices.extend_from_slice(&[v(c, r), v(c1, r), v(c1, r + 1), v(c, r + 1)]);
            t.counts.push(4);
        }
    }
    t
}

/// A closed cube-sphere of radius 1: each cube face split into `n × n` quads, the lattice mapped with the
/// equal-angle (tangent) warp and normalised onto the sphere; faces wind outward.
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

/// Mean edge length of a point set on a topology: the core's definition, each undirected edge counted once
/// ([`patchrelax::Stencils::mean_edge_length`]); 0 for a topology the core rejects.
pub fn mean_edge_length(t: &Topology, points: &[DVec3]) -> f64 {
    patchrelax::Stencils::from_polygons(&t.counts, &t.indices, points.len()).map_or(0.0, |s| s.mean_edge_length(points))
}

#[cfg(test)]
mod tests {
    use super::*;
    use patchrelax::Stencils;
    use patchrelax::metrics::{is_closed, signed_volume};

    #[test]
    fn cube_sphere_is_closed_outward_and_near_the_ball_volume() {
        let (t, p) = cube_sphere(6);
        assert_eq!(p.len(), 6 * 36 + 2);
        let s = Stencils::from_polygons(&t.counts, &t.indices, p.len()).unwrap();
        assert!(is_closed(&s));
        let v = signed_volume(&s, &p).unwrap();
        assert!(v > 0.9 * 4.0 / 3.0 * std::f64::consts::PI && v < 4.0 / 3.0 * std::f64::consts::PI, "{v}");
    }

    #[test]
    fn wrapped_grid_has_a_quad_per_column() {
        let t = grid_topology(5, 3, true);
        assert_eq!(t.counts.len(), 10);
        assert_eq!(grid_topology(5, 3, false).counts.len(), 8);
    }
}
