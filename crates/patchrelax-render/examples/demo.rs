//! Writes a demo comparison panel to the PNG path given as the first argument:
//! a cube, a wavy quad grid coloured by edge-length log ratio against its flat rest
//! shape (with legend), and the same grid Gouraud-shaded.

use patchrelax_render::{Camera, MeshRef, RenderOptions, Shading, edge_length_log_ratio, panel, render, write_png};

fn grid(n: usize, wave: f64) -> (Vec<[f64; 3]>, Vec<i32>, Vec<i32>) {
    let mut points = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            let y = wave * (u * 6.0).sin() * (v * 4.0).cos();
            points.push([u * (1.0 + 1.2 * wave * (v - 0.5)), y, v]);
        }
    }
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = (j * (n + 1) + i) as i32;
            let s = (n + 1) as i32;
            indices.extend_from_slice(&[a, a + s, a + s + 1, a + 1]);
        }
    }
    (points, vec![4; n * n], indices)
}

fn main() -> std::io::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "demo.png".to_string());
    let cube_points: Vec<[f64; 3]> =
        (0..8).map(|i| [f64::from(i & 1), f64::from((i >> 1) & 1), f64::from((i >> 2) & 1)]).collect();
    let cube_indices = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5];
    let cube = MeshRef { points: &cube_points, face_vertex_counts: &[4; 6], face_vertex_indices: &cube_indices };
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
