//! Camera focus and zoom, fixed colour ranges and the side-by-side layout: what `patchrelax render A B --focus …
//! --range R` relies on to make several stages comparable.

use patchrelax_render::{
    Camera, Image, MeshRef, RenderOptions, Tile, UpAxis, ViewDir, colormap_diverging, layout_size, render,
    shared_range, side_by_side, tiles_range,
};

/// Points on the sphere of `radius` around `c` (a Fibonacci spiral), plus the 6 axis extremes.
fn sphere_points(c: [f64; 3], radius: f64) -> Vec<[f64; 3]> {
    let centre = glam::DVec3::from_array(c);
    let mut out: Vec<[f64; 3]> =
        patchrelax_meshgen::fibonacci_sphere(400).into_iter().map(|p| (centre + radius * p).to_array()).collect();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut p = c;
            p[axis] += sign * radius;
            out.push(p);
        }
    }
    out
}

#[test]
fn focus_ball_fits_the_frame_and_fills_its_smaller_side() {
    let (w, h) = (300, 200);
    for view in [ViewDir::ThreeQuarter, ViewDir::Top, ViewDir::Orbit { azimuth_deg: -70.0, elevation_deg: 40.0 }] {
        for up in [UpAxis::Y, UpAxis::Z] {
            let (c, r) = ([1.5, -2.0, 0.25], 0.8);
            let camera = Camera::focus(c, r, view, up);
            let projected: Vec<[f64; 3]> =
                sphere_points(c, r).into_iter().map(|p| camera.project(p, w, h).expect("finite")).collect();
            for p in &projected {
                assert!(p[0] >= 0.0 && p[0] <= f64::from(w) && p[1] >= 0.0 && p[1] <= f64::from(h), "{p:?} outside");
            }
            // The ball is as tall as the image less the 8 % framing margin: tight, not just inside.
            let (lo, hi) = projected.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
            let expected = f64::from(h) / 1.08;
            assert!((hi - lo - expected).abs() < 0.02 * expected, "ball spans {} px, want {expected}", hi - lo);
            // Its centre lands in the middle of the image.
            let centre = camera.project(c, w, h).unwrap();
            assert!((centre[0] - 150.0).abs() < 1e-9 && (centre[1] - 100.0).abs() < 1e-9, "{centre:?}");
        }
    }
}

#[test]
fn focus_box_given_as_its_bounding_ball_fits_the_frame() {
    // What the CLI does with `--focus PRIM`: the prim's bounds, as the ball around their middle through the corners.
    let (lo, hi) = ([-1.0, 0.0, 2.0], [3.0, 0.5, 2.2]);
    let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let radius = (0..3).map(|k| (0.5 * (hi[k] - lo[k])).powi(2)).sum::<f64>().sqrt();
    let camera = Camera::focus(centre, radius, ViewDir::Orbit { azimuth_deg: 20.0, elevation_deg: 30.0 }, UpAxis::Y);
    for corner in 0..8 {
        let p: [f64; 3] = std::array::from_fn(|k| if corner >> k & 1 == 1 { hi[k] } else { lo[k] });
        let q = camera.project(p, 640, 480).unwrap();
        assert!((0.0..=640.0).contains(&q[0]) && (0.0..=480.0).contains(&q[1]), "corner {p:?} at {q:?}");
    }
}

#[test]
fn zoom_magnifies_around_the_centre_and_bad_zoom_changes_nothing() {
    let camera = Camera::focus([0.0; 3], 1.0, ViewDir::Front, UpAxis::Y);
    let p = [0.5, 0.25, 0.0];
    let (a, b) = (camera.project(p, 200, 200).unwrap(), camera.zoomed(2.0).project(p, 200, 200).unwrap());
    assert!((b[0] - 100.0 - 2.0 * (a[0] - 100.0)).abs() < 1e-9, "{a:?} {b:?}");
    assert!((b[1] - 100.0 - 2.0 * (a[1] - 100.0)).abs() < 1e-9, "{a:?} {b:?}");
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(camera.zoomed(bad), camera, "zoom {bad}");
    }
    // A focus that cannot be taken falls back to the unit cube, never to a camera that projects nothing.
    let fallback = Camera::focus([0.0; 3], -1.0, ViewDir::Front, UpAxis::Y);
    assert!(fallback.project([0.0; 3], 10, 10).is_some() && fallback.half_extent.iter().all(|h| *h > 0.0));
}

/// Three unit quads in a row, facing +Z, one value each.
fn quads() -> (Vec<[f64; 3]>, Vec<i32>, Vec<i32>) {
    let m = patchrelax_meshgen::grid(4, 2, |c, r| glam::DVec3::new(c as f64, r as f64, 0.0));
    (m.points_f64(), m.counts, m.indices)
}

fn opts(width: u32, height: u32) -> RenderOptions<'static> {
    RenderOptions { width, height, wireframe: false, supersample: 1, ..RenderOptions::default() }
}

#[test]
fn fixed_range_saturates_values_beyond_it_and_keeps_values_inside_apart() {
    let (points, counts, indices) = quads();
    let mesh = MeshRef { points: &points, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let camera = Camera::frame_meshes_with(&[mesh], ViewDir::Front, UpAxis::Y);
    let r = 0.2;
    let centre_of = |image: &Image, face: usize| {
        let x = (image.width as f64 * (0.5 + (face as f64 - 1.0) * 0.3)) as u32;
        let p = image.pixel(x, image.height / 2).unwrap();
        [p[0], p[1], p[2]]
    };
    let draw = |values: &[f64]| {
        let o = RenderOptions { face_scalar: Some(values), scalar_range: Some((-r, r)), ..opts(300, 100) };
        render(&mesh, &camera, &o)
    };
    let image = draw(&[r, 5.0 * r, 0.5 * r]);
    assert_eq!(centre_of(&image, 0), centre_of(&image, 1), "r and 5r must both saturate to the red end");
    assert_ne!(centre_of(&image, 0), centre_of(&image, 2), "r/2 is inside the range and must differ from r");
    let blue = draw(&[-r, -5.0 * r, -0.5 * r]);
    assert_eq!(centre_of(&blue, 0), centre_of(&blue, 1));
    // The saturated colour is the map's end, shaded: red dominates at +r, blue at −r.
    let (red, blu) = (centre_of(&image, 0), centre_of(&blue, 0));
    assert!(red[0] > red[2] && blu[2] > blu[0], "{red:?} {blu:?}");
    assert_eq!(colormap_diverging(1.0), colormap_diverging(7.0));
}

#[test]
fn shared_range_takes_the_quantile_over_every_tile_and_clamps_it() {
    let a: Vec<f64> = (1..=50).map(|k| k as f64 / 100.0).collect();
    let b: Vec<f64> = (51..=100).map(|k| -(k as f64) / 100.0).chain([f64::NAN]).collect();
    assert_eq!(shared_range(&[&a, &b], 0.95, 0.0, 10.0), (-0.96, 0.96));
    assert_eq!(shared_range(&[&a, &b], 1.0, 0.0, 10.0), (-1.0, 1.0));
    assert_eq!(shared_range(&[&a, &b], 0.95, 0.0, 0.5), (-0.5, 0.5), "clamped to the largest half-range");
    assert_eq!(shared_range(&[&a], 0.95, 2.0, 3.0), (-2.0, 2.0), "clamped to the smallest half-range");
    assert_eq!(shared_range(&[], 0.95, 0.1, 3.0), (-0.1, 0.1));
}

#[test]
fn tiles_share_the_given_range_or_one_computed_over_all_of_them() {
    let (points, counts, indices) = quads();
    let mesh = MeshRef { points: &points, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let (a, b) = ([0.1, 0.2, 0.3], [-0.9, 0.0, 0.4]);
    let tiles = [Tile { label: "a", mesh, face_scalar: Some(&a) }, Tile { label: "b", mesh, face_scalar: Some(&b) }];
    assert_eq!(tiles_range(&tiles, &opts(10, 10)), (-0.9, 0.9));
    let fixed = RenderOptions { scalar_range: Some((-0.25, 0.25)), ..opts(10, 10) };
    assert_eq!(tiles_range(&tiles, &fixed), (-0.25, 0.25));
}

#[test]
fn side_by_side_layout_has_the_size_of_its_tiles_captions_and_legend() {
    let (points, counts, indices) = quads();
    let mesh = MeshRef { points: &points, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let camera = Camera::frame_meshes(&[mesh]);
    let values = [0.1, -0.1, 0.0];
    let tiles: Vec<Tile> =
        ["before", "after", "other"].iter().map(|label| Tile { label, mesh, face_scalar: Some(&values) }).collect();
    // 200-pixel tiles: captions at font scale 1 (13 px band), legend strip at scale 1 (37 px).
    let with_legend = RenderOptions { legend: Some("log2 edge length / rest".into()), ..opts(200, 150) };
    let one_row = side_by_side(&tiles, &camera, 0, &with_legend);
    assert_eq!((one_row.width, one_row.height), (600, 150 + 13 + 37));
    assert_eq!(layout_size(3, 0, 200, 150, true), (600, 200));
    let two_columns = side_by_side(&tiles, &camera, 2, &with_legend);
    assert_eq!((two_columns.width, two_columns.height), (400, 2 * (150 + 13) + 37));
    assert_eq!(layout_size(3, 2, 200, 150, true), (400, 363));
    let plain = side_by_side(&tiles, &camera, 0, &opts(200, 150));
    assert_eq!((plain.width, plain.height), (600, 163), "no legend asked for, no strip");
    assert_eq!(layout_size(3, 0, 200, 150, false), (600, 163));
    // Wider tiles get larger captions (640 px: font scale 3, a 39 px band); the legend follows the smaller side.
    assert_eq!(layout_size(2, 0, 640, 480, true), (1280, 480 + 39 + 37));
    let big = side_by_side(&tiles[..2], &camera, 0, &RenderOptions { width: 640, height: 480, ..with_legend });
    assert_eq!((big.width, big.height), (1280, 556));
}

/// The pixels of the `w`×`h` rectangle at `(x, y)`.
fn crop(image: &Image, x: u32, y: u32, w: u32, h: u32) -> Vec<[u8; 4]> {
    (y..y + h).flat_map(|yy| (x..x + w).map(move |xx| image.pixel(xx, yy).unwrap())).collect()
}

#[test]
fn identical_stages_give_identical_panels_and_a_changed_one_does_not() {
    let (points, counts, indices) = quads();
    let mut moved = points.clone();
    moved[5][2] = 0.4;
    let mesh = MeshRef { points: &points, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let other = MeshRef { points: &moved, ..mesh };
    let camera = Camera::frame_meshes_with(&[mesh, other], ViewDir::ThreeQuarter, UpAxis::Y);
    let values = [0.05, 0.3, -0.2];
    let o = RenderOptions { legend: Some("x".into()), ..RenderOptions { wireframe: true, ..opts(240, 180) } };
    // Same labels, so the caption bands match too.
    let tiles = [
        Tile { label: "same", mesh, face_scalar: Some(&values) },
        Tile { label: "same", mesh, face_scalar: Some(&values) },
        Tile { label: "same", mesh: other, face_scalar: Some(&values) },
    ];
    let image = side_by_side(&tiles, &camera, 0, &o);
    let (tile_w, tile_h) = (240, image.height - 37);
    let (a, b, c) = (
        crop(&image, 0, 0, tile_w, tile_h),
        crop(&image, 240, 0, tile_w, tile_h),
        crop(&image, 480, 0, tile_w, tile_h),
    );
    assert_eq!(a, b, "two identical stages must give pixel-identical tiles");
    assert_ne!(a, c, "a moved vertex must show");
    // And each tile is exactly what a single render through the shared camera and range draws.
    let single = render(
        &mesh,
        &camera,
        &RenderOptions { face_scalar: Some(&values), scalar_range: Some((-0.3, 0.3)), legend: None, ..o.clone() },
    );
    assert_eq!(crop(&image, 0, 13, 240, 180), crop(&single, 0, 0, 240, 180));
}
