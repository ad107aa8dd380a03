//! Convergence probe: the method's edge error and inverted faces per iteration count on one scenario,
//! with and without acceleration and the fold guard.
//! `cargo run --release -p patchrelax-scenes --example convergence -- [clumping|articulation|edge_flows|volume] [small|large]`

use patchrelax::metrics::{edge_length_error, inverted_faces};
use patchrelax::{Acceleration, Rest, Settings, relax};
use patchrelax_scenes::{DEFAULT_SEED, Size, articulation, clumping, edge_flows, volume};

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "clumping".into());
    let size = match std::env::args().nth(2).as_deref() {
        Some("small") => Size::Small,
        _ => Size::Large,
    };
    let scenario = match name.as_str() {
        "articulation" => articulation(size, DEFAULT_SEED),
        "edge_flows" => edge_flows(size, DEFAULT_SEED),
        "volume" => volume(size, DEFAULT_SEED),
        _ => clumping(size, DEFAULT_SEED),
    };
    let stencils = scenario.stencils();
    let rest = Rest::new(&stencils, &scenario.rest, &scenario.rest_settings).unwrap();
    let ks = [5u32, 10, 15, 20, 25, 30, 40, 60, 100, 200, 400];
    println!("{name} ({} points); scenario K = {}", scenario.rest.len(), scenario.iterations);
    for (label, acceleration, max_face_turn) in [
        ("plain", Acceleration::Off, None),
        ("nesterov", Acceleration::Nesterov, None),
        ("fold-free 90", Acceleration::Off, Some(90.0)),
        ("fold-free 75", Acceleration::Off, Some(75.0)),
        ("fold-free 60", Acceleration::Off, Some(60.0)),
        ("fold-free 45", Acceleration::Off, Some(45.0)),
        ("nesterov+f45", Acceleration::Nesterov, Some(45.0)),
    ] {
        print!("{label:<14}");
        for &k in &ks {
            let s = Settings { iterations: k, acceleration, max_face_turn, ..scenario.settings.clone() };
            let mut x = scenario.pose.clone();
            relax(&stencils, &rest, &mut x, &s).unwrap();
            let e = edge_length_error(&stencils, &x, scenario.reference()).unwrap().mean;
            let inv = inverted_faces(&stencils, &x, scenario.orientation()).unwrap();
            let max = edge_length_error(&stencils, &x, scenario.reference()).unwrap().max;
            print!(" {k}:{e:.4}/{max:.2}/{inv}");
        }
        println!();
    }
    for tolerance in [1e-2, 3e-3, 1e-3, 3e-4] {
        print!("tol {tolerance:<9}");
        for acceleration in [Acceleration::Off, Acceleration::Nesterov] {
            let s =
                Settings { iterations: 1000, tolerance: Some(tolerance), acceleration, ..scenario.settings.clone() };
            let mut x = scenario.pose.clone();
            let stats = relax(&stencils, &rest, &mut x, &s).unwrap();
            let e = edge_length_error(&stencils, &x, scenario.reference()).unwrap().mean;
            let inv = inverted_faces(&stencils, &x, scenario.orientation()).unwrap();
            print!("  {acceleration:?}: K {} err {e:.4} inv {inv}", stats.iterations);
        }
        println!();
    }
}
