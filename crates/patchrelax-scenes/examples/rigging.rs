//! Measures the rigging mode (docs/rigging.md): on the skinned limb (clean and with cache noise), the elbow alone,
//! the articulation scenario and the demo's tube (clean and with cache noise), the joint edge error and how far the
//! rigid parts moved, for the peers at every K in 10–200 and for the defaults at several caps:
//! `cargo run --release -p patchrelax-scenes --example rigging`.

use glam::DVec3;
use patchrelax::baselines::{CorrectiveSmooth, CorrectiveSmoothParams, DeltaMush, DeltaMushParams, SmoothType};
use patchrelax::metrics::inverted_faces;
use patchrelax::{Rest, Settings, Stencils, relax};
use patchrelax_scenes::limb::{limb, limb_posed};
use patchrelax_scenes::tube::tube;
use patchrelax_scenes::{DEFAULT_SEED, Scenario, Size, articulation};

/// Joint edge error, rigid vertices moved (mean edges) and inverted faces of `x`.
fn measure(sc: &Scenario, st: &Stencils, x: &[DVec3]) -> (f64, f64, usize) {
    let regions = sc.regions.as_ref().expect("a skinned scene");
    let unit = st.mean_edge_length(&sc.rest);
    (
        regions.joint_edge_error(st, x, &sc.rest),
        regions.rigid_moved(x, &sc.pose, unit),
        inverted_faces(st, x, sc.orientation()).unwrap_or(0),
    )
}

fn peer(sc: &Scenario, st: &Stencils, smooth: Option<SmoothType>, k: u32) -> Vec<DVec3> {
    match smooth {
        Some(smooth_type) => {
            let p = CorrectiveSmoothParams { iterations: k, lambda: 0.5, smooth_type, pin_boundary: false, scale: 1.0 };
            CorrectiveSmooth::bind(st, &sc.rest, &p).unwrap().deform(st, &sc.pose).unwrap()
        }
        None => {
            let p = DeltaMushParams { smoothing_iterations: k, lambda: 0.5, pin_boundary: false, scale: 1.0 };
            DeltaMush::bind(st, &sc.rest, &p).unwrap().deform(st, &sc.pose).unwrap()
        }
    }
}

fn main() {
    let scenes = [
        limb(Size::Large, DEFAULT_SEED, false),
        limb(Size::Large, DEFAULT_SEED, true),
        limb_posed(Size::Large, DEFAULT_SEED, false, 125.0, 0.0),
        articulation(Size::Large, DEFAULT_SEED),
        tube(Size::Large, DEFAULT_SEED, false),
        tube(Size::Large, DEFAULT_SEED, true),
    ];
    for sc in &scenes {
        let st = sc.stencils();
        let (j, r, i) = measure(sc, &st, &sc.pose);
        println!("== {} ({} points): input joint {j:.4}, rigid {r:.4}, inverted {i}", sc.name, sc.rest.len());
        let mut best = (f64::INFINITY, String::new());
        for (label, smooth) in
            [("delta mush", None), ("cs simple", Some(SmoothType::Simple)), ("cs lw", Some(SmoothType::LengthWeighted))]
        {
            for k in [10, 20, 50, 100, 200] {
                let (j, r, i) = measure(sc, &st, &peer(sc, &st, smooth, k));
                println!("  {label:10} K {k:4}: joint {j:.4}, rigid {r:.4}, inverted {i}");
                if j < best.0 {
                    best = (j, format!("{label} K {k}"));
                }
            }
        }
        println!("  best peer: {} joint {:.4} (0.8x = {:.4})", best.1, best.0, 0.8 * best.0);
        let rest = Rest::new(&st, &sc.rest, &sc.rest_settings).unwrap();
        // The previous defaults: the talk's transfer, no hold, plain iterations, every iteration run.
        for k in [20, 200] {
            let s = Settings {
                iterations: k,
                tolerance: None,
                transfer: patchrelax::Transfer::Offset,
                hold_rigid: false,
                acceleration: patchrelax::Acceleration::Off,
                ..Settings::default()
            };
            let mut x = sc.pose.clone();
            relax(&st, &rest, &mut x, &s).unwrap();
            let (j, r, i) = measure(sc, &st, &x);
            println!("  offset transfer, no hold, plain, K {k:4}: joint {j:.4}, rigid {r:.4}, inverted {i}");
        }
        for cap in [20, 50, 100, patchrelax::settings::DEFAULT_ITERATIONS, 1000] {
            let s = Settings { iterations: cap, ..Settings::default() };
            let mut x = sc.pose.clone();
            let stats = relax(&st, &rest, &mut x, &s).unwrap();
            let (j, r, i) = measure(sc, &st, &x);
            println!(
                "  defaults cap {cap:4}: joint {j:.4} ({:.2}x best peer), rigid {r:.4}, inverted {i}, {} iterations{}",
                j / best.0,
                stats.iterations,
                if stats.converged { ", converged" } else { "" }
            );
        }
    }
}
