//! Measures the shape-preserving modeling mode (`Settings::pass_band`) against Taubin on `edge_flows`,
//! `volume` and a noisy Suzanne (tests/data/suzanne_cc1.usda with normal + tangential noise, rest = the noisy mesh):
//! `cargo run --release -p patchrelax-scenes --example modeling [PASS_BAND ...]`.

/// The core's `tests/data/` reader (one usda mesh parser for tests and examples).
#[path = "../../patchrelax/tests/common/mod.rs"]
mod common;

use glam::DVec3;
use patchrelax::baselines::{TaubinParams, smooth_taubin};
use patchrelax::metrics::{signed_volume, span_variation};
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
use patchrelax_scenes::rng::SplitMix64;
use patchrelax_scenes::{Scenario, Size, edge_flows, volume};

/// Noisy Suzanne: level-1 Catmull-Clark Suzanne, Gaussian noise of 0.3 mean edge lengths along the vertex normal and
/// 0.1 in the tangent plane; rest = pose = the noisy mesh; ground truth = the clean mesh.
fn suzanne() -> Scenario {
    let common::Mesh { counts, indices, points: clean } = common::read_usda("suzanne_cc1.usda");
    let mut normals = vec![DVec3::ZERO; clean.len()];
    let mut at = 0;
    for &c in &counts {
        let f = &indices[at..at + c as usize];
        at += c as usize;
        let mut n = DVec3::ZERO;
        for k in 1..f.len() - 1 {
            let (a, b, d) = (clean[f[0] as usize], clean[f[k] as usize], clean[f[k + 1] as usize]);
            n += (b - a).cross(d - a);
        }
        for &v in f {
            normals[v as usize] += n;
        }
    }
    let st = Stencils::from_polygons(&counts, &indices, clean.len()).unwrap();
    let l = st.mean_edge_length(&clean);
    let mut rng = SplitMix64::new(7);
    let noisy: Vec<DVec3> = clean
        .iter()
        .zip(&normals)
        .map(|(&p, n)| {
            let n = n.normalize_or_zero();
            let g = DVec3::new(rng.gaussian(), rng.gaussian(), rng.gaussian());
            let t = g - g.dot(n) * n;
            p + l * (0.3 * rng.gaussian() * n + 0.1 * t)
        })
        .collect();
    let mut s = edge_flows(Size::Small, 1);
    s.name = "suzanne".into();
    s.counts = counts;
    s.indices = indices;
    s.rest = noisy.clone();
    s.pose = noisy;
    s.ground_truth = Some(clean);
    s.settings = Settings { iterations: 20, alpha: 0.0, ..Settings::default() };
    s.iterations = 20;
    s
}

fn row(label: &str, sc: &Scenario, st: &Stencils, x: &[DVec3]) {
    let gt = sc.ground_truth.as_ref().unwrap();
    let l = st.mean_edge_length(&sc.rest);
    let dist = x.iter().zip(gt).map(|(a, b)| (*a - *b).length()).sum::<f64>() / x.len() as f64 / l;
    let span = span_variation(st, x, gt).map(|s| s.mean).unwrap_or(f64::NAN);
    let v0 = signed_volume(st, gt).unwrap();
    let vol = if v0.abs() > 1e-12 {
        format!("{:+.2}%", 100.0 * (signed_volume(st, x).unwrap() / v0 - 1.0))
    } else {
        "-".to_string()
    };
    println!("{:>10} {label:<28} dist {dist:.4}  span {span:.4}  vol {vol}", sc.name);
}

fn main() {
    let bands: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let bands = if bands.is_empty() { vec![0.0, 0.05, 0.1] } else { bands };
    for sc in [
        edge_flows(Size::Large, patchrelax_scenes::DEFAULT_SEED),
        volume(Size::Large, patchrelax_scenes::DEFAULT_SEED),
        suzanne(),
    ] {
        let st = sc.stencils();
        let k = sc.iterations;
        row("input", &sc, &st, &sc.pose);
        let mut t = sc.pose.clone();
        smooth_taubin(
            &st,
            &mut t,
            &TaubinParams { iterations: k, pin_boundary: sc.settings.pin_boundary, ..TaubinParams::default() },
        )
        .unwrap();
        row("taubin", &sc, &st, &t);
        for pre in [0, 5, k] {
            let rest =
                Rest::new(&st, &sc.rest, &RestSettings { layout_prefilter: pre, ..RestSettings::default() }).unwrap();
            for &b in &bands {
                for beta in [sc.settings.surface_blend, 0.0] {
                    if beta != sc.settings.surface_blend && b == 0.0 {
                        continue;
                    }
                    let s = Settings { pass_band: b, surface_blend: beta, ..sc.settings.clone() };
                    let mut x = sc.pose.clone();
                    relax(&st, &rest, &mut x, &s).unwrap();
                    row(&format!("kpb {b} pre {pre} beta {beta}"), &sc, &st, &x);
                    if sc.settings.surface_blend == 0.0 {
                        break;
                    }
                }
            }
        }
    }
}
