//! `patchrelax demo`, the first command a user runs: it writes its scene, the relaxed layer, a preview and a report,
//! runs the defaults (nothing but the layout authored on the demo's prim) to their limit on every frame, and the
//! relaxed tube has a fraction of the skinned tube's edge error, with no face inverted.

mod common;

use common::*;

#[test]
fn the_demo_relaxes_every_frame_to_its_limit_with_the_defaults() {
    let dir = TempDir::new("demo");
    let out = dir.path("demo-out");
    let run = run(&["demo".as_ref(), out.as_os_str()]);
    let (stdout, stderr) = (String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "{stdout}\n{stderr}");
    assert!(!stderr.contains("cap"), "a demo frame reached the iteration cap: {stderr}");
    for f in ["demo.usda", "demo.relaxed.usda", "demo.preview.usda", "demo.report.json"] {
        assert!(out.join(f).metadata().map(|m| m.len() > 0).unwrap_or(false), "no {f} in {}", out.display());
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("demo.report.json")).unwrap()).unwrap();
    let prim = &report["prims"][0];
    assert_eq!(prim["settings"]["iterations"], patchrelax::settings::DEFAULT_ITERATIONS, "{prim}");
    for frame in prim["stats"].as_array().unwrap() {
        assert_eq!(frame["converged"], true, "{frame}");
    }
    // Rows: time, bend, mean edge error before -> after (%), max before -> after, inverted before -> after, ...
    let rows: Vec<Vec<f64>> = stdout
        .lines()
        .take_while(|l| !l.is_empty())
        .skip(2)
        .map(|l| l.replace("->", " ").replace('°', " ").split_whitespace().map(|w| w.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 5, "{stdout}");
    for r in &rows[1..] {
        // Measured: 1.3 / 2.1 / 3.0 / 3.2 % after against 6.3 / 7.0 / 7.6 / 8.6 % before.
        assert!(r[3] < 0.5 * r[2], "frame {}: mean edge error {} % -> {} %\n{stdout}", r[0], r[2], r[3]);
        assert!(r[7] <= r[6], "frame {}: inverted {} -> {}\n{stdout}", r[0], r[6], r[7]);
    }
}
