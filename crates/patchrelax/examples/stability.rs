//! Reproduce the stability table of docs/method.md §13: pose = rest + Gaussian noise (σ = 0.05 mean edge), α = 1,
//! K iterations; prints max |x − rest| / mean edge per mesh, rotation mode, boundary handling and surface blend.
//!
//! `cargo run --release -p patchrelax --example stability -- [K] [literal|default]`; `STEP=τ`, `SIGMA=noise`
//! (mean edges) and `MESHES=a.usda,b.usda` (from `tests/data/`) vary the table.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{Rng, mean_edge, read_usda};
use patchrelax::{Rest, RestSettings, RotationMode, Settings, Stencils, relax};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let k: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(400);
    let (rest_base, base) = match args.get(2).map(String::as_str) {
        Some("literal") => (RestSettings::literal(), Settings::literal()),
        _ => (RestSettings::default(), Settings::default()),
    };
    // STEP=τ (default ½) and SIGMA=noise in mean edges (default 0.05) for exploring the stable range.
    let step: f64 = std::env::var("STEP").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5);
    let sigma: f64 = std::env::var("SIGMA").ok().and_then(|v| v.parse().ok()).unwrap_or(0.05);
    let base = Settings { step, ..base };
    println!("K = {k}, step = {step}, sigma = {sigma}, base = {rest_base:?}");
    println!("{:<22} {:<7} {:<7} {:>8} {:>8} {:>8}", "mesh", "rot", "bound", "b=0", "b=0.8", "b=1");
    let meshes = std::env::var("MESHES")
        .unwrap_or("suzanne_cc0.usda,suzanne_cc1.usda,osd_catmark_pawn.usda,bunny_npm.usda".into());
    for name in meshes.split(',') {
        let mesh = read_usda(name);
        let st = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
        let l = mean_edge(&st, &mesh.points);
        let mut rng = Rng::new(7);
        let noisy: Vec<_> = mesh.points.iter().map(|p| *p + sigma * l * rng.gaussian3()).collect();
        for rot in [RotationMode::Frames, RotationMode::Fit] {
            for pin in [false, true] {
                let mut row = Vec::new();
                let betas: Vec<f64> = std::env::var("BETAS")
                    .map(|v| v.split(',').map(|b| b.parse().unwrap()).collect())
                    .unwrap_or(vec![0.0, 0.8, 1.0]);
                for &beta in &betas {
                    let s = Settings { iterations: k, pin_boundary: pin, surface_blend: beta, ..base.clone() };
                    let rest_settings = RestSettings { rotation_mode: rot, ..rest_base };
                    let rest = Rest::new(&st, &mesh.points, &rest_settings).unwrap();
                    let mut x = noisy.clone();
                    relax(&st, &rest, &mut x, &s).unwrap();
                    let err = x.iter().zip(&mesh.points).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max) / l;
                    row.push(err);
                }
                let cells: String = row.iter().map(|e| format!("{e:>8.3}")).collect();
                println!("{:<22} {:<7} {:<7} {cells}", name, format!("{rot:?}"), if pin { "pinned" } else { "free" });
            }
        }
    }
}
