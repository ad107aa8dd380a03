//! Side-by-side comparison of several meshes (before | after | other): every tile is drawn
//! through one camera and one colour range, captioned with its label, and one colour-bar
//! legend spans the whole panel below the tiles, so equal colours mean equal values and
//! equal sizes mean equal sizes across the tiles.

use crate::camera::Camera;
use crate::colormap::resolve_range;
use crate::image::Image;
use crate::legend;
use crate::mesh::MeshRef;
use crate::panel::panel;
use crate::render::{MAX_DIMENSION, RenderOptions, render};

/// One tile: a caption, a mesh and optionally one value per face for the colour map.
#[derive(Clone, Copy, Debug)]
pub struct Tile<'a> {
    pub label: &'a str,
    pub mesh: MeshRef<'a>,
    pub face_scalar: Option<&'a [f64]>,
}

/// The colour range [`side_by_side`] uses for `tiles`: `opts.scalar_range` when it is a
/// valid range, else symmetric around 0 over the values of every tile together.
pub fn tiles_range(tiles: &[Tile], opts: &RenderOptions) -> (f64, f64) {
    let all: Vec<f64> = tiles.iter().filter_map(|t| t.face_scalar).flatten().copied().collect();
    resolve_range(Some(&all), opts.scalar_range)
}

/// Pixel size of a [`side_by_side`] panel of `count` tiles of `width`×`height` (each
/// clamped to [`MAX_DIMENSION`]), `columns` per row (0 = one row), with or without the
/// legend strip: every row is a caption band plus the tiles, the strip goes below.
pub fn layout_size(count: usize, columns: usize, width: u32, height: u32, legend: bool) -> (u32, u32) {
    if count == 0 {
        return (0, 0);
    }
    let (width, height) = (width.min(MAX_DIMENSION), height.min(MAX_DIMENSION));
    let columns = if columns == 0 { count } else { columns.min(count) };
    let rows = count.div_ceil(columns) as u32;
    let caption = panel(&[(String::new(), Image::new(width, 0, [0; 3]))], 1).height;
    let strip = if legend { legend_height(width, height) } else { 0 };
    (width.saturating_mul(columns as u32), rows.saturating_mul(height.saturating_add(caption)).saturating_add(strip))
}

fn legend_height(width: u32, height: u32) -> u32 {
    legend::strip_height_at(legend::font_scale(width, height))
}

/// Draws every tile `opts.width`×`opts.height` through `camera`, lays them out with
/// their labels above (`columns` per row, 0 = one row), colours faces through one range
/// ([`tiles_range`]) and, when `opts.legend` is set and some tile has values, adds one
/// legend strip under the panel. `opts.face_scalar` is ignored (each tile brings its own).
pub fn side_by_side(tiles: &[Tile], camera: &Camera, columns: usize, opts: &RenderOptions) -> Image {
    let range = tiles_range(tiles, opts);
    let rendered: Vec<(String, Image)> = tiles
        .iter()
        .map(|t| {
            let o =
                RenderOptions { face_scalar: t.face_scalar, scalar_range: Some(range), legend: None, ..opts.clone() };
            (t.label.to_owned(), render(&t.mesh, camera, &o))
        })
        .collect();
    let grid = panel(&rendered, columns);
    let title = opts.legend.as_deref().filter(|_| tiles.iter().any(|t| t.face_scalar.is_some()));
    let Some(title) = title else {
        return grid;
    };
    let (w, h) = (opts.width.min(MAX_DIMENSION), opts.height.min(MAX_DIMENSION));
    let strip = legend_height(w, h);
    let mut out = Image::new(grid.width, grid.height.saturating_add(strip), opts.background);
    out.blit(&grid, 0, 0);
    legend::draw_at(&mut out, grid.height, title, range, opts.background, legend::font_scale(w, h));
    out
}
