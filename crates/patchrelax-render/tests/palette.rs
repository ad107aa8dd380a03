//! Palette PNGs (the docs' panels): exact for images of at most 256 colours, close for renders with more, and
//! readable by a PNG decoder with the image's size.

use patchrelax_render::{Camera, Image, MAX_PALETTE, MeshRef, RenderOptions, encode_png_indexed, quantize, render};

/// Decode a PNG to RGB (palette expanded).
fn decode_rgb(bytes: &[u8]) -> (u32, u32, Vec<[u8; 3]>) {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes.to_vec()));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    buf.truncate(info.buffer_size());
    let step = info.color_type.samples();
    (info.width, info.height, buf.chunks(step).map(|p| [p[0], p[1], p[2]]).collect())
}

fn rgb(image: &Image) -> Vec<[u8; 3]> {
    image.rgba.chunks(4).map(|p| [p[0], p[1], p[2]]).collect()
}

#[test]
fn few_colours_round_trip_exactly() {
    let mut image = Image::new(40, 30, [10, 20, 30]);
    for k in 0..200i64 {
        image.set_pixel(k % 40, k / 40, [(k * 7 % 256) as u8, (k * 13 % 256) as u8, 99]);
    }
    let (palette, indices) = quantize(&image);
    assert!(palette.len() <= MAX_PALETTE && indices.len() == 1200);
    let (w, h, pixels) = decode_rgb(&encode_png_indexed(&image));
    assert_eq!((w, h), (40, 30));
    assert!(pixels == rgb(&image), "an image of at most 256 colours must survive unchanged");
}

#[test]
fn a_render_with_many_colours_stays_close_and_gets_smaller() {
    // A bumpy, colour-mapped grid: thousands of distinct shaded colours.
    let n: usize = 24;
    let grid = patchrelax_meshgen::grid(n, n, |c, r| {
        let (x, y) = (c as f64 / 4.0, r as f64 / 4.0);
        glam::DVec3::new(x, y, 0.3 * (2.0 * x).sin() * (1.5 * y).cos())
    });
    let (points, counts, indices) = (grid.points_f64(), grid.counts, grid.indices);
    let values: Vec<f64> = (0..counts.len()).map(|f| ((f * 37) % 101) as f64 / 50.0 - 1.0).collect();
    let mesh = MeshRef { points: &points, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let options = RenderOptions { width: 320, height: 240, face_scalar: Some(&values), ..RenderOptions::default() };
    let image = render(&mesh, &Camera::frame_meshes(&[mesh]), &options);
    let mut distinct = rgb(&image);
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() > 2 * MAX_PALETTE, "the test needs many colours, got {}", distinct.len());
    let bytes = encode_png_indexed(&image);
    let (w, h, pixels) = decode_rgb(&bytes);
    assert_eq!((w, h), (320, 240));
    let original = rgb(&image);
    let err: f64 = pixels
        .iter()
        .zip(&original)
        .map(|(a, b)| (0..3).map(|c| (f64::from(a[c]) - f64::from(b[c])).abs()).sum::<f64>() / 3.0)
        .sum::<f64>()
        / original.len() as f64;
    assert!(err < 2.0, "mean error {err:.2} per channel");
    assert!(bytes.len() < patchrelax_render::encode_png(&image).len(), "the palette PNG must be smaller");
    assert_eq!(encode_png_indexed(&image), bytes, "deterministic");
}
