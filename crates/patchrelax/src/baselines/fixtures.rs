//! Small test meshes shared by the baseline and metric tests, as stencils and points: grids (regular, graded,
//! triangulated), a regular triangle grid, a UV sphere and a unit cube, made by `patchrelax-meshgen`. All faces wind
//! counter-clockwise seen from +z / from outside.

use crate::stencil::Stencils;
use glam::DVec3;
use patchrelax_meshgen::Mesh;

fn stencils(mesh: Mesh) -> (Stencils, Vec<DVec3>) {
    (Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap(), mesh.points)
}

/// `cols × rows` vertex grid of quads, vertex `r * cols + c` at `at(c, r)`.
pub fn grid(cols: usize, rows: usize, at: impl Fn(usize, usize) -> DVec3) -> (Stencils, Vec<DVec3>) {
    stencils(patchrelax_meshgen::grid(cols, rows, at))
}

/// Coordinate `k` of a graded spacing: steps growing by a factor 1.5.
pub fn graded(k: usize) -> f64 {
    patchrelax_meshgen::graded(k + 1, 1.5)[k]
}

/// Planar grid with graded spacing in x and y.
pub fn graded_grid(cols: usize, rows: usize) -> (Stencils, Vec<DVec3>) {
    grid(cols, rows, |c, r| DVec3::new(graded(c), graded(r), 0.0))
}

/// Grid of quads each split into two triangles along the same diagonal, vertex `r * cols + c` at `at(c, r)`.
pub fn triangulated_grid(cols: usize, rows: usize, at: impl Fn(usize, usize) -> DVec3) -> (Stencils, Vec<DVec3>) {
    let quads = patchrelax_meshgen::grid(cols, rows, at);
    stencils(Mesh::new(quads.topology().triangulated(), quads.points))
}

/// Regular grid of equilateral triangles (rows sheared by half a step: every interior vertex has valence 6).
pub fn triangle_grid(cols: usize, rows: usize) -> (Stencils, Vec<DVec3>) {
    let h = 3f64.sqrt() / 2.0;
    triangulated_grid(cols, rows, |c, r| DVec3::new(c as f64 - 0.5 * r as f64, r as f64 * h, 0.0))
}

/// UV sphere of radius 1 about y: `rings` latitude bands (poles included as single vertices, triangle caps),
/// `segments` longitudes. Closed, outward winding.
pub fn uv_sphere(rings: usize, segments: usize) -> (Stencils, Vec<DVec3>) {
    stencils(patchrelax_meshgen::uv_sphere(rings, segments))
}

/// Unit cube `[0, 1]³`, six outward quads.
pub fn unit_cube() -> (Stencils, Vec<DVec3>) {
    stencils(patchrelax_meshgen::unit_cube())
}
