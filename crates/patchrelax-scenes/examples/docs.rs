//! Regenerates `docs/comparison.md` and its panels `docs/img/<scenario>.png` from the large scenarios:
//! `cargo run --release -p patchrelax-scenes --example docs -- docs/`
//!
//! The tables are measured on every run; the per-scenario prose quotes the measured values it relies on.

use patchrelax::metrics::{edge_length_error, inverted_faces};
use patchrelax::{Acceleration, Rest, Settings, relax};
use patchrelax_scenes::articulation::FOLD_FREE;
use patchrelax_scenes::clumping::ACCELERATED_30;
use patchrelax_scenes::compare::{DELTA_MUSH, INPUT, LAPLACIAN, METHOD, TAUBIN};
use patchrelax_scenes::{ComparisonTable, MethodResult, Scenario, Size, all_scenarios, compare, write_panel};
use std::fmt::Write;

fn row<'a>(t: &'a ComparisonTable, m: &str) -> &'a MethodResult {
    t.row(m).expect("row")
}

fn guide(t: &ComparisonTable) -> String {
    let (input, method, lap, mush, taubin) =
        (row(t, INPUT), row(t, METHOD), row(t, LAPLACIAN), row(t, DELTA_MUSH), row(t, TAUBIN));
    let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:+.1} %", 100.0 * v));
    match t.scenario.as_str() {
        "edge_flows" => format!(
            "Look at the dense columns at the left border: uniform Laplacian smoothing widens them (red) as it evens the \
             spacing out, patchrelax keeps them (span change against the input {:.3} vs Laplacian {:.3}; mean distance \
             to the noise-free sheet {:.3} vs {:.3} edge lengths). The blue in the smoothed tiles is the noise bumps \
             being flattened. Delta Mush returns the input unchanged here (pose = rest), which is why it 'wins' the \
             span-vs-input column. Taubin beats patchrelax on edge error, span variation against the noise-free \
             sheet and distance ({:.3}, {:.3}, {:.3} vs {:.3}, {:.3}, {:.3}): span-aware weights computed on the noisy \
             rest keep its in-plane jitter as if it were intended spacing.",
            method.span_variation_input,
            lap.span_variation_input,
            method.truth_distance.unwrap_or(f64::NAN),
            lap.truth_distance.unwrap_or(f64::NAN),
            taubin.edge_error,
            taubin.span_variation,
            taubin.truth_distance.unwrap_or(f64::NAN),
            method.edge_error,
            method.span_variation,
            method.truth_distance.unwrap_or(f64::NAN),
        ),
        "clumping" => format!(
            "Look at the attractor clumps and the folded quads of the input ({} inverted): the Laplacian removes the \
             folds but shrinks the cloth (blue everywhere, edge error {:.3}); Delta Mush and patchrelax (fit rotation) both \
             bring the rest spacing back, with {} and {} inversions left at this size (edge error {:.3} and {:.3}; edge max {:.2} vs {:.2}; mean \
             distance to the ground truth {:.2} vs {:.2} edge lengths). At the small test size 0–2 inversions remain, depending on the seed. \
             With Nesterov acceleration (`--acceleration nesterov`, off by default) 30 iterations end at edge error \
             {:.3}, below the plain 100 iterations, and 100 accelerated iterations at {:.4} (see the convergence section).",
            input.inverted_faces,
            lap.edge_error,
            mush.inverted_faces,
            method.inverted_faces,
            mush.edge_error,
            method.edge_error,
            mush.edge_error_max,
            method.edge_error_max,
            mush.truth_distance.unwrap_or(f64::NAN),
            method.truth_distance.unwrap_or(f64::NAN),
            row(t, ACCELERATED_30).edge_error,
            row(t, "patchrelax nesterov").edge_error,
        ),
        "articulation" => format!(
            "Look at the elbow: the hard weight step tears the outside (edge max {:.1}× the rest) and pushes the inside \
             through itself. patchrelax restores the edge lengths best (mean error {:.3}, max {:.2}; Delta Mush {:.3}, \
             {:.2}) and keeps the bulges, the Laplacian shrinks the limb. But patchrelax ends with more inverted faces \
             ({}) than the input ({}), Delta Mush ({}) or the Laplacian ({}): restoring the rest lengths on the inside \
             of a 90° bend folds the skin into a pleat, which the smooth-bend orientation reference counts as \
             inverted. That claim did not hold here for the default settings. With fold-free steps \
             (`--max-face-turn 45`: no face turns more than 45° from its input orientation; off by default) {} faces \
             are inverted, the input's count, and the mean edge error {:.3} is still below Delta Mush's; but the edges \
             the hard step stretches across the inside corner stay long (edge max {:.1} vs {:.2} without it): \
             shortening them to their rest length needs the extra skin to fold, which the guard forbids. It is an \
             option, not the default.",
            input.edge_error_max,
            method.edge_error,
            method.edge_error_max,
            mush.edge_error,
            mush.edge_error_max,
            method.inverted_faces,
            input.inverted_faces,
            mush.inverted_faces,
            lap.inverted_faces,
            row(t, FOLD_FREE).inverted_faces,
            row(t, FOLD_FREE).edge_error,
            row(t, FOLD_FREE).edge_error_max,
            method.edge_error_max,
        ),
        "volume" => format!(
            "Look at the silhouettes: uniform Laplacian smoothing shrinks the sphere ({}), span-aware smoothing in 3D \
             (α 0, β 0) as much ({}), and the surface blend 0.8 keeps most of it ({}). In rigging mode (α 1) \
             patchrelax stays within {} / {} (β 0.8 / 0). Delta Mush, bound on the clean sphere, is best on edge \
             error, span variation and distance to the sphere; Taubin keeps volume ({}) but leaves the clumps.",
            pct(lap.volume_change),
            pct(row(t, "patchrelax a0 b0").volume_change),
            pct(method.volume_change),
            pct(row(t, "patchrelax a1 b0.8").volume_change),
            pct(row(t, "patchrelax a1 b0").volume_change),
            pct(taubin.volume_change),
        ),
        _ => String::new(),
    }
}

fn main() {
    let docs = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs".to_string()));
    let mut md = String::from(
        "# patchrelax vs baselines on the talk's four figures\n\n\
         Generated by `cargo run --release -p patchrelax-scenes --example docs -- docs/` (this command regenerates \
         the panels in `docs/img/` and this page; numbers change only when the method or a baseline changes, except \
         the wall times). Each panel shows input | uniform Laplacian | Delta Mush | patchrelax with one camera; faces \
         are coloured by the mean log2 ratio of their edge lengths to the rest (white = rest length, blue = shorter, \
         red = longer; same range in the four tiles).\n\n\
         Columns: **edge err** / **edge max** mean / max `|l / l_ref − 1|` against the ground truth where the scenario \
         has one (else the rest); **inverted** faces whose normal opposes the reference's; **vol change** on closed \
         meshes; **span var** mean `|ln(r / r_ref)|` of opposite-spoke ratios along quad edge loops against the \
         reference, **span vs in** the same against the input; **truth dist** mean distance to the ground truth and \
         **max disp** largest move from the input, both in mean rest edge lengths; **ms** wall time including \
         precompute (2-core machine, shared). Every iterative method gets the scenario's iteration count (Taubin: \
         that many λ|μ pairs; Delta Mush: that many smoothing steps, bound on the rest). The cotangent baseline clamps \
         negative cotangents (unclamped, it diverged on the clumped inputs). The note under each table is computed: \
         the best non-input row per column, ties within 2 %.\n\n",
    );
    for scenario in all_scenarios(Size::Large) {
        let table = compare(&scenario);
        let path = write_panel(&docs.join("img"), &scenario, &table).expect("write panel");
        println!("{}\nwrote {}", table.to_text(), path.display());
        let _ = write!(
            md,
            "## {}\n\n![{} panel](img/{}.png)\n\n{}\n\n```text\n{}```\n\n",
            scenario.name,
            scenario.name,
            scenario.name,
            guide(&table),
            table.to_text()
        );
    }
    md.push_str(&convergence_section());
    md.push_str(
        "## Left out / measured but not shown\n\n\
         * An annulus whose rings densify geometrically towards the hole was the first edge-flows input. Its grading \
         is nearly conformal, which uniform Laplacian smoothing already preserves, while span-aware smoothing (α 0, \
         3D mode) contracted the circular loops towards the hole; the figure uses straight loops instead.\n\
         * The volume figure uses a generated cube-sphere; the bunny of tests/data/ (triangles) is not read.\n",
    );
    std::fs::write(docs.join("comparison.md"), md).expect("write comparison.md");
}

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
fn convergence_section() -> String {
    let ks = [10u32, 20, 25, 30, 40, 60, 100, 200];
    let mut md = String::from(
        "## Convergence and fold-free steps (issue 12)\n\n\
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
    for scenario in [
        patchrelax_scenes::clumping(Size::Large, patchrelax_scenes::DEFAULT_SEED),
        patchrelax_scenes::articulation(Size::Large, patchrelax_scenes::DEFAULT_SEED),
    ] {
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
         faster too, so it is off by default. With acceleration as the default, `tests/stability.rs` (K = 400) \
         still fails on the pawn's β = 0.8 rows (with `frames` it ends above its starting max error; RMS 0.086 → \
         0.078 and 0.066, short of the halving the test asks), so it is not a default; before the residual restart \
         was added (restart also when the longest step grows) five β = 0.8 rows drifted, the pawn to 6.3 mean \
         edges. The fold guard keeps the input's own folds, so on clumped cloth it \
         leaves inversions the plain method removes (35 of 79 at 90°), and on articulation the edges stretched across \
         the inside corner stay long (edge max about 14 at every cone, 1.15 without it: restoring them needs a \
         fold). An opt-in for poses whose folds the relaxation would create. Cost per iteration (torus, 100k \
         points, 2 threads, `cargo run --release -p patchrelax --example throughput -- 2`): nesterov 0.8–0.9× the \
         plain iteration's vertex-iterations per CPU second, the fold guard at 45° 0.55–0.7× (a face pass per \
         iteration plus the limiting rounds; that noisy torus limits steps every iteration).\n\n",
    );
    md
}
