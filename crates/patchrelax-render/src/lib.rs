//! `patchrelax-render`: a pure-Rust, deterministic software rasteriser that draws a
//! polygon mesh, Lambert-shaded with its wireframe, optionally coloured per face
//! through a diverging colour map with a legend, and writes it to PNG. Several meshes can
//! be drawn side by side through one camera and one colour range ([`side_by_side`]), and
//! the camera can frame everything, or focus on a region ([`Camera::focus`], [`Camera::zoomed`]).
//!
//! Everything is plain data in, plain data out: no global state, no threads, no
//! clock, no randomness, so identical inputs give identical bytes.
//!
//! Degenerate input never panics. [`render`] skips what it cannot draw: faces with a
//! vertex count below 3, out-of-range indices or non-finite points are left out, a
//! negative count or a count running past `face_vertex_indices` stops the face walk
//! there (later faces cannot be located), and an empty mesh gives a background image.
//! [`MeshRef::validate`] reports the first such problem for callers that want to refuse
//! bad input instead.
//!
//! ```
//! use patchrelax_render::{render, Camera, MeshRef, RenderOptions};
//! let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
//! let mesh = MeshRef { points: &points, face_vertex_counts: &[4], face_vertex_indices: &[0, 1, 2, 3] };
//! let camera = Camera::frame_meshes(&[mesh]);
//! let image = render(&mesh, &camera, &RenderOptions { width: 64, height: 48, ..Default::default() });
//! assert_eq!((image.width, image.height, image.rgba.len()), (64, 48, 64 * 48 * 4));
//! ```

mod camera;
mod colormap;
mod font;
mod image;
mod legend;
mod mesh;
mod metrics;
mod palette;
mod panel;
mod png_out;
mod raster;
mod render;
mod shade;
mod side_by_side;
mod vecmath;

pub use camera::{Camera, UpAxis, ViewDir};
pub use colormap::{colormap_diverging, shared_range};
pub use font::{draw_text, text_width};
pub use image::Image;
pub use mesh::{MeshError, MeshRef};
pub use metrics::{MAX_LOG2_RATIO, edge_length_log_ratio};
pub use palette::{MAX_PALETTE, encode_png_indexed, quantize, write_png_indexed};
pub use panel::{panel, stack};
pub use png_out::{encode_png, write_png};
pub use render::{MAX_DIMENSION, RenderOptions, Shading, render};
pub use side_by_side::{Tile, layout_size, side_by_side, tiles_range};
