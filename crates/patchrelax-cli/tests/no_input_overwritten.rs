//! No output-writing command may destroy what it reads: `render`, `core`, `compare` and `relax` refuse a
//! destination that is one of their inputs (same path, through `..`, through a symlink, a hard link, a layer the
//! input stage composes) and a destination whose extension does not fit what they write. Every refusal leaves the
//! input byte for byte as it was and creates no file.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// Run `args`, require a one-line refusal naming `names`, and that `keep` still holds `before` and the folder
/// holds exactly `files` afterwards.
fn refused(args: &[&str], names: &[&str], keep: &Path, before: &[u8], dir: &Path, files: usize) {
    let out = run(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail with 1; stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line expected: {stderr}");
    for n in names {
        assert!(stderr.contains(n), "{args:?}: message does not name {n:?}: {stderr}");
    }
    assert_eq!(std::fs::read(keep).unwrap(), before, "{args:?} modified {}", keep.display());
    let left: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(left.len(), files, "{args:?} left files behind: {left:?}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn render_refuses_its_input_and_non_png_names() {
    let dir = TempDir::new("render-in");
    let src = write(&grid_scene(&[]), &dir, "v.usda");
    let before = std::fs::read(&src).unwrap();
    dir.sub("sub");
    std::os::unix::fs::symlink(&src, dir.path("link.png")).unwrap();
    std::fs::hard_link(&src, dir.path("hard.png")).unwrap();
    let files = 4; // v.usda, sub/, link.png, hard.png
    let render = |out: &Path| {
        vec![
            "render".to_owned(),
            s(&src).to_owned(),
            "--prim".into(),
            "/Root/grid".into(),
            "-o".into(),
            s(out).to_owned(),
        ]
    };
    for out in [src.clone(), dir.path("sub/../v.usda")] {
        let a = render(&out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(&a, &["v.usda"], &src, &before, &dir.0, files);
    }
    for out in [dir.path("link.png"), dir.path("hard.png")] {
        let a = render(&out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(&a, &["input"], &src, &before, &dir.0, files);
    }
    let a = render(&dir.path("x.usda"));
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    refused(&a, &["x.usda", ".png"], &src, &before, &dir.0, files);
}

#[test]
fn core_refuses_its_input_and_non_json_names() {
    let dir = TempDir::new("core-in");
    let case = dir.path("c.json");
    let doc = serde_json::json!({
        "faceVertexCounts": [4], "faceVertexIndices": [0, 1, 2, 3],
        "rest": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
        "pose": [[0, 0, 0], [1, 0, 0.1], [1, 1, 0], [0, 1, 0]]
    });
    std::fs::write(&case, doc.to_string()).unwrap();
    let before = std::fs::read(&case).unwrap();
    dir.sub("sub");
    std::fs::hard_link(&case, dir.path("hard.json")).unwrap();
    std::os::unix::fs::symlink(&case, dir.path("link.json")).unwrap();
    for out in [case.clone(), dir.path("sub/../c.json"), dir.path("hard.json"), dir.path("link.json")] {
        refused(&["core", s(&case), "-o", s(&out)], &["input"], &case, &before, &dir.0, 4);
    }
    refused(&["core", s(&case), "-o", s(&dir.path("r.usda"))], &["r.usda", ".json"], &case, &before, &dir.0, 4);
    ok(&["core", s(&case), "-o", s(&dir.path("r.json"))]);
}

#[test]
fn relax_refuses_hard_links_and_a_non_json_report() {
    let dir = TempDir::new("relax-in");
    let src = write(&grid_scene(&[]), &dir, "in.usda");
    let before = std::fs::read(&src).unwrap();
    std::fs::hard_link(&src, dir.path("twin.usda")).unwrap();
    refused(&["relax", s(&src), "-o", s(&dir.path("twin.usda"))], &["twin.usda", "input"], &src, &before, &dir.0, 2);
    let (o, r) = (dir.path("o.usda"), dir.path("r.txt"));
    refused(&["relax", s(&src), "-o", s(&o), "--report", s(&r)], &["r.txt", ".json"], &src, &before, &dir.0, 2);
}

#[test]
fn compare_refuses_a_json_path_without_json_extension() {
    let dir = TempDir::new("compare-ext");
    let keep = write(&grid_scene(&[]), &dir, "keep.usda");
    let before = std::fs::read(&keep).unwrap();
    refused(
        &["compare", "--scenario", "clumping", "--json", s(&dir.path("t.png"))],
        &["t.png", ".json"],
        &keep,
        &before,
        &dir.0,
        1,
    );
}
