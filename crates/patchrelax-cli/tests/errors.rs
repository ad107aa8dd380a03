//! Bad input and bad destinations: a one-line reason naming the file, prim or frame, a non-zero exit, and no
//! output file (nor temporary file) left behind.

mod common;

use common::*;
use patchrelax_usd::authoring::Scene;
use patchrelax_usd::openusd::sdf::Value;
use std::path::Path;

/// `relax SRC -o DIR/out/o.usda EXTRA…` into a fresh, empty output folder; checks the failure contract.
fn fails(dir: &TempDir, src: &Path, extra: &[&str], names: &[&str]) {
    let out_dir = dir.sub("out");
    let out = out_dir.join("o.usda");
    let mut args = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend(extra);
    assert_fails(&run(&args), &out, names, &[]);
}

#[test]
fn missing_input_file() {
    let dir = TempDir::new("missing");
    fails(&dir, &dir.path("nope.usda"), &[], &["nope.usda", "no such file"]);
}

#[test]
fn input_is_a_folder() {
    let dir = TempDir::new("folder");
    let src = dir.sub("scene.usda");
    fails(&dir, &src, &[], &["scene.usda"]);
}

#[test]
fn unreadable_input_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new("unreadable");
    let src = write(&grid_scene(&[]), &dir, "locked.usda");
    std::fs::set_permissions(&src, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::read(&src).is_ok() {
        // Root reads whatever the permissions say; a write-only /proc file (reading it fails with EINVAL) is
        // unreadable for root too.
        std::fs::remove_file(&src).unwrap();
        std::os::unix::fs::symlink("/proc/self/clear_refs", &src).unwrap();
        assert!(std::fs::read(&src).is_err(), "/proc/self/clear_refs is readable here: no unreadable file to test");
        eprintln!("root: testing an unreadable input through a symlink to /proc/self/clear_refs");
    }
    fails(&dir, &src, &[], &["locked.usda", "cannot read"]);
}

#[test]
fn corrupt_usda_and_usdc_layers() {
    let dir = TempDir::new("corrupt");
    let usda = dir.path("broken.usda");
    std::fs::write(&usda, "#usda 1.0\ndef Mesh \"m\" {\n    point3f[] points = [(1, 2, \n").unwrap();
    fails(&dir, &usda, &[], &["broken.usda"]);
    let usdc = dir.path("broken.usdc");
    let mut bytes = b"PXR-USDC".to_vec();
    bytes.extend((0..1024).map(|i| (i % 256) as u8));
    std::fs::write(&usdc, bytes).unwrap();
    let dir2 = TempDir::new("corrupt2");
    fails(&dir2, &usdc, &[], &["broken.usdc"]);
}

#[test]
fn deeply_nested_usda_is_refused_not_a_stack_overflow() {
    // 10,000 nested prims (or dictionaries) overflowed openusd's recursive parser and aborted the process.
    let dir = TempDir::new("nesting");
    let prims = dir.path("prims.usda");
    std::fs::write(&prims, format!("#usda 1.0\n{}{}", "def Xform \"a\" {\n".repeat(10_000), "}\n".repeat(10_000)))
        .unwrap();
    fails(&dir, &prims, &[], &["prims.usda", "nests deeper than 256 levels at line 258"]);
    // The same through a reference: the referenced layer is named.
    let deep = dir.path("deep.usda");
    let dict = format!("{}{{}}{}", "{ dictionary d = ".repeat(10_000), " }".repeat(10_000));
    std::fs::write(&deep, format!("#usda 1.0\n(\n    customLayerData = {dict}\n)\ndef Xform \"a\" {{}}\n")).unwrap();
    let top = dir.path("top.usda");
    std::fs::write(&top, "#usda 1.0\ndef Xform \"top\" (references = @./deep.usda@</a>) {}\n").unwrap();
    fails(&dir, &top, &[], &["deep.usda", "nests deeper than 256 levels at line 3"]);
}

#[test]
fn missing_reference_is_a_composition_error() {
    let dir = TempDir::new("badref");
    let mut scene = grid_scene(&[]);
    scene.reference("/Root/Extra", "./gone.usda", "", 0.0, 1.0).unwrap();
    let src = write(&scene, &dir, "in.usda");
    fails(&dir, &src, &[], &["in.usda", "gone.usda"]);
}

#[test]
fn unknown_prim() {
    let dir = TempDir::new("unknown");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    fails(&dir, &src, &["--prim", "/Root/nope"], &["in.usda", "/Root/nope", "no such prim"]);
}

#[test]
fn prim_that_is_not_a_mesh() {
    let dir = TempDir::new("notmesh");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    fails(&dir, &src, &["--prim", "/Root"], &["/Root", "Xform", "not a Mesh"]);
}

#[test]
fn no_api_meshes_lists_meshes_found() {
    let dir = TempDir::new("noapi");
    let (counts, indices) = grid_topology(5);
    let mut scene = Scene::new();
    scene.mesh("/A/one", &counts, &indices, Some(&grid_rest(5)), &[]).unwrap();
    scene.mesh("/B/two", &counts, &indices, Some(&grid_rest(5)), &[]).unwrap();
    let src = write(&scene, &dir, "plain.usda");
    fails(&dir, &src, &[], &["PatchRelaxAPI", "/A/one", "/B/two"]);
}

#[test]
fn rest_point_count_mismatch() {
    let dir = TempDir::new("restcount");
    let mut scene = grid_scene(&[]);
    let (counts, indices) = grid_topology(3);
    scene.mesh("/Root/small", &counts, &indices, Some(&grid_rest(3)), &[]).unwrap();
    scene.rel("/Root/grid", "patchRelax:restPrim", &["/Root/small"]).unwrap();
    let src = write(&scene, &dir, "in.usda");
    fails(&dir, &src, &[], &["/Root/grid", "/Root/small"]);
    // Same by flag, with a rest prim without topology of its own.
    let dir2 = TempDir::new("restcount2");
    let mut scene = grid_scene(&[]);
    scene.def("/Root/cloud", "Points").unwrap();
    scene.points("/Root/cloud", "points", "point3f[]", Some(&grid_rest(3)), &[]).unwrap();
    let src = write(&scene, &dir2, "in.usda");
    fails(&dir2, &src, &["--rest-prim", "/Root/cloud"], &["/Root/grid", "9 points", "25"]);
}

#[test]
fn rest_prim_layout_without_target() {
    let dir = TempDir::new("notarget");
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let mut scene = Scene::new();
    scene.mesh("/M", &counts, &indices, None, &[(1.0, grid_pose(&rest, 1))]).unwrap();
    scene.patch_relax("/M", &[], None).unwrap();
    let src = write(&scene, &dir, "in.usda");
    fails(&dir, &src, &[], &["/M", "restPrim", "--rest-prim"]);
}

#[test]
fn current_layout_with_alpha_one_is_refused() {
    let dir = TempDir::new("identity");
    let src = write(&grid_scene(&[("layout", Value::token("current"))]), &dir, "in.usda");
    fails(&dir, &src, &[], &["/Root/grid", "identity", "--alpha 0"]);
    let dir2 = TempDir::new("identity2");
    let src = write(&grid_scene(&[]), &dir2, "in.usda");
    fails(&dir2, &src, &["--rest-current"], &["identity", "--alpha 0"]);
}

#[test]
fn nan_points_name_prim_and_frame() {
    let dir = TempDir::new("nan");
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let mut bad = grid_pose(&rest, 2);
    bad[7][1] = f32::NAN;
    let mut scene = Scene::new();
    scene.def("/Root", "Xform").unwrap();
    let samples = vec![(101.0, grid_pose(&rest, 1)), (102.0, bad), (103.0, grid_pose(&rest, 3))];
    scene.mesh("/Root/grid", &counts, &indices, None, &samples).unwrap();
    scene.mesh("/Root/rest", &counts, &indices, Some(&rest), &[]).unwrap();
    scene.patch_relax("/Root/grid", &[], Some("/Root/rest")).unwrap();
    let src = write(&scene, &dir, "nan.usda");
    fails(&dir, &src, &[], &["nan.usda", "/Root/grid", "102", "point 7"]);
}

#[test]
fn bad_schema_setting_names_attribute() {
    let dir = TempDir::new("badsetting");
    let src = write(&grid_scene(&[("rotationMode", Value::token("spin"))]), &dir, "in.usda");
    fails(&dir, &src, &[], &["/Root/grid", "patchRelax:rotationMode", "spin"]);
    let dir2 = TempDir::new("badstep");
    let src = write(&grid_scene(&[]), &dir2, "in.usda");
    fails(&dir2, &src, &["--step", "2"], &["/Root/grid", "step"]);
}

#[test]
fn frames_range_without_samples() {
    let dir = TempDir::new("norange");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    fails(&dir, &src, &["--frames", "10:20"], &["/Root/grid", "10:20"]);
}

#[test]
fn usdz_output_refused() {
    let dir = TempDir::new("usdz");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.sub("out").join("o.usdz");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_fails(&r, &out, &["o.usdz", "zip", ".usdc"], &[]);
}

/// `.usdc` and `.usd` outputs are crate files that openusd reads back with the same points as the `.usda` one
/// (Pixar's reading is checked in tests/python/test_usdc.py).
#[test]
fn usdc_and_usd_outputs_are_crate_files_with_the_usda_values() {
    let dir = TempDir::new("usdc");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out_dir = dir.sub("out");
    let mut points = Vec::new();
    for name in ["o.usda", "o.usdc", "o.usd"] {
        let out = out_dir.join(name);
        let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(r.status.success(), "{name}: {}", String::from_utf8_lossy(&r.stderr));
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(bytes.starts_with(b"PXR-USDC"), name != "o.usda", "{name}");
        let stage = patchrelax_usd::openusd::usd::Stage::open(out.to_str().unwrap()).unwrap();
        let attr = stage.prim("/Root/grid").attribute("points");
        let query = attr.query();
        let at = |t: f64| query.get_at::<Value>(patchrelax_usd::openusd::usd::TimeCode::new(t)).unwrap();
        points.push((attr.time_sample_times().unwrap(), at(1.0), at(3.0)));
    }
    assert!(points[0].1.is_some() && points[0].0.len() == 3, "{points:?}");
    assert_eq!(points[0], points[1]);
    assert_eq!(points[0], points[2]);
}

#[test]
fn output_equal_to_input_refused() {
    let dir = TempDir::new("same");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let before = std::fs::read(&src).unwrap();
    dir.sub("sub");
    for out in [src.clone(), dir.path("sub/../in.usda")] {
        let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(!r.status.success());
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(stderr.contains("in.usda") && stderr.contains("input"), "{stderr}");
        assert_eq!(std::fs::read(&src).unwrap(), before);
    }
    assert_eq!(std::fs::read_dir(&dir.0).unwrap().count(), 2, "only in.usda and sub/");
}

#[test]
fn output_over_a_referenced_layer_refused() {
    let dir = TempDir::new("overref");
    let asset = write(&grid_scene(&[]), &dir, "asset.usda");
    let mut shot = Scene::new();
    shot.reference("/Shot", "./asset.usda", "/Root", 0.0, 1.0).unwrap();
    let src = write(&shot, &dir, "shot.usda");
    let before = std::fs::read(&asset).unwrap();
    let r = run(&["relax", src.to_str().unwrap(), "-o", asset.to_str().unwrap()]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("asset.usda"));
    assert_eq!(std::fs::read(&asset).unwrap(), before);
}

#[test]
fn output_folder_missing() {
    let dir = TempDir::new("nofolder");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("missing/o.usda");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_fails(&r, &out, &["missing", "does not exist"], &[]);
    assert!(!dir.path("missing").exists());
}

/// A folder no one may create files in, with what makes it so: mode 555 (not root); as root, the immutable
/// attribute (needs CAP_LINUX_IMMUTABLE), else /sys (sysfs refuses new files, and containers mount it read-only).
fn read_only_folder(dir: &TempDir) -> Option<(std::path::PathBuf, &'static str)> {
    use std::os::unix::fs::PermissionsExt;
    let ro = dir.sub("ro");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let probe = ro.join("probe");
    if std::fs::write(&probe, b"").is_err() {
        return Some((ro, "mode 555"));
    }
    let _ = std::fs::remove_file(&probe);
    let chattr = std::process::Command::new("chattr").arg("+i").arg(&ro).output();
    if chattr.is_ok_and(|o| o.status.success()) {
        if std::fs::write(&probe, b"").is_err() {
            return Some((ro, "chattr +i"));
        }
        let _ = std::fs::remove_file(&probe);
        let _ = std::process::Command::new("chattr").arg("-i").arg(&ro).output();
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    let sys = std::path::PathBuf::from("/sys");
    (sys.is_dir() && std::fs::write(sys.join(".patchrelax-probe"), b"").is_err()).then_some((sys, "/sys"))
}

#[test]
fn output_folder_read_only() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new("readonly");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let Some((ro, how)) = read_only_folder(&dir) else {
        eprintln!("SKIPPED output_folder_read_only: root without chattr and without /sys; no folder is read-only");
        return;
    };
    eprintln!("read-only folder {} ({how})", ro.display());
    let out = ro.join(format!("o-{}.usda", std::process::id()));
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    if how == "chattr +i" {
        let _ = std::process::Command::new("chattr").arg("-i").arg(&ro).output();
    }
    if ro.starts_with(&dir.0) {
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert_fails(&r, &out, &["o-", "cannot write"], &[]);
    } else {
        // /sys: check the contract without listing the folder.
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && stderr.lines().count() == 1 && stderr.contains("cannot write"), "{stderr}");
        assert!(!out.exists());
    }
}

#[test]
fn failing_preview_leaves_no_output() {
    let dir = TempDir::new("badpreview");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out_dir = dir.sub("out");
    let out = out_dir.join("o.usda");
    let preview = out_dir.join("p.usdc");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--preview", preview.to_str().unwrap()]);
    assert_fails(&r, &out, &["p.usdc"], &[]);
}

#[test]
fn mesh_under_instance_refused() {
    let dir = TempDir::new("instance");
    write(&grid_scene(&[]), &dir, "asset.usda");
    let mut shot = Scene::new();
    shot.def("/World", "Xform").unwrap();
    shot.def("/World/Inst", "").unwrap();
    shot.reference("/World/Inst", "./asset.usda", "/Root", 0.0, 1.0).unwrap();
    shot.instanceable("/World/Inst").unwrap();
    let src = write(&shot, &dir, "shot.usda");
    fails(&dir, &src, &["--prim", "/World/Inst/grid"], &["/World/Inst/grid", "instance"]);
    // Without --prim the API mesh inside the instance is found and refused, not silently skipped.
    let dir2 = TempDir::new("instance2");
    write(&grid_scene(&[]), &dir2, "asset.usda");
    let src = write(&shot, &dir2, "shot.usda");
    fails(&dir2, &src, &[], &["/World/Inst/grid", "instance"]);
}

/// `bench --peer-blender` with an interpreter that does not exist: one line naming it, before anything is written
/// (the `--keep` folder is not even created). Needs no bpy.
#[test]
fn bench_peer_blender_missing_interpreter() {
    let dir = TempDir::new("peer-missing");
    let keep = dir.path("keep");
    let args = ["bench", "--vertices", "16", "--frames", "1", "--iterations", "1", "--keep"];
    let mut args: Vec<&str> = args.to_vec();
    args.extend([keep.to_str().unwrap(), "--peer-blender", "/nonexistent/python"]);
    let out = run(&args);
    assert_fails(&out, &keep, &["--peer-blender", "/nonexistent/python", "cannot run"], &[]);
    assert!(out.stdout.is_empty(), "bench printed: {}", String::from_utf8_lossy(&out.stdout));
}

/// An interpreter that runs but cannot import bpy (a stand-in script that fails like Python does): its last stderr
/// line is the message, nothing is written.
#[test]
fn bench_peer_blender_without_bpy() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new("peer-nobpy");
    let python = dir.path("python");
    std::fs::write(&python, "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'bpy'\" >&2\nexit 1\n").unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    let keep = dir.path("keep");
    let out = run(&["bench", "--vertices", "16", "--frames", "1", "--keep", keep.to_str().unwrap(), "--peer-blender"]
        .into_iter()
        .map(String::from)
        .chain([python.display().to_string()])
        .collect::<Vec<_>>());
    assert_fails(&out, &keep, &[python.to_str().unwrap(), "No module named 'bpy'"], &["python"]);
    assert!(out.stdout.is_empty(), "bench printed: {}", String::from_utf8_lossy(&out.stdout));
}
