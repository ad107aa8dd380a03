//! Properties of the renderer checked through the public API: framing, silhouette
//! coverage, colour mapping, legend, hidden-edge removal, determinism, PNG output,
//! panels and graceful handling of degenerate input.

use glam::DVec3;
use patchrelax_render::{
    Camera, Image, MeshError, MeshRef, RenderOptions, Shading, UpAxis, ViewDir, colormap_diverging,
    edge_length_log_ratio, encode_png, panel, render, write_png,
};

const BG: [u8; 3] = [235, 235, 235];

struct Mesh {
    points: Vec<[f64; 3]>,
    counts: Vec<i32>,
    indices: Vec<i32>,
}

impl Mesh {
    fn as_ref(&self) -> MeshRef<'_> {
        MeshRef { points: &self.points, face_vertex_counts: &self.counts, face_vertex_indices: &self.indices }
    }
}

impl From<patchrelax_meshgen::Mesh> for Mesh {
    fn from(m: patchrelax_meshgen::Mesh) -> Self {
        Mesh { points: m.points_f64(), counts: m.counts, indices: m.indices }
    }
}

/// `nx`×`ny` quads spanning `[0, sx]`×`[0, sy]` in the XY plane.
fn grid(nx: usize, ny: usize, sx: f64, sy: f64) -> Mesh {
    patchrelax_meshgen::grid(nx + 1, ny + 1, |i, j| {
        DVec3::new(sx * i as f64 / nx as f64, sy * j as f64 / ny as f64, 0.0)
    })
    .into()
}

/// Unit cube `[0,1]^3`; face `f` is perpendicular to axis `f / 2` at `f % 2`.
fn cube() -> Mesh {
    patchrelax_meshgen::unit_cube().into()
}

fn opts(width: u32, height: u32) -> RenderOptions<'static> {
    RenderOptions { width, height, background: BG, ..Default::default() }
}

fn rgb(image: &Image, x: f64, y: f64) -> [u8; 3] {
    let p = image.pixel(x as u32, y as u32).expect("pixel inside image");
    [p[0], p[1], p[2]]
}

fn count_non_background(image: &Image) -> usize {
    image.rgba.chunks(4).filter(|p| p[..3] != BG).count()
}

#[test]
fn image_has_requested_size_and_is_opaque() {
    let m = cube();
    let image = render(&m.as_ref(), &Camera::frame_meshes(&[m.as_ref()]), &opts(123, 77));
    assert_eq!((image.width, image.height), (123, 77));
    assert_eq!(image.rgba.len(), 123 * 77 * 4);
    assert!(image.rgba.chunks(4).all(|p| p[3] == 255));
}

#[test]
fn corner_pixels_are_background() {
    let m = cube();
    let image = render(&m.as_ref(), &Camera::frame_meshes(&[m.as_ref()]), &opts(160, 120));
    for (x, y) in [(0, 0), (159, 0), (0, 119), (159, 119)] {
        assert_eq!(image.pixel(x, y), Some([BG[0], BG[1], BG[2], 255]));
    }
}

#[test]
fn silhouette_of_front_facing_square_covers_expected_fraction() {
    let m = grid(4, 4, 1.0, 1.0);
    let camera = Camera::frame([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], ViewDir::Front, UpAxis::Y);
    for (w, h) in [(200u32, 200u32), (300, 200)] {
        let o = RenderOptions { wireframe: false, ..opts(w, h) };
        let image = render(&m.as_ref(), &camera, &o);
        // The square is framed with an 8% margin on the shorter side.
        let side = f64::from(w.min(h)) / 1.08;
        let expected = side * side / f64::from(w * h);
        let got = count_non_background(&image) as f64 / f64::from(w * h);
        assert!((got - expected).abs() < 0.01, "{w}x{h}: {got} vs {expected}");
    }
}

#[test]
fn face_scalar_plus_one_is_red_minus_one_blue_zero_white() {
    let m = grid(3, 1, 3.0, 1.0);
    let scalars = [1.0, -1.0, 0.0];
    let camera = Camera::frame_meshes_with(&[m.as_ref()], ViewDir::Front, UpAxis::Y);
    let o = RenderOptions { face_scalar: Some(&scalars), ..opts(300, 150) };
    let image = render(&m.as_ref(), &camera, &o);
    let at = |i: f64| {
        let p = camera.project([i + 0.5, 0.5, 0.0], 300, 150).expect("finite projection");
        rgb(&image, p[0], p[1])
    };
    let (red, blue, white) = (at(0.0), at(1.0), at(2.0));
    let [r, g, b] = red.map(i32::from);
    assert!(r > g + 80 && r > b + 80, "not red: {red:?}");
    let [r, g, b] = blue.map(i32::from);
    assert!(b > r + 80 && b > g + 20, "not blue: {blue:?}");
    let [r, g, b] = white.map(i32::from);
    assert!(r.min(g).min(b) > 200 && r.max(g).max(b) - r.min(g).min(b) < 12, "not white: {white:?}");
}

#[test]
fn missing_or_nan_scalars_are_drawn_neutral_grey() {
    let m = grid(2, 1, 2.0, 1.0);
    let scalars = [f64::NAN];
    let camera = Camera::frame_meshes_with(&[m.as_ref()], ViewDir::Front, UpAxis::Y);
    let o = RenderOptions { face_scalar: Some(&scalars), ..opts(200, 100) };
    let image = render(&m.as_ref(), &camera, &o);
    for i in [0.0, 1.0] {
        let p = camera.project([i + 0.5, 0.5, 0.0], 200, 100).expect("finite");
        let [r, g, b] = rgb(&image, p[0], p[1]).map(i32::from);
        assert!(r == g && g == b && r < 200, "face {i} not grey: {r} {g} {b}");
    }
}

#[test]
fn legend_draws_colour_bar_and_labels_in_bottom_strip() {
    let m = grid(4, 4, 1.0, 1.0);
    let zeros = [0.0; 16];
    let camera = Camera::frame_meshes(&[m.as_ref()]);
    let o = RenderOptions { face_scalar: Some(&zeros), legend: Some("log2 ratio".to_string()), ..opts(400, 300) };
    let image = render(&m.as_ref(), &camera, &o);
    // All faces are white (value 0), so strongly red or blue pixels can only be the bar.
    let strip: Vec<[u8; 3]> = (240..300)
        .flat_map(|y| (0..400).map(move |x| (x, y)))
        .map(|(x, y)| rgb(&image, f64::from(x), f64::from(y)))
        .collect();
    let reddish = strip.iter().filter(|p| p[0] > 150 && p[2] < 80).count();
    let bluish = strip.iter().filter(|p| p[2] > 150 && p[0] < 80).count();
    let ink = strip.iter().filter(|p| p.iter().all(|&c| c < 60)).count();
    assert!(reddish > 20 && bluish > 20 && ink > 50, "red {reddish} blue {bluish} ink {ink}");
    // Without a legend nothing in the image is strongly red or blue.
    let plain = render(&m.as_ref(), &camera, &RenderOptions { legend: None, ..o });
    assert!(plain.rgba.chunks(4).all(|p| !(p[0] > 150 && p[2] < 80)));
}

#[test]
fn hidden_cube_edges_do_not_show_and_visible_ones_do() {
    let m = cube();
    let camera = Camera::frame_meshes(&[m.as_ref()]);
    let (w, h) = (240u32, 200u32);
    let with = render(&m.as_ref(), &camera, &opts(w, h));
    let without = render(&m.as_ref(), &camera, &RenderOptions { wireframe: false, ..opts(w, h) });
    // A face is seen when its outward normal points towards the viewer.
    let mut visible_edges = Vec::new();
    for f in 0..6 {
        let mut normal = [0.0; 3];
        normal[f / 2] = if f % 2 == 1 { 1.0 } else { -1.0 };
        let facing = (0..3).map(|k| normal[k] * camera.forward[k]).sum::<f64>() < 0.0;
        if facing {
            let ring = &m.indices[f * 4..f * 4 + 4];
            for k in 0..4 {
                let a = m.points[ring[k] as usize];
                let b = m.points[ring[(k + 1) % 4] as usize];
                let pa = camera.project(a, w, h).expect("finite");
                let pb = camera.project(b, w, h).expect("finite");
                visible_edges.push((pa, pb));
            }
        }
    }
    assert_eq!(visible_edges.len(), 12, "three faces seen in a 3/4 view");
    let dist = |x: f64, y: f64, a: [f64; 3], b: [f64; 3]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = (((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (x - a[0] - t * dx).hypot(y - a[1] - t * dy)
    };
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (with.pixel(x, y).expect("in"), without.pixel(x, y).expect("in"));
            let differs = (0..3).any(|c| p[c].abs_diff(q[c]) > 24);
            if differs {
                let (cx, cy) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
                let near = visible_edges.iter().any(|&(a, b)| dist(cx, cy, a, b) < 2.0);
                assert!(near, "edge pixel at ({x},{y}) is not on a visible edge");
            }
        }
    }
    for &(a, b) in &visible_edges {
        let (mx, my) = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
        let (p, q) = (rgb(&with, mx, my), rgb(&without, mx, my));
        assert!((0..3).any(|c| p[c].abs_diff(q[c]) > 24), "edge midpoint ({mx},{my}) not drawn");
    }
}

#[test]
fn wireframe_follows_polygon_edges_not_fan_diagonals() {
    // A regular hexagon is fanned from corner 0; its centre lies on a fan diagonal.
    let points: Vec<[f64; 3]> = (0..6)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::PI / 3.0;
            [a.cos(), a.sin(), 0.0]
        })
        .collect();
    let mesh = MeshRef { points: &points, face_vertex_counts: &[6], face_vertex_indices: &[0, 1, 2, 3, 4, 5] };
    let camera = Camera::frame_meshes_with(&[mesh], ViewDir::Front, UpAxis::Y);
    let with = render(&mesh, &camera, &opts(200, 200));
    let without = render(&mesh, &camera, &RenderOptions { wireframe: false, ..opts(200, 200) });
    let c = camera.project([0.0, 0.0, 0.0], 200, 200).expect("finite");
    assert_ne!(rgb(&without, c[0], c[1]), BG, "hexagon interior is filled");
    assert_eq!(rgb(&with, c[0], c[1]), rgb(&without, c[0], c[1]));
    let e = camera.project([0.75, 0.433, 0.0], 200, 200).expect("finite");
    assert_ne!(rgb(&with, e[0], e[1]), rgb(&without, e[0], e[1]), "outline is drawn");
}

#[test]
fn rendering_twice_gives_identical_bytes() {
    let m = grid(6, 5, 1.0, 0.8);
    let scalars: Vec<f64> = (0..30).map(|i| (f64::from(i) - 15.0) / 10.0).collect();
    let camera = Camera::frame_meshes(&[m.as_ref()]);
    let o = RenderOptions {
        shading: Shading::Gouraud,
        face_scalar: Some(&scalars),
        legend: Some("ratio".to_string()),
        ..opts(320, 240)
    };
    let a = render(&m.as_ref(), &camera, &o);
    let b = render(&m.as_ref(), &camera, &o.clone());
    assert_eq!(a, b);
    assert_eq!(encode_png(&a), encode_png(&b));
}

#[test]
fn png_round_trip_preserves_every_pixel() {
    let m = cube();
    let image = render(&m.as_ref(), &Camera::frame_meshes(&[m.as_ref()]), &opts(97, 61));
    let bytes = encode_png(&image);
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().expect("valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("frame");
    assert_eq!((info.width, info.height), (97, 61));
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(&buf[..info.buffer_size()], &image.rgba[..]);
}

#[test]
fn write_png_leaves_only_the_finished_file() {
    let dir = std::env::temp_dir().join(format!("patchrelax-render-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("out.png");
    let m = cube();
    let image = render(&m.as_ref(), &Camera::frame_meshes(&[m.as_ref()]), &opts(64, 48));
    write_png(&path, &image).expect("first write");
    write_png(&path, &image).expect("overwrite");
    let names: Vec<_> = std::fs::read_dir(&dir).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("out.png")]);
    assert_eq!(std::fs::read(&path).expect("read"), encode_png(&image));
    assert!(write_png(&dir.join("missing").join("x.png"), &image).is_err());
    std::fs::remove_dir_all(&dir).expect("cleanup");
}

#[test]
fn panel_is_as_wide_as_its_tiles_with_captions_above() {
    let tiles: Vec<(String, Image)> = [(100, 80), (150, 60), (120, 90)]
        .iter()
        .enumerate()
        .map(|(i, &(w, h))| (format!("tile {i}"), Image::new(w, h, [200, 10, 10])))
        .collect();
    let row = panel(&tiles, 3);
    assert_eq!(row.width, 100 + 150 + 120);
    let caption = row.height - 90;
    assert!(caption >= 7, "caption band of {caption} px");
    // Tiles sit right under the caption band, side by side.
    assert_eq!(row.pixel(0, caption), Some([200, 10, 10, 255]));
    assert_eq!(row.pixel(100, caption), Some([200, 10, 10, 255]));
    assert_eq!(row.pixel(369, caption), Some([200, 10, 10, 255]));
    // Caption text is drawn in the band.
    let band = &row.rgba[..(row.width * caption * 4) as usize];
    assert!(band.chunks(4).any(|p| p[..3] != [200, 10, 10]));

    let two = panel(&tiles, 2);
    assert_eq!(two.width, 120 + 150);
    assert_eq!(two.height, 80 + 90 + 2 * caption);
    assert_eq!(panel(&[], 2).width, 0);
}

#[test]
fn shared_camera_frames_every_mesh_inside_the_image() {
    let a = grid(2, 2, 1.0, 1.0);
    let mut b = grid(2, 2, 1.0, 1.0);
    for p in &mut b.points {
        p[0] += 5.0;
        p[2] -= 3.0;
    }
    for up in [UpAxis::Y, UpAxis::Z] {
        let camera = Camera::frame_meshes_with(&[a.as_ref(), b.as_ref()], ViewDir::ThreeQuarter, up);
        for p in a.points.iter().chain(&b.points) {
            let q = camera.project(*p, 200, 100).expect("finite");
            assert!((0.0..200.0).contains(&q[0]) && (0.0..100.0).contains(&q[1]), "{p:?} -> {q:?}");
        }
    }
}

#[test]
fn z_up_front_view_sees_the_xz_plane_upright() {
    let mut m = grid(2, 2, 1.0, 1.0);
    for p in &mut m.points {
        *p = [p[0], 0.0, p[1]];
    }
    let camera = Camera::frame_meshes_with(&[m.as_ref()], ViewDir::Front, UpAxis::Z);
    let low = camera.project([0.5, 0.0, 0.0], 100, 100).expect("finite");
    let high = camera.project([0.5, 0.0, 1.0], 100, 100).expect("finite");
    assert!(high[1] < low[1], "+Z is up on screen");
    let right = camera.project([1.0, 0.0, 0.5], 100, 100).expect("finite");
    assert!(right[0] > low[0], "+X is right on screen");
    let image = render(&m.as_ref(), &camera, &RenderOptions { wireframe: false, ..opts(100, 100) });
    assert!(count_non_background(&image) > 7000);
}

#[test]
fn degenerate_input_renders_background_without_panicking() {
    let nan = [[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let ok = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    type Case<'a> = (&'a [[f64; 3]], &'a [i32], &'a [i32]);
    let cases: Vec<Case> = vec![
        (&[], &[], &[]),
        (&nan, &[3], &[0, 1, 2]),
        (&ok, &[3], &[0, 1, 7]),
        (&ok, &[3], &[0, 1, -1]),
        (&ok, &[-3, 3], &[0, 1, 2]),
        (&ok, &[4], &[0, 1, 2]),
        (&ok, &[2, 1], &[0, 1, 2]),
        (&ok, &[i32::MAX], &[0, 1, 2]),
    ];
    for (points, counts, indices) in cases {
        let mesh = MeshRef { points, face_vertex_counts: counts, face_vertex_indices: indices };
        let scalars = [f64::INFINITY];
        let o = RenderOptions { face_scalar: Some(&scalars), ..opts(40, 30) };
        let image = render(&mesh, &Camera::frame_meshes(&[mesh]), &o);
        assert_eq!(image.rgba.len(), 40 * 30 * 4);
        assert_eq!(count_non_background(&image), 0, "{counts:?} {indices:?}");
        assert!(mesh.validate().is_err());
        assert!(edge_length_log_ratio(&mesh, points).iter().all(|v| v.is_nan()));
    }
    let m = cube();
    let bad_camera =
        Camera::frame([f64::NAN; 3], [1.0; 3], ViewDir::Orbit { azimuth_deg: f64::NAN, elevation_deg: 1.0 }, UpAxis::Y);
    assert_eq!(render(&m.as_ref(), &bad_camera, &opts(30, 20)).width, 30);
    let mut broken = bad_camera;
    broken.half_extent = [f64::NAN, 0.0];
    assert_eq!(count_non_background(&render(&m.as_ref(), &broken, &opts(30, 20))), 0);
    assert_eq!(render(&m.as_ref(), &bad_camera, &opts(0, 20)).rgba.len(), 0);
    assert!(encode_png(&Image::new(0, 0, BG)).starts_with(b"\x89PNG"));
}

#[test]
fn validate_names_the_first_problem() {
    let ok = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let check = |counts: &[i32], indices: &[i32]| {
        MeshRef { points: &ok, face_vertex_counts: counts, face_vertex_indices: indices }.validate()
    };
    assert_eq!(check(&[3], &[0, 1, 2]), Ok(()));
    assert_eq!(check(&[], &[]), Err(MeshError::Empty));
    assert_eq!(check(&[3, -1], &[0, 1, 2]), Err(MeshError::NegativeCount { face: 1, count: -1 }));
    assert_eq!(check(&[2], &[0, 1]), Err(MeshError::TooFewVertices { face: 0, count: 2 }));
    assert_eq!(check(&[3, 3], &[0, 1, 2, 0]), Err(MeshError::IndicesOverrun { face: 1, needed: 6, available: 4 }));
    assert_eq!(check(&[3], &[0, 1, 2, 0]), Err(MeshError::TrailingIndices { used: 3, available: 4 }));
    assert_eq!(check(&[3], &[0, 1, 3]), Err(MeshError::IndexOutOfRange { face: 0, index: 3, points: 3 }));
}

#[test]
fn edge_length_log_ratio_measures_mean_log2_stretch_per_face() {
    let rest = grid(2, 1, 2.0, 1.0);
    let doubled: Vec<[f64; 3]> = rest.points.iter().map(|p| p.map(|c| 2.0 * c)).collect();
    let posed = MeshRef { points: &doubled, ..rest.as_ref() };
    assert_eq!(edge_length_log_ratio(&posed, &rest.points), vec![1.0, 1.0]);
    assert_eq!(edge_length_log_ratio(&rest.as_ref(), &rest.points), vec![0.0, 0.0]);
    // Moving the bottom-right corner from x=2 to x=3 doubles edge 1-2 and makes edge
    // 2-5 sqrt(2) long; the second quad's other two edges and the first quad keep length.
    let mut moved = rest.points.clone();
    moved[2][0] = 3.0;
    let r = edge_length_log_ratio(&MeshRef { points: &moved, ..rest.as_ref() }, &rest.points);
    assert_eq!(r[0], 0.0);
    let expected = (1.0 + (2f64.sqrt()).log2()) / 4.0;
    assert!((r[1] - expected).abs() < 1e-12, "{} vs {expected}", r[1]);
    // A zero-length rest edge contributes 0; the others still count.
    let mut collapsed_rest = rest.points.clone();
    collapsed_rest[1] = collapsed_rest[0];
    let r = edge_length_log_ratio(&rest.as_ref(), &collapsed_rest);
    assert!(r[0].is_finite() && r.len() == 2);
    // A rest array too short for the indices marks the face as unknown.
    assert!(edge_length_log_ratio(&rest.as_ref(), &rest.points[..3]).iter().all(|v| v.is_nan()));
}

#[test]
fn diverging_colormap_runs_blue_white_red() {
    let [r, g, b] = colormap_diverging(-1.0).map(i32::from);
    assert!(b > r + 100 && b > g);
    let [r, g, b] = colormap_diverging(1.0).map(i32::from);
    assert!(r > g + 100 && r > b + 100);
    assert!(colormap_diverging(0.0).iter().all(|&c| c > 240));
    assert_eq!(colormap_diverging(5.0), colormap_diverging(1.0));
    assert_eq!(colormap_diverging(-5.0), colormap_diverging(-1.0));
    assert_eq!(colormap_diverging(f64::NAN), colormap_diverging(0.0));
    // Symmetric lightness: the same distance from 0 is equally far from white.
    let lum = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
    assert!(lum(colormap_diverging(0.5)).abs_diff(lum(colormap_diverging(-0.5))) < 60);
}
