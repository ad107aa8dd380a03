//! `compare` (tables as JSON, panel PNGs) and `render` (a mesh of a stage to PNG, its failure contract).

mod common;

use common::*;
use patchrelax_scenes::panel::{PANEL_HEIGHT, PANEL_WIDTH};
use patchrelax_usd::openusd::sdf::Value;

const SCENARIOS: [&str; 6] = ["edge_flows", "clumping", "articulation", "volume", "limb", "tube"];

/// Decode a PNG (RGBA, or a palette PNG expanded): (width, height, RGBA bytes).
fn decode(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    buf.truncate(info.buffer_size());
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf,
        png::ColorType::Rgb => buf.chunks(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect(),
        other => panic!("{}: unexpected colour type {other:?}", path.display()),
    };
    (info.width, info.height, rgba)
}

fn pixel(rgba: &[u8], width: u32, x: u32, y: u32) -> [u8; 3] {
    let at = ((y * width + x) * 4) as usize;
    [rgba[at], rgba[at + 1], rgba[at + 2]]
}

#[test]
fn compare_writes_json_with_every_scenario_and_method_row() {
    let dir = TempDir::new("compare-json");
    let json = dir.path("tables.json");
    let stdout = ok(&["compare", "--size", "small", "--json", json.to_str().unwrap()]);
    for name in SCENARIOS {
        assert!(stdout.contains(&format!("{name}: ")), "no table for {name}: {stdout}");
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).expect("valid JSON");
    assert_eq!(doc["size"], "small");
    let tables = doc["tables"].as_array().expect("tables array");
    assert_eq!(tables.len(), SCENARIOS.len());
    for (table, name) in tables.iter().zip(SCENARIOS) {
        assert_eq!(table["scenario"], name);
        let rows = table["rows"].as_array().expect("rows");
        let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
        for m in ["input", "patchrelax", "laplacian", "cotangent", "taubin", "delta mush", "corrective smooth lw"] {
            assert!(methods.contains(&m), "{name}: no {m} row in {methods:?}");
        }
        let method = rows.iter().find(|r| r["method"] == "patchrelax").unwrap();
        assert!(method["edgeError"].as_f64().is_some_and(f64::is_finite), "{method}");
        assert!(method["invertedFaces"].as_u64().is_some(), "{method}");
        assert!(method["error"].is_null(), "{method}");
    }
    // Only the JSON file: the temporary file was renamed.
    let names: Vec<_> = std::fs::read_dir(&dir.0).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("tables.json")]);
}

#[test]
fn compare_selects_scenarios_and_refuses_unknown_ones() {
    let stdout = ok(&["compare", "--scenario", "volume"]);
    assert!(stdout.contains("volume: ") && !stdout.contains("clumping: "), "{stdout}");
    let dir = TempDir::new("compare-bad");
    let json = dir.path("t.json");
    let out = run(&["compare", "--scenario", "nope", "--json", json.to_str().unwrap()]);
    assert_fails(&out, &json, &["nope", "clumping"], &[]);
}

#[test]
fn compare_writes_one_panel_per_scenario() {
    let dir = TempDir::new("compare-png");
    let panels = dir.path("panels");
    ok(&["compare", "--size", "small", "--png", panels.to_str().unwrap()]);
    let mut names: Vec<String> =
        std::fs::read_dir(&panels).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["articulation.png", "clumping.png", "edge_flows.png", "limb.png", "tube.png", "volume.png"]);
    for name in &names {
        let (w, h, _) = decode(&panels.join(name));
        assert_eq!((w, h), (PANEL_WIDTH, PANEL_HEIGHT), "{name}");
    }
}

#[test]
fn compare_doc_writes_the_page_and_one_panel_per_scenario() {
    let dir = TempDir::new("compare-doc");
    let doc = dir.path("docs");
    let stdout = ok(&["compare", "--size", "small", "--scenario", "articulation", "--doc", doc.to_str().unwrap()]);
    assert!(stdout.contains("comparison page ->"), "{stdout}");
    let md = std::fs::read_to_string(doc.join("comparison.md")).unwrap();
    assert!(md.contains("scripts/gen-comparison") && md.contains("![articulation panel](img/articulation.png)"));
    assert!(md.contains("corrective smooth lw") && md.contains("elbow"), "{md}");
    let (w, h, _) = decode(&doc.join("img/articulation.png"));
    assert_eq!((w, h), (PANEL_WIDTH, PANEL_HEIGHT));
    let names: Vec<_> = std::fs::read_dir(doc.join("img")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("articulation.png")], "no temporary files");
    // A file where the folder should be is refused before any work.
    let file = dir.path("file.md");
    std::fs::write(&file, "x").unwrap();
    let out = run(&["compare", "--doc", file.to_str().unwrap()]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--doc wants a folder"));
}

/// A Z-up scene: the test grid standing upright in the x–z plane (facing the default 3/4 view), rest at the
/// default value, noisy poses at times 1..=3, and a rest prim.
fn upright_scene() -> patchrelax_usd::authoring::Scene {
    let (counts, indices) = grid_topology(5);
    let upright = |p: &[[f32; 3]]| -> Vec<[f32; 3]> { p.iter().map(|q| [q[0], q[2], q[1]]).collect() };
    let rest = grid_rest(5);
    let samples: Vec<(f64, Vec<[f32; 3]>)> = (1..=3).map(|k| (k as f64, upright(&grid_pose(&rest, k)))).collect();
    let mut s = patchrelax_usd::authoring::Scene::new();
    s.metadata("upAxis", Value::token("Z"));
    s.def("/Root", "Xform").unwrap();
    s.mesh("/Root/grid", &counts, &indices, Some(&upright(&rest)), &samples).unwrap();
    s.mesh("/Root/rest", &counts, &indices, Some(&upright(&rest)), &[]).unwrap();
    s
}

#[test]
fn render_draws_the_mesh_in_the_middle() {
    let dir = TempDir::new("render");
    let src = write(&upright_scene(), &dir, "in.usda");
    let plain = dir.path("plain.png");
    let stdout = ok(&[
        "render",
        src.to_str().unwrap(),
        "--prim",
        "/Root/grid",
        "--frame",
        "2",
        "--width",
        "160",
        "--height",
        "120",
        "-o",
        plain.to_str().unwrap(),
    ]);
    assert!(stdout.contains("/Root/grid") && stdout.contains("time 2"), "{stdout}");
    let coloured = dir.path("coloured.png");
    ok(&[
        "render",
        src.to_str().unwrap(),
        "--prim",
        "/Root/grid",
        "--frame",
        "3",
        "--rest-prim",
        "/Root/rest",
        "--width",
        "320",
        "--height",
        "240",
        "-o",
        coloured.to_str().unwrap(),
    ]);
    for (path, size) in [(&plain, (160, 120)), (&coloured, (320, 240))] {
        let (w, h, rgba) = decode(path);
        assert_eq!((w, h), size);
        let background = pixel(&rgba, w, 0, 0);
        for (x, y) in [(w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
            assert_eq!(pixel(&rgba, w, x, y), background, "{}: corner ({x}, {y})", path.display());
        }
        // The mesh is framed in the view (above the legend strip when there is one): its middle is drawn.
        let centre_y = if path == &coloured { h * 2 / 5 } else { h / 2 };
        assert_ne!(pixel(&rgba, w, w / 2, centre_y), background, "{}: centre is background", path.display());
    }
    let names: Vec<_> = std::fs::read_dir(&dir.0).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 3, "no temporary files: {names:?}");
}

#[test]
fn render_errors_name_the_culprit_and_leave_no_file() {
    let dir = TempDir::new("render-errors");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out_dir = dir.sub("out");
    let png = out_dir.join("o.png");
    let cases: [(&[&str], &[&str]); 4] = [
        (&["--prim", "/Root/nope"], &["/Root/nope", "no such prim"]),
        (&["--prim", "/Root"], &["/Root", "not a Mesh"]),
        (&["--prim", "/Root/grid", "--rest-prim", "/Root/missing"], &["/Root/missing"]),
        (&["--prim", "/Root/grid", "--frame", "2"], &["missing.usda", "no such file"]),
    ];
    for (i, (extra, names)) in cases.iter().enumerate() {
        let input = if i == 3 { dir.path("missing.usda") } else { src.clone() };
        let mut args = vec!["render", input.to_str().unwrap()];
        args.extend(*extra);
        args.extend(["-o", png.to_str().unwrap()]);
        assert_fails(&run(&args), &png, names, &[]);
    }
}

/// `compare SHOT --prim P --rest-prim R --frames A:B`: the method and the baselines on the user's own mesh, one table
/// (and panel) per frame; the method's row is the core's result with the mesh's schema settings.
#[test]
fn compare_runs_the_baselines_on_a_mesh_of_the_users_shot() {
    let dir = TempDir::new("compare-shot");
    let src = write(&grid_scene(&[("iterations", Value::Int(7))]), &dir, "shot.usda");
    let (json, png) = (dir.path("t.json"), dir.path("cmp"));
    let stdout = ok(&[
        "compare",
        src.to_str().unwrap(),
        "--prim",
        "/Root/grid",
        "--rest-prim",
        "/Root/rest",
        "--frames",
        "2:3",
        "--json",
        json.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    for row in ["patchrelax", "laplacian", "taubin", "delta mush", "corrective smooth lw", "/Root/grid"] {
        assert!(stdout.contains(row), "{row}: {stdout}");
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let tables = doc["tables"].as_array().unwrap();
    assert_eq!(tables.iter().map(|t| t["scenario"].as_str().unwrap()).collect::<Vec<_>>(), ["grid_2", "grid_3"]);
    let rest = grid_rest(5);
    for (t, table) in [2u32, 3].iter().zip(tables) {
        assert_eq!(table["iterations"], 7);
        let row = |m: &str| table["rows"].as_array().unwrap().iter().find(|r| r["method"] == m).unwrap().clone();
        // The method's row measures the core's own result on this frame.
        let want = core(&rest, &grid_pose(&rest, *t), &patchrelax::Settings { iterations: 7, ..Default::default() });
        let edge = |p: &[[f32; 3]]| {
            let (counts, indices) = grid_topology(5);
            let st = patchrelax::Stencils::from_polygons(&counts, &indices, p.len()).unwrap();
            let widen = |q: &[[f32; 3]]| {
                q.iter().map(|v| glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect::<Vec<_>>()
            };
            patchrelax::metrics::edge_length_error(&st, &widen(p), &widen(&rest)).unwrap().mean
        };
        let got = row("patchrelax")["edgeError"].as_f64().unwrap();
        assert!((got - edge(&want)).abs() < 1e-6, "time {t}: {got} vs {}", edge(&want));
        assert!(got < row("input")["edgeError"].as_f64().unwrap());
        assert!(png.join(format!("grid_{t}.png")).is_file());
    }
    // With the default cap (a tolerance on) the baselines run a fixed 20 iterations, not the cap of 200.
    let capped = write(&grid_scene(&[]), &dir, "capped.usda");
    ok(&[
        "compare",
        capped.to_str().unwrap(),
        "--prim",
        "/Root/grid",
        "--rest-prim",
        "/Root/rest",
        "--frames",
        "2:2",
        "--json",
        json.to_str().unwrap(),
    ]);
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["tables"][0]["iterations"], 20, "{doc}");
    // Frames outside the samples, and --prim without a shot, are refused.
    let out = run(&["compare", src.to_str().unwrap(), "--prim", "/Root/grid", "--frames", "7:9"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no points samples in --frames 7:9"));
    assert_eq!(run(&["compare", "--prim", "/Root/grid"]).status.code(), Some(2));
}

/// Without --focus, `--zoom` with a rest magnifies around the face whose edges changed most (what the colours show),
/// not the middle of the bounds, and the summary line says which face.
#[test]
fn zoom_without_focus_centres_on_the_largest_edge_change() {
    let dir = TempDir::new("zoom");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let png = dir.path("z.png");
    let args = ["render", src.to_str().unwrap(), "--prim", "/Root/grid", "--time", "3", "--rest-prim", "/Root/rest"];
    let stdout = ok(&[&args[..], &["--zoom", "3", "-o", png.to_str().unwrap()]].concat());
    let (counts, indices) = grid_topology(5);
    let rest: Vec<[f64; 3]> = grid_rest(5).iter().map(|p| p.map(f64::from)).collect();
    let pose: Vec<[f64; 3]> = grid_pose(&grid_rest(5), 3).iter().map(|p| p.map(f64::from)).collect();
    let mesh = patchrelax_render::MeshRef { points: &pose, face_vertex_counts: &counts, face_vertex_indices: &indices };
    let ratios = patchrelax_render::edge_length_log_ratio(&mesh, &rest);
    // The first face of the largest change, as the command picks it.
    let face = (0..ratios.len()).fold(0, |best, f| if ratios[f].abs() > ratios[best].abs() { f } else { best });
    let corners = &indices[4 * face..4 * face + 4];
    let c: Vec<f64> = (0..3).map(|k| corners.iter().map(|&v| pose[v as usize][k]).sum::<f64>() / 4.0).collect();
    let want = format!("zoomed 3x on the largest edge change (face {face} of ");
    assert!(stdout.contains(&want), "{stdout}");
    assert!(stdout.contains(&format!("at {:.4}, {:.4}, {:.4})", c[0], c[1], c[2])), "{stdout}");
    // Without a rest there is no change to centre on: the bounds' middle, and no note.
    let plain =
        ok(&["render", src.to_str().unwrap(), "--prim", "/Root/grid", "--zoom", "3", "-o", png.to_str().unwrap()]);
    assert!(!plain.contains("zoomed"), "{plain}");
}
