//! Small test meshes shared by the baseline and metric tests: grids (regular, graded, triangulated), a regular
//! triangle grid, a UV sphere and a unit cube. All faces wind counter-clockwise seen from +z / from outside.

use crate::stencil::Stencils;
use glam::DVec3;

/// `cols × rows` vertex grid of quads, vertex `r * cols + c` at `at(c, r)`.
pub fn grid(cols: usize, rows: usize, at: impl Fn(usize, usize) -> DVec3) -> (Stencils, Vec<DVec3>) {
    let mut indices = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            let v = (r * cols + c) as i32;
            let w = cols as i32;
            indices.extend_from_slice(&[v, v + 1, v + 1 + w, v + w]);
        }
    }
    let counts = vec![4; indices.len() / 4];
    let points: Vec<DVec3> = (0..rows * cols).map(|v| at(v % cols, v / cols)).collect();
    (Stencils::from_polygons(&counts, &indices, points.len()).unwrap(), points)
}

/// Coordinate `k` of a graded spacing: steps growing by a factor 1.5.
pub fn graded(k: usize) -> f64 {
    (0..k).map(|s| 1.5f64.powi(s as i32)).sum()
}

/// Planar grid with graded spacing in x and y.
pub fn graded_grid(cols: usize, rows: usize) -> (Stencils, Vec<DVec3>) {
    grid(cols, rows, |c, r| DVec3::new(graded(c), graded(r), 0.0))
}

/// Grid of quads each split into two triangles along the same diagonal, vertex `r * cols + c` at `at(c, r)`.
pub fn triangulated_grid(cols: usize, rows: usize, at: impl Fn(usize, usize) -> DVec3) -> (Stencils, Vec<DVec3>) {
    let mut indices = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            let v = (r * cols + c) as i32;
            let w = cols as i32;
            indices.extend_from_slice(&[v, v + 1, v + 1 + w, v, v + 1 + w, v + w]);
        }
    }
    let counts = vec![3; indices.len() / 3];
    let points: Vec<DVec3> = (0..rows * cols).map(|v| at(v % cols, v / cols)).collect();
    (Stencils::from_polygons(&counts, &indices, points.len()).unwrap(), points)
}

/// Regular grid of equilateral triangles (rows sheared by half a step: every interior vertex has valence 6).
pub fn triangle_grid(cols: usize, rows: usize) -> (Stencils, Vec<DVec3>) {
    let h = 3f64.sqrt() / 2.0;
    triangulated_grid(cols, rows, |c, r| DVec3::new(c as f64 - 0.5 * r as f64, r as f64 * h, 0.0))
}

/// UV sphere of radius 1: `rings` latitude bands (poles included as single vertices, triangle caps), `segments`
/// longitudes. Closed, outward winding.
pub fn uv_sphere(rings: usize, segments: usize) -> (Stencils, Vec<DVec3>) {
    let mut points = vec![DVec3::Z];
    for k in 1..rings {
        let theta = std::f64::consts::PI * k as f64 / rings as f64;
        for s in 0..segments {
            let phi = std::f64::consts::TAU * s as f64 / segments as f64;
            points.push(DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    points.push(-DVec3::Z);
    let south = (points.len() - 1) as i32;
    let v = |k: usize, s: usize| (1 + (k - 1) * segments + s % segments) as i32;
    let (mut counts, mut indices) = (Vec::new(), Vec::new());
    for s in 0..segments {
        counts.push(3);
        indices.extend_from_slice(&[0, v(1, s), v(1, s + 1)]);
        for k in 1..rings - 1 {
            counts.push(4);
            indices.extend_from_slice(&[v(k, s), v(k + 1, s), v(k + 1, s + 1), v(k, s + 1)]);
        }
        counts.push(3);
        indices.extend_from_slice(&[south, v(rings - 1, s + 1), v(rings - 1, s)]);
    }
    (Stencils::from_polygons(&counts, &indices, points.len()).unwrap(), points)
}

/// Unit cube `[0, 1]³`, six outward quads.
pub fn unit_cube() -> (Stencils, Vec<DVec3>) {
    let points: Vec<DVec3> =
        (0..8).map(|v| DVec3::new((v & 1) as f64, ((v >> 1) & 1) as f64, ((v >> 2) & 1) as f64)).collect();
    let indices = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5];
    (Stencils::from_polygons(&[4; 6], &indices, 8).unwrap(), points)
}
