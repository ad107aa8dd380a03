//! Regenerates `docs/comparison.md` and its panels `docs/img/<scenario>.png` from the large scenarios:
//! `cargo run --release -p patchrelax-scenes --example docs -- docs/`
//!
//! The tables are measured on every run; the per-scenario prose quotes the measured values it relies on.

use patchrelax_scenes::compare::{DELTA_MUSH, INPUT, LAPLACIAN, METHOD, TAUBIN};
use patchrelax_scenes::{ComparisonTable, MethodResult, Size, all_scenarios, compare, write_panel};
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
             distance to the ground truth {:.2} vs {:.2} edge lengths). At the small test size 0–2 inversions remain, depending on the seed.",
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
        ),
        "articulation" => format!(
            "Look at the elbow: the hard weight step tears the outside (edge max {:.1}× the rest) and pushes the inside \
             through itself. patchrelax restores the edge lengths best (mean error {:.3}, max {:.2}; Delta Mush {:.3}, \
             {:.2}) and keeps the bulges, the Laplacian shrinks the limb. But patchrelax ends with more inverted faces \
             ({}) than the input ({}), Delta Mush ({}) or the Laplacian ({}): restoring the rest lengths on the inside \
             of a 90° bend folds the skin into a pleat, which the smooth-bend orientation reference counts as \
             inverted. That claim did not hold here.",
            input.edge_error_max,
            method.edge_error,
            method.edge_error_max,
            mush.edge_error,
            mush.edge_error_max,
            method.inverted_faces,
            input.inverted_faces,
            mush.inverted_faces,
            lap.inverted_faces,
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
    md.push_str(
        "## Left out / measured but not shown\n\n\
         * An annulus whose rings densify geometrically towards the hole was the first edge-flows input. Its grading \
         is nearly conformal, which uniform Laplacian smoothing already preserves, while span-aware smoothing (α 0, \
         3D mode) contracted the circular loops towards the hole; the figure uses straight loops instead.\n\
         * The volume figure uses a generated cube-sphere; the bunny of tests/data/ (triangles) is not read.\n",
    );
    std::fs::write(docs.join("comparison.md"), md).expect("write comparison.md");
}
