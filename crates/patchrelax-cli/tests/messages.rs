//! The reasons given for settings out of range and for odd inputs: each names the flag, setting, prim or file at
//! fault in one line, with the usual exit status (2 for a command-line value, 1 for a refused input), and leaves
//! no output behind.

mod common;

use common::*;
use patchrelax_usd::openusd::sdf::Value;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// `relax` of the grid scene with `extra` flags: exit `code`, one line naming every `names`, no output.
fn refused(extra: &[&str], code: i32, names: &[&str]) {
    let dir = TempDir::new("msg");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out_dir = dir.sub("out");
    let out = out_dir.join("o.usda");
    let mut args = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend(extra);
    let r = run(&args);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(code), "{extra:?}: {stderr}");
    let first = stderr.lines().next().unwrap_or_default();
    for n in names {
        assert!(first.contains(n), "{extra:?}: {first:?} does not name {n:?}");
    }
    assert_eq!(std::fs::read_dir(&out_dir).unwrap().count(), 0, "{extra:?} left files");
}

#[test]
fn negative_values_reach_the_range_checks() {
    refused(&["--step", "-0.5"], 1, &["step", "-0.5", "(0, 0.9]", "/Root/grid"]);
    refused(&["--surface-blend", "-1"], 1, &["surfaceBlend", "[0, 1]"]);
    refused(&["--threads", "-1"], 2, &["--threads", "from 1 to"]);
    refused(&["--rest-time", "-inf"], 2, &["--rest-time", "finite"]);
    refused(&["--iterations", "-1"], 2, &["--iterations", "whole number"]);
    refused(&["--envelope", "-0.1"], 2, &["--envelope", "outside [0, 1]"]);
    refused(&["--envelope", "nan"], 2, &["--envelope", "NaN", "outside [0, 1]"]);
}

/// τ = 1 diverges: refused with the stable range instead of relaxing into a blown-up mesh.
#[test]
fn the_unstable_full_step_is_refused() {
    refused(&["--step", "1"], 1, &["step", "(0, 0.9]", "/Root/grid"]);
}

#[test]
fn threads_are_limited_to_four_per_core() {
    let cores = std::thread::available_parallelism().unwrap().get();
    refused(&["--threads", &(4 * cores + 1).to_string()], 2, &["--threads", &format!("from 1 to {}", 4 * cores)]);
    refused(&["--threads", "10000"], 2, &["--threads"]);
    refused(&["--threads", "0"], 2, &["--threads"]);
    let dir = TempDir::new("threads-ok");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let out = dir.path("o.usda");
    ok(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--threads", &(4 * cores).to_string()]);
}

#[test]
fn rest_time_and_frames_must_be_finite() {
    refused(&["--rest-time", "nan"], 2, &["--rest-time", "finite"]);
    refused(&["--rest-time", "inf"], 2, &["--rest-time", "finite"]);
    refused(&["--frames", "nan:5"], 2, &["--frames", "finite"]);
    refused(&["--frames", "5:2"], 2, &["START must not exceed END"]);
}

#[test]
fn alpha_outside_its_range_is_refused_from_flag_and_schema() {
    refused(&["--alpha", "1e10"], 1, &["alpha", "[0, 1]", "/Root/grid"]);
    refused(&["--alpha", "-0.5"], 1, &["alpha", "[0, 1]"]);
    let dir = TempDir::new("alpha-schema");
    let src = write(&grid_scene(&[("alpha", Value::Double(1e12))]), &dir, "in.usda");
    let out = dir.path("o.usda");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_fails(&r, &out, &["in.usda", "/Root/grid", "alpha", "[0, 1]"], &["in.usda"]);
}

#[test]
fn a_legal_long_output_name_is_written() {
    let dir = TempDir::new("long");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let name = format!("{}.usda", "o".repeat(250)); // 255 bytes: the longest legal name
    let out = dir.path(&name);
    ok(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(samples(&out, "/Root/grid", "points").len(), 3);
}

#[test]
fn info_into_a_closed_pipe_does_not_panic() {
    // Enough meshes that the JSON overflows the pipe buffer after the reader has gone.
    let dir = TempDir::new("pipe");
    let mut s = grid_scene(&[]);
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    for i in 0..400 {
        s.mesh(&format!("/Root/m{i}"), &counts, &indices, Some(&rest), &[]).unwrap();
    }
    let src = write(&s, &dir, "many.usda");
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["info", "--json", src.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take()); // like `| head -c 16`
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(!stderr.contains("panicked") && stderr.trim().is_empty(), "stderr: {stderr}");
    use std::os::unix::process::ExitStatusExt;
    assert!(status.success() || status.signal() == Some(libc::SIGPIPE), "{status}");
}

/// A hand-written layer with an inactive mesh, a class mesh, an Xform and a good mesh (one quad each).
const ODD_PRIMS: &str = r#"#usda 1.0
def Xform "Root" {
    def Mesh "good" {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0.2), (0, 1, 0)]
    }
    def Mesh "off" (active = false) {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0.2), (0, 1, 0)]
    }
    def Xform "group" {
    }
}
class Mesh "proto" {
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0.2), (0, 1, 0)]
}
"#;

#[test]
fn inactive_class_and_non_mesh_rest_prims_are_named() {
    let dir = TempDir::new("odd");
    let src = dir.path("odd.usda");
    std::fs::write(&src, ODD_PRIMS).unwrap();
    let out = dir.path("o.usda");
    let relax = |extra: &[&str]| {
        let mut a = vec!["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()];
        a.extend(extra);
        run(&a)
    };
    let r = relax(&["--prim", "/Root/off", "--rest-current", "--alpha", "0"]);
    assert_fails(&r, &out, &["/Root/off", "inactive"], &["odd.usda"]);
    let r = relax(&["--prim", "/proto", "--rest-current", "--alpha", "0"]);
    assert_fails(&r, &out, &["/proto", "class"], &["odd.usda"]);
    let r = relax(&["--prim", "/Root/good", "--rest-prim", "/Root/group"]);
    assert_fails(&r, &out, &["/Root/good", "rest prim /Root/group", "Xform", "Mesh"], &["odd.usda"]);
    ok(&[
        "relax",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--prim",
        "/Root/good",
        "--rest-current",
        "--alpha",
        "0",
    ]);
}

/// Run with a deadline: a FIFO must be refused, not read (which blocks until a writer comes).
fn within(args: &[&str], secs: u64) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(secs) {
            child.kill().unwrap();
            panic!("{args:?} blocked for {secs} s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn fifo_inputs_are_refused_without_blocking() {
    let dir = TempDir::new("fifo");
    let fifo = dir.path("pipe.usda");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a path we own.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let out = dir.path("o.usda");
    let r = within(&["relax", fifo.to_str().unwrap(), "-o", out.to_str().unwrap()], 20);
    assert_fails(&r, &out, &["pipe.usda", "FIFO"], &["pipe.usda"]);
    // As a sublayer of a regular layer.
    let mut s = grid_scene(&[]);
    s.sublayers(&["./pipe.usda"]);
    let src = write(&s, &dir, "in.usda");
    let r = within(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()], 20);
    assert_fails(&r, &out, &["pipe.usda", "FIFO"], &["pipe.usda", "in.usda"]);
}

#[test]
fn a_missing_reference_anywhere_fails_relax_like_info() {
    let dir = TempDir::new("unrelated");
    let mut scene = grid_scene(&[]);
    scene.reference("/Elsewhere", "./gone.usda", "", 0.0, 1.0).unwrap();
    let src = write(&scene, &dir, "in.usda");
    let info = run(&["info", src.to_str().unwrap()]);
    assert!(!info.status.success());
    let out = dir.path("o.usda");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--prim", "/Root/grid"]);
    assert_fails(&r, &out, &["in.usda", "gone.usda"], &["in.usda"]);
}

#[test]
fn inactive_and_class_meshes_are_not_found_by_discovery() {
    // Both carry PatchRelaxAPI, but USD composes neither into the scene: without --prim nothing is relaxed, and
    // the message says no Mesh applies the API rather than writing overs for them.
    let text = ODD_PRIMS
        .replace(
            "def Mesh \"off\" (active = false)",
            "def Mesh \"off\" (active = false\n        prepend apiSchemas = [\"PatchRelaxAPI\"])",
        )
        .replace("class Mesh \"proto\" {", "class Mesh \"proto\" (prepend apiSchemas = [\"PatchRelaxAPI\"]) {");
    let dir = TempDir::new("odd-discovery");
    let src = dir.path("odd.usda");
    std::fs::write(&src, text).unwrap();
    let out = dir.path("o.usda");
    let r = run(&["relax", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_fails(&r, &out, &["odd.usda", "no Mesh applies PatchRelaxAPI", "/Root/good"], &["odd.usda"]);
}
