//! The render pipeline: options, projection of the mesh, per-face colour and lighting,
//! fan-triangulated z-buffered filling, wireframe along the real polygon edges,
//! super-sampling and the optional legend strip.

use crate::camera::{Camera, Projector};
use crate::colormap::{colormap_diverging, resolve_range, to_unit};
use crate::image::Image;
use crate::legend;
use crate::mesh::MeshRef;
use crate::raster::{Raster, ScreenPoint};
use crate::shade::{lambert, light_direction, newell_normal};
use crate::vecmath::add_scaled;

/// Larger `width`/`height` requests are clamped to this many pixels.
pub const MAX_DIMENSION: u32 = 8192;
/// Super-sampling factors are clamped to `1..=MAX_SUPERSAMPLE`.
const MAX_SUPERSAMPLE: u32 = 4;
/// Colour of faces whose `face_scalar` entry is missing or not finite.
const NO_DATA_COLOR: [u8; 3] = [150, 150, 150];
/// Opacity of wireframe lines at full coverage.
const EDGE_ALPHA: f64 = 0.9;

/// How brightness varies across a face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// One brightness per face, from its polygon normal.
    #[default]
    Flat,
    /// Brightness interpolated from area-weighted vertex normals.
    Gouraud,
}

/// Everything [`render`] needs besides the mesh and the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions<'a> {
    /// Output size in pixels (each clamped to [`MAX_DIMENSION`]).
    pub width: u32,
    pub height: u32,
    pub background: [u8; 3],
    /// Draw the polygon edges (not the triangulation diagonals).
    pub wireframe: bool,
    pub edge_color: [u8; 3],
    /// Wireframe line width in output pixels.
    pub edge_width: f64,
    pub shading: Shading,
    /// Face colour when `face_scalar` is `None`.
    pub base_color: [u8; 3],
    /// One value per face (indexed like `face_vertex_counts`), coloured through
    /// [`colormap_diverging`]; missing or non-finite entries are drawn grey.
    pub face_scalar: Option<&'a [f64]>,
    /// Values mapped to the blue and red ends. `None` (or an empty/non-finite range)
    /// means symmetric around 0: `(-m, m)` with `m = max |face_scalar|`.
    pub scalar_range: Option<(f64, f64)>,
    /// Title of a colour-bar legend drawn in a strip at the bottom; the mesh is framed
    /// in the area above it. Left out when the image is too small to hold it.
    pub legend: Option<String>,
    /// Samples per pixel along each axis (1 = no anti-aliasing of silhouettes; clamped to 1..=4).
    pub supersample: u32,
}

impl Default for RenderOptions<'_> {
    fn default() -> Self {
        RenderOptions {
            width: 800,
            height: 600,
            background: [235, 235, 235],
            wireframe: true,
            edge_color: [35, 35, 45],
            edge_width: 1.0,
            shading: Shading::Flat,
            base_color: [176, 190, 210],
            face_scalar: None,
            scalar_range: None,
            legend: None,
            supersample: 2,
        }
    }
}

/// Renders `mesh` seen through `camera`. Never panics on bad mesh data: faces that
/// cannot be drawn are skipped (see the crate docs), and an empty mesh or a camera
/// with non-finite values gives a background image (plus legend, if requested).
pub fn render(mesh: &MeshRef, camera: &Camera, opts: &RenderOptions) -> Image {
    let (width, height) = (opts.width.min(MAX_DIMENSION), opts.height.min(MAX_DIMENSION));
    let mut image = Image::new(width, height, opts.background);
    if width == 0 || height == 0 {
        return image;
    }
    let legend_height = match opts.legend {
        Some(_) => legend::strip_height(width, height),
        None => 0,
    };
    let view_height = height - legend_height;
    let range = resolve_range(opts.face_scalar, opts.scalar_range);
    let ss = opts.supersample.clamp(1, MAX_SUPERSAMPLE) as usize;
    let (w, h) = (width as usize * ss, view_height as usize * ss);
    if let Some(projector) = Projector::new(camera, w as f64, h as f64) {
        let mut raster = Raster::new(w, h, opts.background);
        draw_mesh(&mut raster, mesh, camera, &projector, opts, range, ss as f64);
        for (i, rgb) in raster.downsample(ss).into_iter().enumerate() {
            image.rgba[i * 4..i * 4 + 3].copy_from_slice(&rgb);
        }
    }
    if let Some(title) = &opts.legend
        && legend_height > 0
    {
        legend::draw(&mut image, view_height, title, range, opts.background);
    }
    image
}

/// A face that passed all checks: its corners are `corners[start..start + len]`.
struct Face {
    index: usize,
    start: usize,
    len: usize,
    normal: [f64; 3],
}

fn draw_mesh(
    raster: &mut Raster,
    mesh: &MeshRef,
    camera: &Camera,
    projector: &Projector,
    opts: &RenderOptions,
    range: (f64, f64),
    ss: f64,
) {
    let screen: Vec<Option<ScreenPoint>> = (0..mesh.points.len())
        .map(|i| i32::try_from(i).ok().and_then(|i| mesh.point(i)).and_then(|p| projector.project(p)))
        .collect();

    let mut corners: Vec<usize> = Vec::new();
    let mut faces: Vec<Face> = Vec::new();
    let mut world: Vec<[f64; 3]> = Vec::new();
    for (index, polygon) in mesh.polygons().enumerate() {
        let Some(polygon) = polygon.filter(|p| p.len() >= 3) else {
            continue;
        };
        let start = corners.len();
        world.clear();
        for &c in polygon {
            match mesh.resolve(c).filter(|&i| screen[i].is_some()) {
                Some(i) => {
                    corners.push(i);
                    world.push(mesh.points[i]);
                }
                None => break,
            }
        }
        if corners.len() - start == polygon.len() {
            let normal = newell_normal(&world);
            faces.push(Face { index, start, len: polygon.len(), normal });
        } else {
            corners.truncate(start);
        }
    }

    let light = light_direction(camera);
    let vertex_brightness: Vec<f64> = match opts.shading {
        Shading::Flat => Vec::new(),
        Shading::Gouraud => {
            let mut normals = vec![[0.0; 3]; mesh.points.len()];
            for f in &faces {
                for &v in &corners[f.start..f.start + f.len] {
                    normals[v] = add_scaled(normals[v], f.normal, 1.0);
                }
            }
            normals.into_iter().map(|n| lambert(n, light)).collect()
        }
    };

    for f in &faces {
        let color = match opts.face_scalar {
            None => opts.base_color,
            Some(values) => match values.get(f.index) {
                Some(v) if v.is_finite() => colormap_diverging(to_unit(*v, range)),
                _ => NO_DATA_COLOR,
            },
        };
        let face_brightness = lambert(f.normal, light);
        let brightness = |v: usize| vertex_brightness.get(v).copied().unwrap_or(face_brightness);
        let ring = &corners[f.start..f.start + f.len];
        for k in 1..ring.len() - 1 {
            let tri = [ring[0], ring[k], ring[k + 1]];
            if let [Some(a), Some(b), Some(c)] = tri.map(|v| screen[v]) {
                raster.fill_triangle([a, b, c], tri.map(brightness), color);
            }
        }
    }

    if !opts.wireframe {
        return;
    }
    let mut edges: Vec<(usize, usize)> = faces
        .iter()
        .flat_map(|f| {
            let ring = &corners[f.start..f.start + f.len];
            (0..ring.len()).map(move |k| {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                (a.min(b), a.max(b))
            })
        })
        .filter(|(a, b)| a != b)
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let half_width = 0.5 * opts.edge_width.clamp(0.0, 16.0) * ss;
    let half_width = if half_width.is_finite() { half_width } else { 0.5 * ss };
    // Depth slack: 1% of the framed size, plus enough for surfaces up to ~70° steep
    // across the line's footprint.
    let [hx, hy] = camera.half_extent;
    let bias = 0.01 * hx.max(hy) + 3.0 * (half_width + 1.0) / projector.scale;
    for (a, b) in edges {
        if let (Some(pa), Some(pb)) = (screen[a], screen[b]) {
            raster.draw_line(pa, pb, half_width, opts.edge_color, EDGE_ALPHA, bias);
        }
    }
}
