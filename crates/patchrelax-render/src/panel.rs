//! Side-by-side comparison panels: tiles laid out in a grid, each with a caption above;
//! and panels stacked into one image.

use crate::font::{draw_text, fit_text, text_height, text_width};
use crate::image::{Image, contrast_ink};

/// Background used when the first tile has no pixels.
const FALLBACK_BACKGROUND: [u8; 3] = [235, 235, 235];

/// Lays `tiles` out left to right, top to bottom, `columns` per row (0 means all in one
/// row), each under its caption. Each column is as wide as its widest tile and each row
/// as tall as its tallest tile plus a caption band, so one row of tiles is exactly as
/// wide as the tiles together. The background is the first tile's top-left pixel
/// (the background of a rendered image). No tiles give a 0×0 image.
pub fn panel(tiles: &[(String, Image)], columns: usize) -> Image {
    if tiles.is_empty() {
        return Image::new(0, 0, FALLBACK_BACKGROUND);
    }
    let columns = if columns == 0 { tiles.len() } else { columns.min(tiles.len()) };
    let rows = tiles.len().div_ceil(columns);
    let mut col_w = vec![0u32; columns];
    let mut row_h = vec![0u32; rows];
    for (i, (_, tile)) in tiles.iter().enumerate() {
        col_w[i % columns] = col_w[i % columns].max(tile.width);
        row_h[i / columns] = row_h[i / columns].max(tile.height);
    }
    let narrowest = col_w.iter().copied().min().unwrap_or(0);
    let scale = (narrowest / 200).clamp(1, 3);
    let pad = 3 * scale;
    let caption_h = text_height(scale) + 2 * pad;
    let total_w = col_w.iter().fold(0u32, |s, w| s.saturating_add(*w));
    let total_h = row_h.iter().fold(0u32, |s, h| s.saturating_add(h.saturating_add(caption_h)));

    let background = tiles[0].1.pixel(0, 0).map(|p| [p[0], p[1], p[2]]).unwrap_or(FALLBACK_BACKGROUND);
    let ink = contrast_ink(background);
    let mut out = Image::new(total_w, total_h, background);
    for (i, (caption, tile)) in tiles.iter().enumerate() {
        let (c, r) = (i % columns, i / columns);
        let x = col_w[..c].iter().fold(0u32, |s, w| s.saturating_add(*w));
        let y = row_h[..r].iter().fold(0u32, |s, h| s.saturating_add(h.saturating_add(caption_h)));
        let text = fit_text(caption, scale, col_w[c]);
        let tx = i64::from(x) + (i64::from(col_w[c]) - i64::from(text_width(&text, scale))) / 2;
        draw_text(&mut out, tx, i64::from(y) + i64::from(pad), &text, scale, ink);
        out.blit(tile, x, y.saturating_add(caption_h));
    }
    out
}

/// Stacks `images` top to bottom, left-aligned, on `background`: as wide as the widest and
/// as tall as all together (an overview row above its close-up row).
pub fn stack(images: &[Image], background: [u8; 3]) -> Image {
    let width = images.iter().map(|i| i.width).max().unwrap_or(0);
    let height = images.iter().fold(0u32, |s, i| s.saturating_add(i.height));
    let mut out = Image::new(width, height, background);
    let mut y = 0u32;
    for image in images {
        out.blit(image, 0, y);
        y = y.saturating_add(image.height);
    }
    out
}
