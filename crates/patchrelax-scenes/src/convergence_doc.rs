//! The convergence section of `docs/comparison.md` (beyond the talk): the method's edge error per
//! iteration count with and without Nesterov acceleration (`crate::accelerate` in the core) and with the fold guard's
//! cones (`max_face_turn`), and the iterations a tolerance takes per scenario. Measured on every run of
//! `patchrelax compare --doc` (`scripts/gen-comparison`).

use crate::{Scenario, Size, all_scenarios};
use patchrelax::metrics::{edge_length_error, inverted_faces};
use patchrelax::{Acceleration, Rest, Settings, relax};
use std::fmt::Write;

/// Edge error (mean, max) and inverted faces of the method on `scenario` with `settings` changed by `change`.
fn measured(scenario: &Scenario, change: impl Fn(&mut Settings)) -> (f64, f64, usize) {
    let stencils = scenario.stencils();
    let rest = Rest::new(&stencils, &scenario.rest, &scenario.rest_settings).expect("rest");
    let mut settings = scenario.settings.clone();
    change(&mut settings);
    let mut x = scenario.pose.clone();
    relax(&stencils, &rest, &mut x, &settings).expect("relax");
    let edge = edge_length_error(&stencils, &x, scenario.reference()).expect("edges");
    (edge.mean, edge.max, inverted_faces(&stencils, &x, scenario.orientation()).expect("faces"))
}

/// The issue-12 section: edge error per iteration count with and without acceleration, and the fold guard's cone.
pub fn convergence_section() -> String {
    let ks = [10u32, 20, 25, 30, 40, 60, 100, 200];
    let mut md = String::from(
        "## Convergence and fold-free steps\n\n\
         `Settings::acceleration` / `relax --acceleration nesterov` (default off) runs the Jacobi iteration with \
         Nesterov momentum and a gradient restart; `Settings::max_face_turn` / `relax --max-face-turn DEG` (default \
         off) lets no face turn more than DEG degrees from its input orientation. Edge error of the method (mean, \
         against the scenario's reference) after K iterations, inverted faces after the slash:\n\n",
    );
    let header = |md: &mut String, first: &str| {
        let _ = write!(md, "| {first} |");
        for k in ks {
            let _ = write!(md, " K = {k} |");
        }
        md.push_str("\n|---|");
        md.push_str(&"---|".repeat(ks.len()));
        md.push('\n');
    };
    for scenario in
        [crate::clumping(Size::Large, crate::DEFAULT_SEED), crate::articulation(Size::Large, crate::DEFAULT_SEED)]
    {
        let _ = write!(md, "**{}** (the scenario's K is {}):\n\n", scenario.name, scenario.iterations);
        header(&mut md, "settings");
        let runs: Vec<(&str, Acceleration, Option<f64>)> = if scenario.name == "clumping" {
            vec![("plain", Acceleration::Off, None), ("nesterov", Acceleration::Nesterov, None)]
        } else {
            vec![
                ("plain", Acceleration::Off, None),
                ("nesterov", Acceleration::Nesterov, None),
                ("max face turn 90", Acceleration::Off, Some(90.0)),
                ("max face turn 60", Acceleration::Off, Some(60.0)),
                ("max face turn 45", Acceleration::Off, Some(45.0)),
                ("nesterov, max face turn 45", Acceleration::Nesterov, Some(45.0)),
            ]
        };
        for (label, acceleration, turn) in runs {
            let _ = write!(md, "| {label} |");
            for k in ks {
                let (mean, _, inverted) = measured(&scenario, |s| {
                    s.iterations = k;
                    s.acceleration = acceleration;
                    s.max_face_turn = turn;
                });
                let _ = write!(md, " {mean:.4} / {inverted} |");
            }
            md.push('\n');
        }
        md.push('\n');
    }
    md.push_str(
        "**Stopping by tolerance** (`--tolerance T`, cap 1000 iterations): iterations run / edge error at the stop \
         (`*`: the cap was hit, the tolerance was never reached):\n\n\
         | scenario | T | plain | nesterov |\n|---|---|---|---|\n",
    );
    for scenario in all_scenarios(Size::Large) {
        for tolerance in [1e-2, 1e-3] {
            let _ = write!(md, "| {} | {tolerance:e} |", scenario.name);
            for acceleration in [Acceleration::Off, Acceleration::Nesterov] {
                let stencils = scenario.stencils();
                let rest = Rest::new(&stencils, &scenario.rest, &scenario.rest_settings).expect("rest");
                let s = Settings {
                    iterations: 1000,
                    tolerance: Some(tolerance),
                    acceleration,
                    ..scenario.settings.clone()
                };
                let mut x = scenario.pose.clone();
                let stats = relax(&stencils, &rest, &mut x, &s).expect("relax");
                let edge = edge_length_error(&stencils, &x, scenario.reference()).expect("edges").mean;
                let cap = if stats.converged { "" } else { "*" };
                let _ = write!(md, " {}{cap} / {edge:.4} |", stats.iterations);
            }
            md.push('\n');
        }
    }
    md.push_str(
        "\nA tolerance-driven default (run until the step is small) is therefore not safe either: articulation \
         and the volume scenario do not settle at 1e-3 (the loop drifts, and its edge error grows with the \
         iterations), so the fixed `K = 20` \
         stays the default and the report's per-frame `iterations`, `lastStep` and `converged` show what a \
         tolerance did.\n\n",
    );
    md.push_str(
        "Acceleration reaches the fixed point faster; where more iterations make the result worse (articulation: \
         the elbow's compression spreads up the arm; the volume scenario's surface blend drifts) it gets there \
         faster too, so it is off by default. The fold guard keeps the input's own folds, so on clumped cloth it \
         leaves inversions the plain method removes (35 of 79 at 90°), and on articulation the edges stretched across \
         the inside corner stay long (edge max about 14 at every cone, 1.15 without it: restoring them needs a \
         fold). An opt-in for poses whose folds the relaxation would create. Cost per iteration (torus, 100k \
         points, 2 threads, `cargo run --release -p patchrelax --example throughput -- 2`): nesterov 0.8–0.9× the \
         plain iteration's vertex-iterations per CPU second, the fold guard at 45° 0.55–0.7× (a face pass per \
         iteration plus the limiting rounds; that noisy torus limits steps every iteration).\n\n",
    );
    md
}
