//! Quad grids: the `cols × rows` vertex lattice (vertex `r * cols + c`) open, closed into a ring around its
//! columns, or closed both ways (a torus); its points from a function of `(c, r)` or from column and row
//! coordinates; and graded coordinates (steps growing by a constant ratio).

use crate::mesh::{Mesh, Topology};
use glam::DVec3;

/// Which lattice directions close up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// An open sheet: `(cols − 1) × (rows − 1)` quads.
    Open,
    /// Column `cols − 1` joins column 0 (a ring or open tube): `cols × (rows − 1)` quads.
    Columns,
    /// Columns and rows both close (a torus): `cols × rows` quads.
    Both,
}

/// Quads of the `cols × rows` vertex lattice, vertex `r * cols + c`, row after row: quad `(c, r)` is
/// `(c, r) (c+1, r) (c+1, r+1) (c, r+1)`, counter-clockwise seen from +z when `c` grows along +x and `r` along +y
/// ([`Topology::flipped`] gives the other winding, same first corners). Indices wrap where `wrap` says.
pub fn quad_grid(cols: usize, rows: usize, wrap: Wrap) -> Topology {
    let (quad_cols, quad_rows) = match wrap {
        Wrap::Open => (cols - 1, rows - 1),
        Wrap::Columns => (cols, rows - 1),
        Wrap::Both => (cols, rows),
    };
    let v = |c: usize, r: usize| ((r % rows) * cols + c % cols) as i32;
    let mut t =
        Topology { counts: vec![4; quad_cols * quad_rows], indices: Vec::with_capacity(4 * quad_cols * quad_rows) };
    for r in 0..quad_rows {
        for c in 0..quad_cols {
            t.indices.extend_from_slice(&[v(c, r), v(c + 1, r), v(c + 1, r + 1), v(c, r + 1)]);
        }
    }
    t
}

/// The lattice's points, vertex `r * cols + c` at `at(c, r)`; called in vertex order, so `at` may draw from a
/// random number generator.
pub fn grid_points(cols: usize, rows: usize, mut at: impl FnMut(usize, usize) -> DVec3) -> Vec<DVec3> {
    let mut points = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        for c in 0..cols {
            points.push(at(c, r));
        }
    }
    points
}

/// An open `cols × rows` quad grid ([`quad_grid`] with [`Wrap::Open`]) with vertex `r * cols + c` at `at(c, r)`.
pub fn grid(cols: usize, rows: usize, at: impl FnMut(usize, usize) -> DVec3) -> Mesh {
    Mesh::new(quad_grid(cols, rows, Wrap::Open), grid_points(cols, rows, at))
}

/// An open quad grid over column positions `xs` and row positions `ys`, vertex `r * xs.len() + c` at
/// `(xs[c], ys[r], z(xs[c], ys[r]))`.
pub fn tensor_grid(xs: &[f64], ys: &[f64], z: impl Fn(f64, f64) -> f64) -> Mesh {
    grid(xs.len(), ys.len(), |c, r| DVec3::new(xs[c], ys[r], z(xs[c], ys[r])))
}

/// `n` coordinates from 0 with steps 1, `ratio`, `ratio²`, … (accumulated in that order).
pub fn graded(n: usize, ratio: f64) -> Vec<f64> {
    let mut out = vec![0.0];
    let mut step = 1.0;
    for _ in 1..n {
        let last = *out.last().unwrap();
        out.push(last + step);
        step *= ratio;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_grid_is_a_disc_wound_counter_clockwise_from_plus_z() {
        let m = grid(5, 4, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        assert_eq!((m.points.len(), m.counts.len()), (20, 12));
        assert_eq!(&m.indices[..4], &[0, 1, 6, 5]);
        let t = m.topology();
        assert!(t.is_consistently_wound());
        assert_eq!(m.euler_characteristic(), 1);
        assert_eq!(t.boundary_edge_count(), 2 * (4 + 3));
        // Every face's Newell normal points along +z, and the flipped grid's along −z.
        for (topology, sign) in [(t.clone(), 1.0), (t.flipped(), -1.0)] {
            for f in topology.faces() {
                let p: Vec<DVec3> = f.iter().map(|&v| m.points[v as usize]).collect();
                let n = (0..4).fold(DVec3::ZERO, |n, k| n + p[k].cross(p[(k + 1) % 4]));
                assert_eq!(n, DVec3::new(0.0, 0.0, 2.0 * sign));
            }
        }
    }

    #[test]
    fn ring_is_an_open_tube_and_both_ways_a_closed_torus() {
        let ring = quad_grid(6, 3, Wrap::Columns);
        assert_eq!(ring.face_count(), 12);
        assert!(ring.is_consistently_wound());
        assert_eq!(ring.euler_characteristic(18), 0);
        assert_eq!(ring.boundary_edge_count(), 12, "two rims of 6 edges");
        let torus = quad_grid(6, 3, Wrap::Both);
        assert_eq!(torus.face_count(), 18);
        assert!(torus.is_consistently_wound());
        assert_eq!((torus.euler_characteristic(18), torus.boundary_edge_count()), (0, 0));
        assert!(torus.indices.iter().all(|&v| (0..18).contains(&v)));
    }

    #[test]
    fn tensor_grid_takes_its_columns_and_rows() {
        let m = tensor_grid(&[0.0, 1.0, 3.0], &[0.0, 2.0], |x, y| x * y);
        assert_eq!(m.points[4], DVec3::new(1.0, 2.0, 2.0));
        assert_eq!(m.points[2], DVec3::new(3.0, 0.0, 0.0));
        assert_eq!(m.counts.len(), 2);
    }

    #[test]
    fn graded_steps_grow_by_the_ratio() {
        assert_eq!(graded(5, 1.5), vec![0.0, 1.0, 2.5, 4.75, 8.125]);
        assert_eq!(graded(1, 2.0), vec![0.0]);
    }
}
