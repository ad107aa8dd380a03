//! Side-by-side panels of one scenario — input | Laplacian | Delta Mush | patchrelax — rendered with one shared
//! camera, faces coloured by the log2 ratio of their edge lengths to the rest (shared colour range and legend),
//! each tile captioned with its edge error and inversions; and atomic PNG output of every scenario's panel.

use crate::compare::{ComparisonTable, DELTA_MUSH, INPUT, LAPLACIAN, METHOD, MethodResult, compare};
use crate::scenario::{Scenario, Size};
use patchrelax_render::{Camera, Image, MeshRef, RenderOptions, edge_length_log_ratio, panel, render, write_png};
use std::io;
use std::path::{Path, PathBuf};

/// Panel size in pixels.
pub const PANEL_WIDTH: u32 = 1200;
pub const PANEL_HEIGHT: u32 = 320;
/// The tiles of a panel, left to right.
pub const TILES: [&str; 4] = [INPUT, LAPLACIAN, DELTA_MUSH, METHOD];
/// Colour range bounds (log2 ratio): the range is the 95th percentile of |ratio| over the tiles, clamped to these.
const RANGE_MIN: f64 = 0.15;
const RANGE_MAX: f64 = 1.5;
const BACKGROUND: [u8; 3] = [245, 245, 245];

fn caption(scenario: &Scenario, row: &MethodResult) -> String {
    let label = if row.method == INPUT { format!("{} input", scenario.name) } else { row.method.clone() };
    let volume = row.volume_change.map_or(String::new(), |v| format!("  vol {:+.1}%", 100.0 * v));
    format!("{label}: err {:.3}  inv {}{volume}", row.edge_error, row.inverted_faces)
}

/// The panel of `scenario` from its comparison `results` (rows missing from `results` are left out).
pub fn comparison_panel(scenario: &Scenario, results: &ComparisonTable) -> Image {
    let rows: Vec<&MethodResult> = TILES.iter().filter_map(|m| results.row(m)).collect();
    let points: Vec<Vec<[f64; 3]>> = rows.iter().map(|r| r.points.iter().map(|p| p.to_array()).collect()).collect();
    let rest: Vec<[f64; 3]> = scenario.rest.iter().map(|p| p.to_array()).collect();
    let meshes: Vec<MeshRef> = points
        .iter()
        .map(|p| MeshRef { points: p, face_vertex_counts: &scenario.counts, face_vertex_indices: &scenario.indices })
        .collect();
    let camera = Camera::frame_meshes_with(&meshes, scenario.view, scenario.up_axis);
    let scalars: Vec<Vec<f64>> = meshes.iter().map(|m| edge_length_log_ratio(m, &rest)).collect();
    let mut magnitudes: Vec<f64> = scalars.iter().flatten().filter(|v| v.is_finite()).map(|v| v.abs()).collect();
    magnitudes.sort_by(f64::total_cmp);
    let p95 = magnitudes.get(magnitudes.len() * 95 / 100).copied().unwrap_or(RANGE_MIN);
    let range = p95.clamp(RANGE_MIN, RANGE_MAX);
    let tile_w = PANEL_WIDTH / TILES.len() as u32;
    let caption_h = panel(&[(String::new(), Image::new(tile_w, 1, BACKGROUND))], 1).height - 1;
    let tile_h = PANEL_HEIGHT - caption_h;
    let tiles: Vec<(String, Image)> = rows
        .iter()
        .zip(&meshes)
        .zip(&scalars)
        .map(|((row, mesh), scalar)| {
            let options = RenderOptions {
                width: tile_w,
                height: tile_h,
                background: BACKGROUND,
                face_scalar: Some(scalar),
                scalar_range: Some((-range, range)),
                legend: Some("log2 edge length / rest".to_string()),
                supersample: 2,
                ..RenderOptions::default()
            };
            (caption(scenario, row), render(mesh, &camera, &options))
        })
        .collect();
    panel(&tiles, 0)
}

/// Write the panel of `scenario` to `dir/<name>.png` (atomically) and return the path.
pub fn write_panel(dir: &Path, scenario: &Scenario, results: &ComparisonTable) -> io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{}.png", scenario.name));
    write_png(&path, &comparison_panel(scenario, results))?;
    Ok(path)
}

/// Generate every scenario at `size`, compare, and write one PNG panel per scenario into `dir`.
pub fn write_panels(dir: &Path, size: Size) -> io::Result<Vec<PathBuf>> {
    crate::all_scenarios(size).iter().map(|s| write_panel(dir, s, &compare(s))).collect()
}
