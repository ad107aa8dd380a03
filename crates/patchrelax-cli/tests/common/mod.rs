//! Shared helpers of the CLI's integration tests: temporary folders, a small graded grid scene authored with
//! openusd, running the built binary, and the failure contract (non-zero exit, one line naming the culprit, no
//! file left behind).

#![allow(dead_code)]

use patchrelax_meshgen::{Wrap, quad_grid, tensor_grid};
use patchrelax_usd::authoring::Scene;
use patchrelax_usd::openusd::sdf::Value;
use patchrelax_usd::openusd::usd;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A temporary folder removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("patchrelax-cli-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// A fresh empty subfolder.
    pub fn sub(&self, name: &str) -> PathBuf {
        let d = self.0.join(name);
        std::fs::create_dir_all(&d).expect("create subdir");
        d
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Run the built `patchrelax` binary.
pub fn run<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_patchrelax")).args(args).output().expect("run patchrelax")
}

/// Run and require success; returns stdout.
pub fn ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> String {
    let out = run(args);
    assert!(out.status.success(), "patchrelax failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The failure contract: non-zero exit, exactly one stderr line naming every `names`, `out` not created and its
/// folder (when it exists) holding no other file than `allowed`.
pub fn assert_fails(out: &Output, dest: &Path, names: &[&str], allowed: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, got success; stdout: {}", String::from_utf8_lossy(&out.stdout));
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line, got: {stderr}");
    for name in names {
        assert!(lines[0].contains(name), "message does not name {name:?}: {}", lines[0]);
    }
    assert!(!dest.exists(), "{} was left behind", dest.display());
    if let Some(dir) = dest.parent().filter(|d| d.is_dir()) {
        let left: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !allowed.contains(&n.as_str()))
            .collect();
        assert!(left.is_empty(), "files left behind: {left:?}");
    }
}

/// Counter-clockwise quads of an n × n grid.
pub fn grid_topology(n: usize) -> (Vec<i32>, Vec<i32>) {
    quad_grid(n, n, Wrap::Open).into_parts()
}

/// An unevenly spaced, gently bumped grid (the vertices of [`grid_topology`]).
pub fn grid_rest(n: usize) -> Vec<[f32; 3]> {
    let mut xs = vec![0.0f64];
    let mut ys = vec![0.0f64];
    for k in 1..n {
        let f = k as f64 / (n - 1) as f64;
        xs.push(xs[k - 1] + 0.6 + 0.8 * f);
        ys.push(ys[k - 1] + 1.2 - 0.4 * f);
    }
    tensor_grid(&xs, &ys, |x, y| 0.15 * x.sin() * y.cos()).points_f32()
}

/// Pose number `k`: a bend growing with k plus deterministic pseudo-noise.
pub fn grid_pose(rest: &[[f32; 3]], k: u32) -> Vec<[f32; 3]> {
    rest.iter()
        .enumerate()
        .map(|(i, p)| {
            let a = 0.08 * k as f64 * p[0] as f64;
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let h = |s: u64| {
                let v = (i as u64 * 2654435761 + k as u64 * 97 + s * 131).wrapping_mul(6364136223846793005);
                ((v >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.16
            };
            [(x * a.cos() - z * a.sin() + h(1)) as f32, (y + h(2)) as f32, (x * a.sin() + z * a.cos() + h(3)) as f32]
        })
        .collect()
}

/// A scene with `/Root/grid` (5 × 5, PatchRelaxAPI with `settings`, samples at 1, 2, 3) and the undeformed
/// `/Root/rest` targeted by `patchRelax:restPrim`.
pub fn grid_scene(settings: &[(&str, Value)]) -> Scene {
    let (counts, indices) = grid_topology(5);
    let rest = grid_rest(5);
    let samples: Vec<(f64, Vec<[f32; 3]>)> = (1..=3).map(|k| (k as f64, grid_pose(&rest, k))).collect();
    let mut s = Scene::new();
    s.metadata("startTimeCode", Value::Double(1.0))
        .metadata("endTimeCode", Value::Double(3.0))
        .metadata("upAxis", Value::token("Z"))
        .metadata("defaultPrim", Value::token("Root"));
    s.def("/Root", "Xform").unwrap();
    s.mesh("/Root/grid", &counts, &indices, None, &samples).unwrap();
    s.mesh("/Root/rest", &counts, &indices, Some(&rest), &[]).unwrap();
    s.patch_relax("/Root/grid", settings, Some("/Root/rest")).unwrap();
    s
}

/// Write `scene` into `dir/name` and return the path.
pub fn write(scene: &Scene, dir: &TempDir, name: &str) -> PathBuf {
    let p = dir.path(name);
    scene.write(&p).expect("write scene");
    p
}

/// The time samples of `prim.attr` in a layer opened as a stage, as (time, points).
pub fn samples(layer: &Path, prim: &str, attr: &str) -> Vec<(f64, Vec<[f32; 3]>)> {
    let stage = usd::Stage::open(layer.to_str().unwrap()).expect("open output");
    let a = stage.prim(prim).attribute(attr);
    let q = a.query();
    a.time_sample_times()
        .unwrap()
        .into_iter()
        .map(|t| (t, q.get_at::<Vec<[f32; 3]>>(usd::TimeCode::new(t)).unwrap().unwrap()))
        .collect()
}

/// The core's result for one pose, computed in-process (default rest settings).
pub fn core(rest: &[[f32; 3]], pose: &[[f32; 3]], settings: &patchrelax::Settings) -> Vec<[f32; 3]> {
    core_with(rest, pose, &patchrelax::RestSettings::default(), settings)
}

/// The core's result for one pose with the given rest settings.
pub fn core_with(
    rest: &[[f32; 3]],
    pose: &[[f32; 3]],
    rest_settings: &patchrelax::RestSettings,
    settings: &patchrelax::Settings,
) -> Vec<[f32; 3]> {
    let (counts, indices) = grid_topology(5);
    let stencils = patchrelax::Stencils::from_polygons(&counts, &indices, pose.len()).unwrap();
    let r = patchrelax::Rest::new(&stencils, rest, rest_settings).unwrap();
    let mut p = pose.to_vec();
    patchrelax::relax(&stencils, &r, &mut p, settings).unwrap();
    p
}
