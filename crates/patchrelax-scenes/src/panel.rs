//! Side-by-side panels of one scenario — input | Laplacian | Delta Mush | Corrective Smooth (length-weighted) |
//! patchrelax — drawn with `patchrelax-render`'s side-by-side layout: an overview row through one camera that frames
//! every tile's mesh, and a close-up row through one camera focused on the scenario's region of interest (the elbow,
//! the worst clump, the dense border; [`crate::focus`]). Faces are coloured by the log2 ratio of their edge lengths
//! to the rest with one colour range for all ten tiles and one legend; overview captions give each method's edge
//! error and inversions. Atomic PNG output of every scenario's panel.

use crate::compare::{CORRECTIVE_SMOOTH, ComparisonTable, DELTA_MUSH, INPUT, LAPLACIAN, METHOD, MethodResult, compare};
use crate::focus::focus;
use crate::scenario::{Scenario, Size};
use patchrelax_render::{
    Camera, Image, MeshRef, RenderOptions, Tile, edge_length_log_ratio, layout_size, shared_range, side_by_side, stack,
    write_png_indexed,
};
use std::io;
use std::path::{Path, PathBuf};

/// The tiles of a panel row, left to right.
pub const TILES: [&str; 5] = [INPUT, LAPLACIAN, DELTA_MUSH, CORRECTIVE_SMOOTH, METHOD];
/// Size of one tile in pixels.
pub const TILE_WIDTH: u32 = 260;
pub const TILE_HEIGHT: u32 = 195;
/// Panel size in pixels: five tiles wide; an overview and a close-up row, each under a 13-pixel caption band, and
/// one 37-pixel legend strip (the render crate's layout at this tile size; a test holds them equal).
pub const PANEL_WIDTH: u32 = 5 * TILE_WIDTH;
pub const PANEL_HEIGHT: u32 = 2 * (TILE_HEIGHT + 13) + 37;
/// Colour range bounds (log2 ratio): the range is the 95th percentile of |ratio| over the tiles, clamped to these.
const RANGE_MIN: f64 = 0.15;
const RANGE_MAX: f64 = 1.5;
const BACKGROUND: [u8; 3] = [245, 245, 245];

/// A row label short enough for a 260-pixel caption.
fn short(method: &str) -> &str {
    if method == CORRECTIVE_SMOOTH { "corr. smooth lw" } else { method }
}

fn caption(row: &MethodResult) -> String {
    let volume = row.volume_change.map_or(String::new(), |v| format!(" vol {:+.1}%", 100.0 * v));
    format!("{}: err {:.3} inv {}{volume}", short(&row.method), row.edge_error, row.inverted_faces)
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
    let scalars: Vec<Vec<f64>> = meshes.iter().map(|m| edge_length_log_ratio(m, &rest)).collect();
    let sets: Vec<&[f64]> = scalars.iter().map(Vec::as_slice).collect();
    let range = shared_range(&sets, 0.95, RANGE_MIN, RANGE_MAX);
    let options = RenderOptions {
        width: TILE_WIDTH,
        height: TILE_HEIGHT,
        background: BACKGROUND,
        scalar_range: Some(range),
        legend: Some("log2 edge length / rest".to_string()),
        supersample: 2,
        ..RenderOptions::default()
    };
    let captions: Vec<String> = rows.iter().map(|r| caption(r)).collect();
    let tiles: Vec<Tile> = (0..rows.len())
        .map(|i| Tile { label: &captions[i], mesh: meshes[i], face_scalar: Some(&scalars[i]) })
        .collect();
    let overview = Camera::frame_meshes_with(&meshes, scenario.view, scenario.up_axis);
    let Some(region) = focus(scenario) else {
        return side_by_side(&tiles, &overview, 0, &options);
    };
    let top = side_by_side(&tiles, &overview, 0, &RenderOptions { legend: None, ..options.clone() });
    let close_captions: Vec<String> = rows.iter().map(|r| format!("{}: {}", region.name, short(&r.method))).collect();
    let close_tiles: Vec<Tile> =
        tiles.iter().zip(&close_captions).map(|(t, label)| Tile { label: label.as_str(), ..*t }).collect();
    let close = Camera::focus(region.center, region.radius, region.view, scenario.up_axis);
    let bottom = side_by_side(&close_tiles, &close, 0, &options);
    stack(&[top, bottom], BACKGROUND)
}

/// The panel size [`comparison_panel`] draws for `tiles` tiles per row, with or without the close-up row.
pub fn panel_size(tiles: usize, close_up: bool) -> (u32, u32) {
    let (w, row) = layout_size(tiles, 0, TILE_WIDTH, TILE_HEIGHT, false);
    let (_, last) = layout_size(tiles, 0, TILE_WIDTH, TILE_HEIGHT, true);
    if close_up { (w, row + last) } else { (w, last) }
}

/// Write the panel of `scenario` to `dir/<name>.png` (atomically; a palette PNG of at most 256 colours, which keeps
/// the docs' panels small) and return the path.
pub fn write_panel(dir: &Path, scenario: &Scenario, results: &ComparisonTable) -> io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{}.png", scenario.name));
    write_png_indexed(&path, &comparison_panel(scenario, results))?;
    Ok(path)
}

/// Generate every scenario at `size`, compare, and write one PNG panel per scenario into `dir`.
pub fn write_panels(dir: &Path, size: Size) -> io::Result<Vec<PathBuf>> {
    crate::all_scenarios(size).iter().map(|s| write_panel(dir, s, &compare(s))).collect()
}
