//! Palette PNGs for documentation panels: an image is reduced to at most 256 colours by
//! median cut (exactly when it has no more), and written as an 8-bit indexed PNG, which
//! is several times smaller than RGBA for flat-shaded renders. Deterministic: the same
//! image always gives the same palette and bytes.

use crate::image::Image;
use std::collections::HashMap;
use std::io;
use std::path::Path;

/// Most colours a palette PNG holds.
pub const MAX_PALETTE: usize = 256;

/// A box of distinct colours with their pixel counts.
struct ColourBox {
    colours: Vec<([u8; 3], u32)>,
}

impl ColourBox {
    /// The channel with the widest spread and that spread.
    fn widest(&self) -> (usize, u8) {
        (0..3)
            .map(|c| {
                let (lo, hi) =
                    self.colours.iter().fold((255u8, 0u8), |(lo, hi), (rgb, _)| (lo.min(rgb[c]), hi.max(rgb[c])));
                (c, hi.saturating_sub(lo))
            })
            .max_by_key(|&(c, spread)| (spread, std::cmp::Reverse(c)))
            .unwrap_or((0, 0))
    }

    fn population(&self) -> u64 {
        self.colours.iter().map(|(_, n)| u64::from(*n)).sum()
    }

    /// The pixel-weighted mean colour.
    fn mean(&self) -> [u8; 3] {
        let total = self.population().max(1) as f64;
        std::array::from_fn(|c| {
            let sum: f64 = self.colours.iter().map(|(rgb, n)| f64::from(rgb[c]) * f64::from(*n)).sum();
            (sum / total).round().clamp(0.0, 255.0) as u8
        })
    }
}

/// At most [`MAX_PALETTE`] colours for `image` and, per pixel, its palette index. Exact
/// (every pixel keeps its colour) when the image has at most that many colours.
pub fn quantize(image: &Image) -> (Vec<[u8; 3]>, Vec<u8>) {
    let pixels: Vec<[u8; 3]> = image.rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
    let mut counts: HashMap<[u8; 3], u32> = HashMap::new();
    for p in &pixels {
        *counts.entry(*p).or_insert(0) += 1;
    }
    let mut colours: Vec<([u8; 3], u32)> = counts.into_iter().collect();
    colours.sort_unstable();
    let palette: Vec<[u8; 3]> = if colours.len() <= MAX_PALETTE {
        colours.iter().map(|(rgb, _)| *rgb).collect()
    } else {
        median_cut(colours.clone())
    };
    let lookup: HashMap<[u8; 3], u8> = colours.iter().map(|(rgb, _)| (*rgb, nearest(&palette, *rgb))).collect();
    let indices = pixels.iter().map(|p| lookup[p]).collect();
    (palette, indices)
}

/// Split the box with the most pixels times spread at its pixel median along its widest channel, until there are
/// [`MAX_PALETTE`] boxes or none can be split; each box's mean is a palette colour.
fn median_cut(colours: Vec<([u8; 3], u32)>) -> Vec<[u8; 3]> {
    let mut boxes = vec![ColourBox { colours }];
    while boxes.len() < MAX_PALETTE {
        let pick = boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.colours.len() > 1 && b.widest().1 > 0)
            .max_by_key(|(i, b)| (b.population() * u64::from(b.widest().1), std::cmp::Reverse(*i)))
            .map(|(i, _)| i);
        let Some(i) = pick else { break };
        let mut b = boxes.swap_remove(i);
        let (channel, _) = b.widest();
        b.colours.sort_unstable_by_key(|(rgb, _)| (rgb[channel], *rgb));
        let half = b.population() / 2;
        let mut running = 0u64;
        let mut cut = b.colours.len() - 1;
        for (k, (_, n)) in b.colours.iter().enumerate() {
            running += u64::from(*n);
            if running >= half {
                cut = (k + 1).clamp(1, b.colours.len() - 1);
                break;
            }
        }
        let upper = b.colours.split_off(cut);
        boxes.push(b);
        boxes.push(ColourBox { colours: upper });
    }
    let mut palette: Vec<[u8; 3]> = boxes.iter().map(ColourBox::mean).collect();
    palette.sort_unstable();
    palette.dedup();
    palette
}

fn nearest(palette: &[[u8; 3]], rgb: [u8; 3]) -> u8 {
    let d = |p: &[u8; 3]| (0..3).map(|c| (i32::from(p[c]) - i32::from(rgb[c])).pow(2)).sum::<i32>();
    palette.iter().enumerate().min_by_key(|(i, p)| (d(p), *i)).map_or(0, |(i, _)| i as u8)
}

/// Encodes `image` as an 8-bit indexed PNG through [`quantize`] (alpha is dropped: renders
/// are opaque). A buffer shorter or longer than `width * height * 4` is padded with black or
/// cut; an image with a zero dimension is encoded as one black pixel.
pub fn encode_png_indexed(image: &Image) -> Vec<u8> {
    let (width, height, palette, indices) = if image.width == 0 || image.height == 0 {
        (1, 1, vec![[0u8; 3]], vec![0u8])
    } else {
        let mut full = image.clone();
        full.rgba.resize(image.width as usize * image.height as usize * 4, 0);
        let (palette, indices) = quantize(&full);
        (image.width, image.height, palette, indices)
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Indexed);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_palette(palette.concat());
    encoder.set_compression(png::Compression::High);
    let written =
        encoder.write_header().and_then(|mut writer| writer.write_image_data(&indices).and_then(|()| writer.finish()));
    match written {
        Ok(()) => out,
        Err(_) => Vec::new(),
    }
}

/// [`crate::write_png`] with [`encode_png_indexed`]: temporary file, then rename.
pub fn write_png_indexed(path: &Path, image: &Image) -> io::Result<()> {
    crate::png_out::write_bytes(path, &encode_png_indexed(image))
}
