//! What a studio trial found inconsistent at the command line: a `-inf` value for a setting, the frame count of the
//! summary, `--live --clip`, the report of a failed run, `core`'s settings keys, progress lines in logs, `render` on
//! a layer of overrides, and the mask's meaning (`--mask-mode`, `patchRelax:maskMode`).

mod common;

use common::*;
use patchrelax_usd::authoring::Scene;
use patchrelax_usd::openusd::sdf::Value;

fn settings(iterations: u32) -> patchrelax::Settings {
    patchrelax::Settings { iterations, ..patchrelax::Settings::default() }
}

/// `relax` of `src` into `out` with `extra` flags.
fn relax(src: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend(extra);
    run(&args)
}

#[test]
fn minus_infinity_reaches_the_range_check_instead_of_being_read_as_a_flag() {
    let dir = TempDir::new("inf");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    for (flag, name) in [("--surface-blend", "surfaceBlend"), ("--alpha", "alpha"), ("--pass-band", "passBand")] {
        let out = dir.path("o.usda");
        let r = relax(&src, &out, &[flag, "-inf"]);
        assert_eq!(r.status.code(), Some(1), "{flag}: {}", String::from_utf8_lossy(&r.stderr));
        assert_fails(&r, &out, &[name, "-inf", "/Root/grid"], &["in.usda"]);
    }
}

/// The grid scene with a second mesh of the same three frames.
fn two_meshes() -> Scene {
    let mut scene = grid_scene(&[]);
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let samples: Vec<(f64, Vec<[f32; 3]>)> = (1..=3).map(|k| (k as f64, grid_pose(&rest, k + 1))).collect();
    scene.mesh("/Root/other", &counts, &indices, None, &samples).unwrap();
    scene.patch_relax("/Root/other", &[], Some("/Root/rest")).unwrap();
    scene
}

#[test]
fn the_summary_counts_the_frames_of_the_shot_not_of_every_mesh() {
    let dir = TempDir::new("frames");
    let src = write(&two_meshes(), &dir, "in.usda");
    let out = dir.path("o.usda");
    let report = dir.path("r.json");
    let stdout =
        ok(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--report", report.to_str().unwrap()]);
    assert!(stdout.contains("relaxed 2 prims, 3 frames, 50 vertices (150 vertex-frames)"), "{stdout}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!((&json["totals"]["frames"], &json["totals"]["primFrames"]), (&3.into(), &6.into()));
}

#[test]
fn live_with_clip_is_refused() {
    let dir = TempDir::new("liveclip");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("o.patchrelax");
    let r = relax(&src, &out, &["--live", "--clip", "--frames", "1:2"]);
    assert_eq!(r.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(stderr.contains("--live") && stderr.contains("--clip"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn a_failed_run_still_writes_its_report() {
    let dir = TempDir::new("failreport");
    let src = write(&grid_scene(&[("alpha", Value::Double(3.0))]), &dir, "in.usda");
    let (out, report) = (dir.path("o.usda"), dir.path("r.json"));
    let r = relax(&src, &out, &["--report", report.to_str().unwrap()]);
    assert_fails(&r, &out, &["/Root/grid", "alpha", "[0, 1]"], &["in.usda", "r.json"]);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let error = json["error"].as_str().unwrap();
    assert!(error.contains("/Root/grid") && error.contains("alpha"), "{error}");
    assert_eq!(json["prims"].as_array().unwrap().len(), 0);
    // A run that works records no error.
    let r = relax(&src, &out, &["--report", report.to_str().unwrap(), "--alpha", "1"]);
    assert!(r.status.success());
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(json["error"].is_null());
}

#[test]
fn core_refuses_unknown_settings_keys() {
    let dir = TempDir::new("corekeys");
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let case = |settings: serde_json::Value| {
        serde_json::json!({"faceVertexCounts": counts, "faceVertexIndices": indices, "rest": rest,
                           "pose": grid_pose(&rest, 2), "settings": settings})
    };
    let src = dir.path("case.json");
    let out = dir.path("o.json");
    std::fs::write(&src, case(serde_json::json!({"iteratons": 3})).to_string()).unwrap();
    let r = run(&["core", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_fails(&r, &out, &["case.json", "iteratons", "iterations"], &["case.json"]);
    // Every name of the core's settings is accepted, the rest settings' too.
    let known = serde_json::json!({"iterations": 3, "rotationMode": "fit", "boundaryWeights": "mirrored",
                                   "maskMode": "step", "maxFaceTurn": null, "layoutPrefilter": 0});
    std::fs::write(&src, case(known).to_string()).unwrap();
    ok(&["core", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
}

#[test]
fn progress_lines_reach_a_log_every_n_frames() {
    let dir = TempDir::new("progress");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("o.usda");
    let r = relax(&src, &out, &["--progress-every", "1"]);
    assert!(r.status.success());
    let stderr = String::from_utf8_lossy(&r.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 3, "{stderr}");
    assert!(lines.iter().all(|l| l.contains("/Root/grid") && l.contains("frames/s")), "{stderr}");
    assert!(lines[2].contains("frame 3/3"), "{stderr}");
    // The default (a line every 100 frames) says nothing on a short run.
    let r = relax(&src, &dir.path("p.usda"), &[]);
    assert!(r.status.success() && r.stderr.is_empty(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn render_of_a_layer_of_overrides_points_to_the_preview() {
    let dir = TempDir::new("renderovers");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("o.usda");
    assert!(relax(&src, &out, &[]).status.success());
    let png = dir.path("x.png");
    let r = run(&["render", out.to_str().unwrap(), "--prim", "/Root/grid", "-o", png.to_str().unwrap()]);
    assert_fails(&r, &png, &["o.usda", "/Root/grid", "not a Mesh", "--preview"], &["in.usda", "o.usda"]);
}

/// The grid scene with a vertex mask primvar `m` of `value` everywhere and the `mask_mode` token, if any.
fn masked_scene(value: f32, mask_mode: Option<&str>) -> Scene {
    let mut settings = vec![("iterations", Value::Int(8)), ("maskPrimvar", Value::token("m"))];
    if let Some(m) = mask_mode {
        settings.push(("maskMode", Value::token(m)));
    }
    let mut scene = grid_scene(&settings);
    scene.attr("/Root/grid", "primvars:m", "float[]", Value::FloatVec(vec![value; 25]), false).unwrap();
    scene.property_field("/Root/grid", "primvars:m", "interpolation", Value::token("vertex")).unwrap();
    scene
}

#[test]
fn the_mask_means_the_fraction_of_the_effect_unless_step_is_asked() {
    let dir = TempDir::new("maskmode");
    let rest = grid_rest(5);
    let masked = |mask_mode| patchrelax::Settings { mask: Some(vec![0.5; 25]), mask_mode, ..settings(8) };
    let (blend, step) = (masked(patchrelax::MaskMode::Blend), masked(patchrelax::MaskMode::Step));
    let cases: [(Option<&str>, &[&str], &patchrelax::Settings); 4] = [
        (None, &[], &blend),
        (Some("step"), &[], &step),
        (None, &["--mask-mode", "step"], &step),
        (Some("step"), &["--mask-mode", "blend"], &blend),
    ];
    for (i, (schema, flags, want)) in cases.iter().enumerate() {
        let src = write(&masked_scene(0.5, *schema), &dir, &format!("in{i}.usda"));
        let out = dir.path(&format!("o{i}.usda"));
        assert!(relax(&src, &out, flags).status.success());
        for (t, points) in samples(&out, "/Root/grid", "points") {
            let pose = grid_pose(&rest, t as u32);
            assert_eq!(points, core(&rest, &pose, want), "{schema:?} {flags:?} time {t}");
            // Blend: exactly half of the unmasked motion (to float32 rounding).
            if want.mask_mode == patchrelax::MaskMode::Blend {
                let full = core(&rest, &pose, &settings(8));
                for ((p, q), f) in points.iter().zip(&pose).zip(&full) {
                    (0..3).for_each(|k| assert!((p[k] - (q[k] + 0.5 * (f[k] - q[k]))).abs() < 1e-5));
                }
            }
        }
    }
    let src = write(&masked_scene(0.5, Some("scale")), &dir, "bad.usda");
    let out = dir.sub("bad").join("o.usda");
    let r = relax(&src, &out, &[]);
    assert_fails(&r, &out, &["patchRelax:maskMode", "scale", "\"blend\", \"step\""], &[]);
}

#[test]
fn a_prim_name_that_is_not_an_identifier_is_named_not_an_internal_error() {
    let dir = TempDir::new("badname");
    let good = write(&grid_scene(&[]), &dir, "good.usda");
    let text = std::fs::read_to_string(&good).unwrap();
    assert!(text.contains("def Mesh \"grid\""), "{text}");
    let src = dir.path("in.usda");
    std::fs::write(&src, text.replace("def Mesh \"grid\"", "def Mesh \"gr id\"")).unwrap();
    for extra in [&[][..], &["--prim", "/Root/gr id"][..]] {
        let out = dir.path("o.usdc");
        let r = relax(&src, &out, extra);
        assert_eq!(r.status.code(), Some(1));
        assert_fails(
            &r,
            &out,
            &["in.usda", "/Root/gr id", "\"gr id\" is not a USD identifier"],
            &["in.usda", "good.usda"],
        );
        assert!(!String::from_utf8_lossy(&r.stderr).contains("internal error"));
    }
}

#[test]
fn info_notices_a_rest_of_another_topology() {
    let dir = TempDir::new("infotopo");
    let (counts, indices) = grid_topology(5);
    let mut scene = grid_scene(&[]);
    // The rest prim's faces start at another corner: the same points, another topology.
    let turned: Vec<i32> = indices.chunks(4).flat_map(|q| [q[1], q[2], q[3], q[0]]).collect();
    scene.mesh("/Root/rest", &counts, &turned, Some(&grid_rest(5)), &[]).unwrap();
    let src = write(&scene, &dir, "in.usda");
    let text = ok(&["info", src.to_str().unwrap()]);
    let line = text.lines().find(|l| l.contains("rest refused")).unwrap_or_else(|| panic!("{text}"));
    assert!(line.contains("/Root/rest") && line.contains("different topology"), "{line}");
    let json: serde_json::Value = serde_json::from_str(&ok(&["info", src.to_str().unwrap(), "--json"])).unwrap();
    let grid = json["meshes"].as_array().unwrap().iter().find(|m| m["path"] == "/Root/grid").unwrap();
    assert!(grid["restError"].as_str().unwrap().contains("different topology"));
    // relax refuses what info reported.
    let out = dir.path("o.usda");
    assert_fails(&relax(&src, &out, &[]), &out, &["different topology"], &["in.usda"]);
    // A usable rest reports nothing.
    let good = write(&grid_scene(&[]), &dir, "good.usda");
    assert!(!ok(&["info", good.to_str().unwrap()]).contains("rest refused"));
}

#[test]
fn a_nan_in_the_inputs_custom_layer_data_does_not_block_a_usdc_output() {
    let dir = TempDir::new("nanmeta");
    let mut scene = grid_scene(&[]);
    let custom = [("gain".to_owned(), Value::Double(f64::NAN)), ("shot".to_owned(), Value::String("s010".into()))];
    scene.metadata("customLayerData", Value::Dictionary(custom.into_iter().collect()));
    let src = write(&scene, &dir, "in.usdc");
    for name in ["o.usdc", "o.usda"] {
        let out = dir.path(name);
        let r = relax(&src, &out, &[]);
        assert!(r.status.success(), "{name}: {}", String::from_utf8_lossy(&r.stderr));
        let stage = patchrelax_usd::openusd::usd::Stage::open(out.to_str().unwrap()).unwrap();
        drop(stage);
    }
    let text = std::fs::read_to_string(dir.path("o.usda")).unwrap();
    assert!(text.contains("double gain = nan"), "{text}");
}

#[test]
fn a_preview_of_a_layer_without_a_time_range_gets_the_range_of_the_frames() {
    let dir = TempDir::new("previewrange");
    // The shot (with its range) sublayered by a small layer that only applies the schema, as a first shot does.
    write(&grid_scene(&[]), &dir, "shot.usda");
    let setup = dir.path("setup.usda");
    std::fs::write(
        &setup,
        "#usda 1.0\n(\n    subLayers = [@./shot.usda@]\n)\n\nover \"Root\"\n{\n    over \"grid\"\n    {\n        \
         uniform int patchRelax:iterations = 5\n    }\n}\n",
    )
    .unwrap();
    let (out, preview) = (dir.path("o.usdc"), dir.path("view.usda"));
    assert!(relax(&setup, &out, &["--preview", preview.to_str().unwrap()]).status.success());
    let text = std::fs::read_to_string(&preview).unwrap();
    assert!(text.contains("startTimeCode = 1") && text.contains("endTimeCode = 3"), "{text}");
    // An authored range is kept as it is.
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    assert!(relax(&src, &out, &["--preview", preview.to_str().unwrap(), "--frames", "2:3"]).status.success());
    let text = std::fs::read_to_string(&preview).unwrap();
    assert!(text.contains("startTimeCode = 1") && text.contains("endTimeCode = 3"), "{text}");
}
