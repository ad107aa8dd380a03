//! `patchrelax relax`, `info` and `core` on scenes written by openusd: what the output layer holds.

mod common;

use common::*;
use patchrelax_usd::openusd::sdf::Value;
use patchrelax_usd::openusd::usd;

fn settings(iterations: u32) -> patchrelax::Settings {
    patchrelax::Settings { iterations, ..patchrelax::Settings::default() }
}

#[test]
fn rest_prim_layout_writes_core_result_at_every_sample() {
    let dir = TempDir::new("restprim");
    let src = write(&grid_scene(&[("iterations", Value::Int(3))]), &dir, "in.usda");
    let out = dir.path("out.usda");
    let stdout = ok(&["relax".as_ref(), src.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert!(stdout.contains("1 prim") && stdout.contains("3 frames"), "{stdout}");
    let got = samples(&out, "/Root/grid", "points");
    assert_eq!(got.iter().map(|s| s.0).collect::<Vec<_>>(), vec![1.0, 2.0, 3.0]);
    let rest = grid_rest(5);
    for (t, points) in &got {
        let want = core(&rest, &grid_pose(&rest, *t as u32), &settings(3));
        assert_eq!(points, &want, "time {t}");
    }
    // Extent per sample, layer metadata, settings recorded.
    let extents = samples(&out, "/Root/grid", "extent");
    assert_eq!(extents.len(), 3);
    assert_eq!(extents[0].1[0][0], got[0].1.iter().map(|p| p[0]).fold(f32::INFINITY, f32::min));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("upAxis = \"Z\"") && text.contains("startTimeCode = 1"), "{text}");
    assert!(text.contains("patchRelax") && text.contains("iterations = 3") && text.contains(env!("CARGO_PKG_VERSION")));
    assert!(text.contains("over \"Root\"") && !text.contains("def "), "only overs: {text}");
    // The rest prim is not written.
    let stage = usd::Stage::open(out.to_str().unwrap()).unwrap();
    assert!(stage.prim("/Root/rest").attribute("points").type_name().unwrap().is_none());
}

#[test]
fn flags_override_schema_and_choose_rest() {
    let dir = TempDir::new("flags");
    let mut scene = grid_scene(&[("iterations", Value::Int(7))]);
    let rest = grid_rest(5);
    let bigger: Vec<[f32; 3]> = rest.iter().map(|p| [p[0] * 1.1, p[1] * 1.1, p[2] * 1.1]).collect();
    scene.points("/Root/grid", "primvars:rest", "point3f[]", Some(&bigger), &[]).unwrap();
    scene.property_field("/Root/grid", "primvars:rest", "interpolation", Value::token("vertex")).unwrap();
    let src = write(&scene, &dir, "in.usda");
    let s = settings(2);
    let cases = [
        (["--rest-attr", "primvars:rest"], bigger.clone()),
        (["--rest-time", "2"], grid_pose(&rest, 2)),
        (["--rest-prim", "/Root/rest"], rest.clone()),
    ];
    for (i, (flags, chosen)) in cases.iter().enumerate() {
        let out = dir.path(&format!("out{i}.usda"));
        let mut args = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--iterations", "2"];
        args.extend(flags);
        ok(&args);
        for (t, points) in samples(&out, "/Root/grid", "points") {
            let want = core(chosen, &grid_pose(&rest, t as u32), &s);
            assert_eq!(points, want, "{flags:?} time {t}");
        }
    }
    // Modeling mode: each frame is its own rest.
    let out = dir.path("current.usda");
    ok(&[
        "relax",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--rest-current",
        "--alpha",
        "0",
        "--iterations",
        "2",
    ]);
    // Modeling mode's fallbacks (`schema::MODELING`): no tolerance stop, the pass band and the layout prefilter.
    let m = patchrelax_usd::schema::MODELING;
    let s0 = patchrelax::Settings { alpha: 0.0, tolerance: None, pass_band: m.pass_band, ..s };
    let r0 = patchrelax::RestSettings { layout_prefilter: m.layout_prefilter, ..Default::default() };
    for (t, points) in samples(&out, "/Root/grid", "points") {
        let pose = grid_pose(&rest, t as u32);
        assert_eq!(points, core_with(&pose, &pose, &r0, &s0));
    }
}

#[test]
fn frames_range_relaxes_inside_and_copies_outside() {
    let dir = TempDir::new("frames");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("out.usda");
    let report = dir.path("r.json");
    ok(&[
        "relax",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--frames",
        "2:3",
        "--report",
        report.to_str().unwrap(),
    ]);
    let rest = grid_rest(5);
    let got = samples(&out, "/Root/grid", "points");
    assert_eq!(got.len(), 3);
    assert_eq!(got[0].1, grid_pose(&rest, 1), "outside the range: copied");
    assert_eq!(got[1].1, core(&rest, &grid_pose(&rest, 2), &settings(20)));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["prims"][0]["frames"], serde_json::json!([2.0, 3.0]));
    assert_eq!(json["prims"][0]["copiedFrames"], serde_json::json!([1.0]));
    assert_eq!(json["prims"][0]["stats"].as_array().unwrap().len(), 2);
}

#[test]
fn preview_sublayers_output_over_input_relatively() {
    let dir = TempDir::new("preview");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let sub = dir.sub("view");
    let out = dir.path("out.usda");
    let preview = sub.join("p.usda");
    ok(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--preview", preview.to_str().unwrap()]);
    let text = std::fs::read_to_string(&preview).unwrap();
    assert!(text.contains("subLayers = [@../out.usda@, @../in.usda@]"), "{text}");
    // The composed preview shows the relaxed points.
    let composed = samples(&preview, "/Root/grid", "points");
    assert_eq!(composed, samples(&out, "/Root/grid", "points"));
}

#[test]
fn authored_normals_are_recomputed_per_interpolation() {
    let dir = TempDir::new("normals");
    let mut scene = grid_scene(&[]);
    let stale = vec![[1.0f32, 0.0, 0.0]; 16 * 4];
    scene.points("/Root/grid", "normals", "normal3f[]", Some(&stale), &[]).unwrap();
    scene.property_field("/Root/grid", "normals", "interpolation", Value::token("faceVarying")).unwrap();
    let src = write(&scene, &dir, "in.usda");
    let out = dir.path("out.usda");
    ok(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let normals = samples(&out, "/Root/grid", "normals");
    assert_eq!(normals.len(), 3);
    for (_, n) in normals {
        assert_eq!(n.len(), 64);
        assert!(n.iter().all(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 1.0).abs() < 1e-5));
        // All stale values are equal, so all corners form one smoothing group whose normal is the mean face normal
        // of the bent sheet (z ≈ 0.5 at frame 3); the stale +x has z = 0.
        let z = n.iter().map(|v| v[2]).fold(f32::MIN, f32::max);
        assert!(z > 0.3, "normals follow the surface, not the stale +x (largest z {z})");
    }
}

#[test]
fn default_points_written_as_default() {
    let dir = TempDir::new("default");
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let mut scene = patchrelax_usd::authoring::Scene::new();
    scene.mesh("/M", &counts, &indices, Some(&grid_pose(&rest, 3)), &[]).unwrap();
    let src = write(&scene, &dir, "in.usda");
    let out = dir.path("out.usda");
    ok(&[
        "relax",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--prim",
        "/M",
        "--rest-current",
        "--alpha",
        "0",
    ]);
    let stage = usd::Stage::open(out.to_str().unwrap()).unwrap();
    let attr = stage.prim("/M").attribute("points");
    assert!(attr.time_sample_times().unwrap().is_empty());
    let pose = grid_pose(&rest, 3);
    let m = patchrelax_usd::schema::MODELING;
    let s = patchrelax::Settings {
        alpha: 0.0,
        iterations: m.iterations,
        tolerance: None,
        pass_band: m.pass_band,
        ..Default::default()
    };
    let r = patchrelax::RestSettings { layout_prefilter: m.layout_prefilter, ..Default::default() };
    let want = core_with(&pose, &pose, &r, &s);
    assert_eq!(attr.get::<Vec<[f32; 3]>>().unwrap().unwrap(), want);
}

#[test]
fn info_lists_meshes_counts_times_and_settings() {
    let dir = TempDir::new("info");
    let src = write(&grid_scene(&[("iterations", Value::Int(9))]), &dir, "in.usda");
    let stdout = ok(&["info", src.to_str().unwrap()]);
    for s in ["/Root/grid", "/Root/rest", "25 points", "1, 2, 3", "iterations 9", "restPrim", "PatchRelaxAPI"] {
        assert!(stdout.contains(s), "{s} missing from:\n{stdout}");
    }
}

#[test]
fn core_subcommand_matches_library() {
    let dir = TempDir::new("core");
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let pose = grid_pose(&rest, 2);
    let input = dir.path("in.json");
    let doc = serde_json::json!({
        "faceVertexCounts": counts, "faceVertexIndices": indices, "rest": rest, "pose": pose,
        "settings": {"iterations": 5, "alpha": 1.0, "surfaceBlend": 0.0, "step": 0.5, "pinBoundary": false,
                     "rotationMode": "frames", "mask": null}
    });
    std::fs::write(&input, doc.to_string()).unwrap();
    let out = dir.path("out.json");
    ok(&["core", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let got: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let got: Vec<[f32; 3]> = serde_json::from_value(got["points"].clone()).unwrap();
    assert_eq!(got, core(&rest, &pose, &settings(5)));
}

#[test]
fn threads_do_not_change_result() {
    let dir = TempDir::new("threads");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let (a, b) = (dir.path("a.usda"), dir.path("b.usda"));
    ok(&["relax", src.to_str().unwrap(), "-o", a.to_str().unwrap(), "--threads", "1"]);
    ok(&["relax", src.to_str().unwrap(), "-o", b.to_str().unwrap(), "--threads", "2"]);
    assert_eq!(samples(&a, "/Root/grid", "points"), samples(&b, "/Root/grid", "points"));
}

#[test]
fn literal_flag_runs_the_talks_method_and_is_recorded() {
    let dir = TempDir::new("literal");
    let src = write(&grid_scene(&[("iterations", Value::Int(4))]), &dir, "in.usda");
    let (stable, literal) = (dir.path("stable.usda"), dir.path("literal.usda"));
    ok(&["relax", src.to_str().unwrap(), "-o", stable.to_str().unwrap()]);
    ok(&["relax", src.to_str().unwrap(), "-o", literal.to_str().unwrap(), "--literal"]);
    let rest = grid_rest(5);
    let want_literal = patchrelax::Settings { iterations: 4, ..patchrelax::Settings::literal() };
    for ((t, got_stable), (_, got_literal)) in
        samples(&stable, "/Root/grid", "points").iter().zip(samples(&literal, "/Root/grid", "points").iter())
    {
        let pose = grid_pose(&rest, *t as u32);
        assert_eq!(got_stable, &core(&rest, &pose, &settings(4)), "time {t}");
        assert_eq!(
            got_literal,
            &core_with(&rest, &pose, &patchrelax::RestSettings::literal(), &want_literal),
            "time {t}"
        );
    }
    // The grid's boundary stars take the mirrored weights by default, so the two methods differ there.
    assert_ne!(samples(&stable, "/Root/grid", "points"), samples(&literal, "/Root/grid", "points"));
    let text = std::fs::read_to_string(&literal).unwrap();
    assert!(text.contains("literal = 1") || text.contains("literal = true"), "{text}");
}

#[test]
fn version_names_the_version_and_the_commit_it_was_built_from() {
    let out = ok(&["--version"]);
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some(concat!("patchrelax ", env!("CARGO_PKG_VERSION"))), "{out}");
    let head = std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned());
    match head {
        Some(head) => assert_eq!(lines.next(), Some(format!("commit {head}").as_str()), "{out}"),
        None => eprintln!("commit line not checked: no git, or the source is not a git checkout"),
    }
    // The SIMD level the core picked at run time, the same as the library reports in this process.
    let simd = out.lines().last().unwrap_or_default();
    assert_eq!(simd, format!("simd {} (block kernels, chosen at run time)", patchrelax::simd_level()), "{out}");
    assert!(
        ["avx512", "avx2+fma", "fma", "neon", "portable", "none"]
            .iter()
            .any(|l| simd.starts_with(&format!("simd {l} ")))
    );
    assert_eq!(ok(&["-V"]).trim(), concat!("patchrelax ", env!("CARGO_PKG_VERSION")));
}

#[test]
fn acceleration_and_max_face_turn_reach_the_core_and_a_bad_turn_is_refused() {
    let dir = TempDir::new("issue12");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("out.usda");
    let report = dir.path("report.json");
    let flags =
        ["--iterations", "6", "--tolerance", "0", "--acceleration", "nesterov", "--max-face-turn", "60", "--report"];
    let mut args = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend(flags);
    args.push(report.to_str().unwrap());
    ok(&args);
    let rest = grid_rest(5);
    let want = patchrelax::Settings {
        acceleration: patchrelax::Acceleration::Nesterov,
        max_face_turn: Some(60.0),
        tolerance: None,
        ..settings(6)
    };
    let plain = patchrelax::Settings { acceleration: patchrelax::Acceleration::Off, tolerance: None, ..settings(6) };
    for (t, points) in samples(&out, "/Root/grid", "points") {
        assert_eq!(points, core(&rest, &grid_pose(&rest, t as u32), &want), "time {t}");
        assert_ne!(points, core(&rest, &grid_pose(&rest, t as u32), &plain), "time {t}: flags ignored");
    }
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let prim = &json["prims"][0];
    assert_eq!(
        (&prim["settings"]["acceleration"], &prim["settings"]["maxFaceTurn"]),
        (&"nesterov".into(), &60.0.into())
    );
    let per_frame: Vec<&serde_json::Value> =
        prim["stats"].as_array().unwrap().iter().map(|f| &f["iterations"]).collect();
    assert!(per_frame.len() == 3 && per_frame.iter().all(|k| **k == 6), "iterations per frame: {per_frame:?}");
    let bad = dir.path("bad.usda");
    let out = run(&["relax", src.to_str().unwrap(), "-o", bad.to_str().unwrap(), "--max-face-turn", "-30"]);
    assert_fails(&out, &bad, &["maxFaceTurn"], &["in.usda", "out.usda", "report.json"]);
}
