//! `render A.usda B.usda …`: several stages side by side through one camera and one colour range, with labels,
//! camera flags and focus; and what it refuses (bad values, unknown focus prims, mismatched times, its own inputs).

mod common;

use common::*;
use std::path::Path;

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// The RGBA bytes of the `w`×`h` rectangle at `(x, y)` of an image `width` wide.
fn crop(rgba: &[u8], width: u32, x: u32, y: u32, w: u32, h: u32) -> Vec<u8> {
    (y..y + h)
        .flat_map(|yy| rgba[((yy * width + x) * 4) as usize..((yy * width + x + w) * 4) as usize].to_vec())
        .collect()
}

/// The grid scene with its poses at times `first..first + 3`, plus a small `/Root/marker` mesh near one corner.
fn scene(first: f64) -> patchrelax_usd::authoring::Scene {
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let samples: Vec<(f64, Vec<[f32; 3]>)> = (0..3).map(|k| (first + k as f64, grid_pose(&rest, k + 1))).collect();
    let mut s = patchrelax_usd::authoring::Scene::new();
    s.def("/Root", "Xform").unwrap();
    s.mesh("/Root/grid", &counts, &indices, Some(&rest), &samples).unwrap();
    s.mesh("/Root/rest", &counts, &indices, Some(&rest), &[]).unwrap();
    let c = rest[6];
    let marker: Vec<[f32; 3]> =
        [[0.0, 0.0], [0.4, 0.0], [0.4, 0.4]].iter().map(|d| [c[0] + d[0], c[1] + d[1], c[2]]).collect();
    s.mesh("/Root/marker", &[3], &[0, 1, 2], Some(&marker), &[]).unwrap();
    s
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[test]
fn two_identical_stages_give_identical_tiles_and_a_relaxed_one_differs() {
    let dir = TempDir::new("sbs");
    let a = write(&scene(1.0), &dir, "a.usda");
    let b = write(&scene(1.0), &dir, "b.usda");
    let png = dir.path("cmp.png");
    let args = |inputs: &[&Path], out: &Path| -> Vec<String> {
        let mut v: Vec<String> = vec!["render".into()];
        v.extend(inputs.iter().map(|p| p.display().to_string()));
        v.extend(
            ["--prim", "/Root/grid", "--time", "2", "--rest-prim", "/Root/rest", "--width", "240", "--height", "180"]
                .map(String::from),
        );
        // A fixed camera and colour range, so that a changed stage cannot change the others' tiles.
        v.extend(["--focus", "2.2,2,0", "--radius", "3.2", "--range", "0.5"].map(String::from));
        v.extend(["--label".into(), "same".into(), "--label".into(), "same".into()]);
        v.extend(["-o".into(), out.display().to_string()]);
        v
    };
    let stdout = ok(&strs(&args(&[&a, &b], &png)));
    assert!(stdout.contains("2 stages side by side") && stdout.contains("time 2"), "{stdout}");
    let (w, h, rgba) = decode(&png);
    // Two 240×180 tiles under a 13-pixel caption band, one 37-pixel legend strip below.
    assert_eq!((w, h), (480, 180 + 13 + 37));
    let (left, right) = (crop(&rgba, w, 0, 0, 240, 193), crop(&rgba, w, 240, 0, 240, 193));
    assert!(left == right, "identical stages must give pixel-identical tiles");
    let bg = &rgba[..3];
    assert!(left.chunks(4).any(|p| &p[..3] != bg), "the tile is not blank");
    // The same stage relaxed (through its preview) is a different picture, under the same camera.
    let relaxed = dir.path("a.relaxed.usda");
    let preview = dir.path("a.preview.usda");
    ok(&["relax", a.to_str().unwrap(), "--prim", "/Root/grid", "--rest-prim", "/Root/rest", "-o"]
        .into_iter()
        .chain([relaxed.to_str().unwrap(), "--preview", preview.to_str().unwrap()])
        .collect::<Vec<_>>());
    let png2 = dir.path("before-after.png");
    ok(&strs(&args(&[&a, &preview], &png2)));
    let (w2, _, rgba2) = decode(&png2);
    assert!(crop(&rgba2, w2, 0, 0, 240, 193) == left, "the before tile is unchanged");
    assert!(crop(&rgba2, w2, 240, 0, 240, 193) != left, "the relaxed tile must differ");
}

#[test]
fn camera_flags_and_focus_change_the_picture_and_keep_its_size() {
    let dir = TempDir::new("sbs-cam");
    let a = write(&scene(1.0), &dir, "a.usda");
    let draw = |name: &str, extra: &[&str]| {
        let out = dir.path(name);
        let mut v = vec!["render", a.to_str().unwrap(), "--prim", "/Root/grid", "--width", "160", "--height", "120"];
        v.extend(extra);
        v.extend(["-o", out.to_str().unwrap()]);
        ok(&v);
        decode(&out)
    };
    let (w, h, plain) = draw("plain.png", &[]);
    assert_eq!((w, h), (160, 120), "one stage without labels keeps the plain single image");
    let (_, _, turned) = draw("turned.png", &["--azimuth", "-60", "--elevation", "45"]);
    let (_, _, zoomed) = draw("zoomed.png", &["--zoom", "3"]);
    let (_, _, focused) = draw("focus.png", &["--focus", "/Root/marker"]);
    let (_, _, point) = draw("point.png", &["--focus", "0,0,0", "--radius", "0.2"]);
    for (name, img) in [("turned", &turned), ("zoomed", &zoomed), ("focused", &focused), ("point", &point)] {
        assert!(img != &plain, "{name} must differ from the default framing");
    }
    // Focused on the small marker (a tenth of the grid), the grid's wireframe crosses the whole tile: hardly any
    // background is left, while the fitted view leaves a margin all round.
    let background = |rgba: &[u8]| rgba.chunks(4).filter(|p| p[..3] == plain[..3]).count();
    assert!(background(&focused) < background(&plain) / 4, "{} vs {}", background(&focused), background(&plain));
}

#[test]
fn bad_values_are_refused_with_status_2_naming_the_flag() {
    let dir = TempDir::new("sbs-bad");
    let a = write(&scene(1.0), &dir, "a.usda");
    let out_dir = dir.sub("out");
    let png = out_dir.join("o.png");
    let cases: [(&[&str], &[&str]); 10] = [
        (&["--range", "0"], &["--range", "> 0"]),
        (&["--range", "-0.5"], &["--range", "> 0"]),
        (&["--zoom", "0"], &["--zoom", "> 0"]),
        (&["--focus", "/Root/grid", "--radius", "0"], &["--radius", "> 0"]),
        (&["--focus", "/Root/grid", "--radius", "-1"], &["--radius", "> 0"]),
        (&["--focus", "1,2"], &["--focus", "3 coordinates"]),
        (&["--focus", "elbow"], &["--focus", "prim path"]),
        (&["--focus", "0,0,0"], &["--focus", "--radius"]),
        (&["--elevation", "95"], &["--elevation", "[-90, 90]"]),
        (&["--label", "a", "--label", "b"], &["--label", "2 times for 1 stages"]),
    ];
    for (extra, names) in cases {
        let mut args = vec!["render", a.to_str().unwrap(), "--prim", "/Root/grid", "-o", png.to_str().unwrap()];
        args.extend(extra);
        let r = run(&args);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {stderr}");
        let first = stderr.lines().next().unwrap_or_default();
        for n in names {
            assert!(first.contains(n), "{extra:?}: {first:?} does not name {n:?}");
        }
        assert_eq!(std::fs::read_dir(&out_dir).unwrap().count(), 0, "{extra:?} left files");
    }
    let b = write(&scene(1.0), &dir, "b.usda");
    let c = write(&scene(1.0), &dir, "c.usda");
    let r = run(&[
        "render",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        c.to_str().unwrap(),
        "--prim",
        "/Root/grid",
        "--prim",
        "/Root/grid",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--prim is given 2 times for 3 stages"));
}

#[test]
fn unknown_focus_prims_mismatched_times_and_own_inputs_are_refused() {
    let dir = TempDir::new("sbs-refuse");
    let a = write(&scene(1.0), &dir, "a.usda");
    let late = write(&scene(10.0), &dir, "late.usda");
    let out_dir = dir.sub("out");
    let png = out_dir.join("o.png");
    let (a_s, late_s, png_s) = (a.to_str().unwrap(), late.to_str().unwrap(), png.to_str().unwrap());
    let refuse = |args: &[&str], names: &[&str]| {
        let mut v = vec!["render"];
        v.extend(args);
        let r = run(&v);
        assert_eq!(r.status.code(), Some(1), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
        assert_fails(&r, &png, names, &[]);
    };
    refuse(&[a_s, "--prim", "/Root/grid", "--focus", "/Root/elbow", "-o", png_s], &["a.usda", "/Root/elbow"]);
    refuse(&[a_s, "--prim", "/Root/grid", "--focus", "/Root", "-o", png_s], &["a.usda", "/Root", "points"]);
    // Without --time each stage would be drawn at its own first sample (1 and 10): refused, naming both.
    refuse(
        &[a_s, late_s, "--prim", "/Root/grid", "-o", png_s],
        &["a.usda", "time 1", "late.usda", "time 10", "--time"],
    );
    // With --time both are read at one time.
    let ok_png = dir.path("ok.png");
    ok(&[a_s, late_s, "--prim", "/Root/grid", "--time", "2", "-o", ok_png.to_str().unwrap()].into_iter().fold(
        vec!["render"],
        |mut v, x| {
            v.push(x);
            v
        },
    ));
    // The output may be none of the inputs, the second one included (here a hard link to it); nothing is changed.
    let before = std::fs::read(&late).unwrap();
    let link = dir.path("late.png");
    std::fs::hard_link(&late, &link).unwrap();
    let r = run(&["render", a_s, late_s, "--prim", "/Root/grid", "--time", "2", "-o", link.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("input"), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(std::fs::read(&late).unwrap(), before, "the input was modified");
}
