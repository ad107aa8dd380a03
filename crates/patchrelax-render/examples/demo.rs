//! Writes a demo comparison panel to the PNG path given as the first argument:
//! a cube, a wavy quad grid coloured by edge-length log ratio against its flat rest
//! shape (with legend), and the same grid Gouraud-shaded.

use glam::DVec3;
use patchrelax_meshgen::{Wrap, grid_points, quad_grid, to_f64};
use patchrelax_render::{Camera, MeshRef, RenderOptions, Shading, edge_length_log_ratio, panel, render, write_png};

/// `n × n` quads over the unit square in the xz plane (facing +y), waved along y by `wave`.
fn grid(n: usize, wave: f64) -> (Vec<[f64; 3]>, Vec<i32>, Vec<i32>) {
    let points = grid_points(n + 1, n + 1, |i, j| {
        let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
        let y = wave * (u * 6.0).sin() * (v * 4.0).cos();
        DVec3::new(u * (1.0 + 1.2 * wave * (v - 0.5)), y, v)
    });
    let (counts, indices) = quad_grid(n + 1, n + 1, Wrap::Open).flipped().into_parts();
    (to_f64(&points), counts, indices)
}

fn main() -> std::io::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "demo.png".to_string());
    let unit_cube = patchrelax_meshgen::unit_cube();
    let cube_points = unit_cube.points_f64();
    let cube = MeshRef {
        points: &cube_points,
        face_vertex_counts: &unit_cube.counts,
        face_vertex_indices: &unit_cube.indices,
    };
    let (rest, counts, indices) = grid(16, 0.0);
    let (pose, _, _) = grid(16, 0.15);
    let wavy = MeshRef { points: &pose, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let ratio = edge_length_log_ratio(&wavy, &rest);
    let base = RenderOptions { width: 800, height: 600, ..Default::default() };
    let grid_camera = Camera::frame_meshes(&[wavy]);
    let tiles = vec![
        ("cube".to_string(), render(&cube, &Camera::frame_meshes(&[cube]), &base)),
        (
            "log2 edge ratio".to_string(),
            render(
                &wavy,
                &grid_camera,
                &RenderOptions {
                    face_scalar: Some(&ratio),
                    legend: Some("log2(len / rest)".to_string()),
                    ..base.clone()
                },
            ),
        ),
        (
            "Gouraud".to_string(),
            render(&wavy, &grid_camera, &RenderOptions { shading: Shading::Gouraud, ..base.clone() }),
        ),
    ];
    write_png(std::path::Path::new(&path), &panel(&tiles, 3))
}
