//! `docs/comparison.md` and its panels, generated from the large scenarios: one section per scenario with its
//! panel (overview and close-up rows), a reading guide whose every number and verdict is computed from the measured
//! table (so it stays true when the method or a baseline changes), and the table itself. Written by
//! `patchrelax compare --doc DIR` (`scripts/gen-comparison`); rows added to the tables (new method variants) appear
//! in the tables and in the guides' variant lines without a change here.

use crate::compare::{CORRECTIVE_SMOOTH, ComparisonTable, DELTA_MUSH, INPUT, LAPLACIAN, METHOD, MethodResult, TAUBIN};
use crate::panel::{TILE_HEIGHT, TILE_WIDTH, comparison_panel};
use crate::scenario::Scenario;
use patchrelax_render::Image;
use std::fmt::Write;

/// The command that regenerates the page, as the page names it.
pub const COMMAND: &str = "scripts/gen-comparison";

/// The page and its panels (`img/<scenario>.png`, relative to the page).
pub struct ComparisonPage {
    pub markdown: String,
    pub panels: Vec<(String, Image)>,
}

fn row<'a>(t: &'a ComparisonTable, m: &str) -> Option<&'a MethodResult> {
    t.row(m).filter(|r| r.error.is_none())
}

/// The successful non-input row that minimises `key` (first in table order on ties).
fn best(t: &ComparisonTable, key: impl Fn(&MethodResult) -> Option<f64>) -> Option<&MethodResult> {
    t.rows.iter().filter(|r| r.method != INPUT && r.error.is_none()).fold(None, |b: Option<&MethodResult>, r| {
        match (b.and_then(&key), key(r)) {
            (_, None) => b,
            (Some(kb), Some(kr)) if kb <= kr => b,
            _ => Some(r),
        }
    })
}

fn ours(r: &MethodResult) -> bool {
    r.method.starts_with(METHOD)
}

fn f3(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}

/// A measured value with 3 decimals, 4 below 0.1 (so that two values the tie margin separates print apart).
fn num(v: f64) -> String {
    if v.abs() < 0.1 { format!("{v:.4}") } else { format!("{v:.3}") }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{:+.1} %", 100.0 * v))
}

/// "edge error 0.095 (max 1.15), 52 inverted" of a row, or "-" when the row is missing.
fn summary(r: Option<&MethodResult>) -> String {
    r.map_or("-".into(), |r| {
        format!("edge error {:.3} (max {:.2}), {} inverted", r.edge_error, r.edge_error_max, r.inverted_faces)
    })
}

/// One sentence naming the best row on a column and how patchrelax's main row compares: against the best other
/// method when patchrelax leads (its main row or a variant row, an option named in the table), with "not met here"
/// when another method is better by more than the 2 % tie margin.
fn verdict(t: &ComparisonTable, what: &str, key: impl Fn(&MethodResult) -> Option<f64> + Copy) -> String {
    let (Some(b), Some(m)) = (best(t, key), row(t, METHOD)) else {
        return String::new();
    };
    let (kb, km) = (key(b).unwrap_or(f64::NAN), key(m).unwrap_or(f64::NAN));
    if b.method == METHOD {
        let other = t.rows.iter().filter(|r| !ours(r) && r.method != INPUT && r.error.is_none());
        let next = other.filter_map(|r| key(r).map(|k| (k, r))).min_by(|a, b| a.0.total_cmp(&b.0));
        return match next {
            Some((k, r)) => format!("Best {what}: patchrelax ({}; next {} {}). ", num(km), r.method, num(k)),
            None => format!("Best {what}: patchrelax ({}). ", num(km)),
        };
    }
    if ours(b) {
        // A variant (an option of the method, named in the table) leads: met with that option, not by the defaults
        // (a tie when the best other method is within the margin).
        let other = t.rows.iter().filter(|r| !ours(r) && r.method != INPUT && r.error.is_none());
        let next = other.filter_map(|r| key(r).map(|k| (k, r))).min_by(|a, b| a.0.total_cmp(&b.0));
        let outcome = match next {
            Some((k, _)) if k <= kb * 1.02 => "a tie (within 2 %) with that option",
            _ => "met with that option",
        };
        let next = next.map_or(String::new(), |(k, r)| format!("; best other method {} {}", r.method, num(k)));
        return format!(
            "Best {what}: {} ({}{next}): {outcome}; the default row gives {}. ",
            b.method,
            num(kb),
            num(km)
        );
    }
    if km <= kb * 1.02 {
        return format!("Best {what}: {} ({}), patchrelax {}: a tie (within 2 %). ", b.method, num(kb), num(km));
    }
    // A variant within the tie margin of the best other method: tied with that option.
    let tied = t.rows.iter().filter(|r| ours(r) && r.error.is_none()).filter_map(|r| key(r).map(|k| (k, r)));
    match tied.filter(|(k, _)| *k <= kb * 1.02).min_by(|a, b| a.0.total_cmp(&b.0)) {
        Some((k, r)) => format!(
            "Best {what}: {} ({}), {} {}: a tie (within 2 %) with that option; the default row gives {}. ",
            b.method,
            num(kb),
            r.method,
            num(k),
            num(km)
        ),
        None => format!("Best {what}: {} ({}), patchrelax {}: not met here. ", b.method, num(kb), num(km)),
    }
}

/// Variant rows of the method (`patchrelax …` other than the main row), one clause each.
fn variants(t: &ComparisonTable) -> String {
    let v: Vec<String> = t
        .rows
        .iter()
        .filter(|r| ours(r) && r.method != METHOD && r.error.is_none())
        .map(|r| format!("{}: {}", r.method, summary(Some(r))))
        .collect();
    if v.is_empty() { String::new() } else { format!(" Variants — {}.", v.join("; ")) }
}

/// The reading guide of one scenario's panel and table.
fn guide(t: &ComparisonTable) -> String {
    let (input, method, lap, mush, cs, taubin) = (
        row(t, INPUT),
        row(t, METHOD),
        row(t, LAPLACIAN),
        row(t, DELTA_MUSH),
        row(t, CORRECTIVE_SMOOTH),
        row(t, TAUBIN),
    );
    let inv = |r: Option<&MethodResult>| r.map_or("-".into(), |r| r.inverted_faces.to_string());
    let mut s = String::new();
    match t.scenario.as_str() {
        "edge_flows" => {
            let _ = write!(
                s,
                "Look at the dense columns at the left border (close-up row): uniform Laplacian smoothing widens them \
                 (red) as it evens the spacing out, patchrelax keeps them (span change against the input {} vs \
                 Laplacian {}; mean distance to the noise-free sheet {} vs {} edge lengths). The blue in the smoothed \
                 tiles is the noise bumps being flattened. Delta Mush and Corrective Smooth return the input unchanged \
                 here (pose = rest), which is why they 'win' the span-vs-input column. ",
                f3(method.map(|r| r.span_variation_input)),
                f3(lap.map(|r| r.span_variation_input)),
                f3(method.and_then(|r| r.truth_distance)),
                f3(lap.and_then(|r| r.truth_distance)),
            );
            s.push_str(&verdict(t, "distance to the noise-free sheet", |r| r.truth_distance));
            s.push_str(&verdict(t, "span variation against it", |r| Some(r.span_variation)));
            s.push_str(&verdict(t, "edge error", |r| Some(r.edge_error)));
            if best(t, |r| r.truth_distance).is_some_and(|b| b.method == TAUBIN) {
                s.push_str(
                    "A likely cause, from earlier measurements: span-aware weights computed on the noisy rest keep \
                     its in-plane jitter as if it were intended spacing.",
                );
            }
        }
        "clumping" => {
            let _ = write!(
                s,
                "Look at the attractor clumps and the folded quads of the input ({} inverted); the close-up row shows \
                 the worst clump. The Laplacian removes the folds but shrinks the cloth (blue everywhere, {}). Delta \
                 Mush: {}; Corrective Smooth (length-weighted): {}; patchrelax (fit rotation): {}. ",
                inv(input),
                summary(lap),
                summary(mush),
                summary(cs),
                summary(method),
            );
            s.push_str(&verdict(t, "edge error", |r| Some(r.edge_error)));
            s.push_str(&verdict(t, "distance to the ground truth", |r| r.truth_distance));
        }
        "articulation" => {
            let _ = write!(
                s,
                "Look at the elbow (close-up row): the hard weight step tears the outside (edge max {:.1}× the rest) \
                 and pushes the inside through itself. patchrelax: {}; Delta Mush: {}; Corrective Smooth \
                 (length-weighted): {}; Laplacian: {} (it shrinks the limb). ",
                input.map_or(f64::NAN, |r| r.edge_error_max),
                summary(method),
                summary(mush),
                summary(cs),
                summary(lap),
            );
            s.push_str(&verdict(t, "edge error", |r| Some(r.edge_error)));
            match (method, input) {
                (Some(m), Some(i)) if m.inverted_faces > i.inverted_faces => {
                    let _ = write!(
                        s,
                        "But patchrelax ends with more inverted faces ({}) than the input ({}): restoring the rest \
                         lengths on the inside of a 90° bend folds the skin into a pleat (the dark crease in the \
                         close-up), which the smooth-bend orientation reference counts as inverted. The claim that \
                         relaxing removes the folds does not hold here.",
                        m.inverted_faces, i.inverted_faces
                    );
                }
                (Some(m), Some(i)) => {
                    let _ = write!(
                        s,
                        "patchrelax ends with no more inverted faces than the input ({} vs {}).",
                        m.inverted_faces, i.inverted_faces
                    );
                }
                _ => {}
            }
        }
        "volume" => {
            let _ = write!(
                s,
                "Look at the silhouettes and at the worst clump (close-up row, seen along its normal): uniform \
                 Laplacian smoothing shrinks the sphere ({}), span-aware smoothing in 3D (α 0, β 0) as much ({}), \
                 and the surface blend 0.8 keeps most of it ({}). In rigging mode (α 1) patchrelax changes the volume \
                 by {} / {} (β 0.8 / 0). Taubin keeps volume ({}) but leaves the clumps ({} inverted). ",
                pct(lap.and_then(|r| r.volume_change)),
                pct(row(t, "patchrelax a0 b0").and_then(|r| r.volume_change)),
                pct(method.and_then(|r| r.volume_change)),
                pct(row(t, "patchrelax a1 b0.8").and_then(|r| r.volume_change)),
                pct(row(t, "patchrelax a1 b0").and_then(|r| r.volume_change)),
                pct(taubin.and_then(|r| r.volume_change)),
                inv(taubin),
            );
            if let (Some(plain), Some(fast)) = (row(t, "patchrelax a1 b0.8"), row(t, crate::volume::ACCELERATED)) {
                let _ = write!(
                    s,
                    "The rigging run is still converging at K = {}: with Nesterov acceleration, same iterations \
                     ({}), it ends at {} and {} volume, against {} and {} without. ",
                    t.iterations,
                    fast.method,
                    summary(Some(fast)),
                    pct(fast.volume_change),
                    summary(Some(plain)),
                    pct(plain.volume_change),
                );
            }
            s.push_str(&verdict(t, "edge error", |r| Some(r.edge_error)));
            s.push_str(&verdict(t, "|volume change|", |r| r.volume_change.map(f64::abs)));
            s.push_str(&verdict(t, "span variation", |r| Some(r.span_variation)));
            s.push_str(&verdict(t, "distance to the sphere", |r| r.truth_distance));
            s.push_str("(The default row is the talk's Fig. 4 run, α 0 β 0.8.)");
        }
        "limb" | "tube" => {
            s.push_str(&verdict(t, "joint edge error", |r| r.joint_edge_error));
            s.push_str(&verdict(t, "rigid parts moved", |r| r.rigid_moved));
            s.push_str(&verdict(t, "inverted faces", |r| Some(r.inverted_faces as f64)));
            s.push_str(
                "(The default row runs the defaults to their limit; the peers run the scenario's 20 iterations, near \
                 their best joint error: docs/rigging.md compares every K in 10-200.)",
            );
        }
        _ => {}
    }
    if t.scenario != "volume" {
        s.push_str(&variants(t));
    }
    s.trim_end().to_string()
}

/// The whole page for `scenarios` and their measured `tables` (same order), with one panel per scenario.
pub fn comparison_page(scenarios: &[Scenario], tables: &[ComparisonTable]) -> ComparisonPage {
    comparison_page_with(scenarios, tables, "")
}

/// [`comparison_page`] with `extra` sections (markdown, e.g. [`crate::convergence_doc::convergence_section`])
/// before the closing "left out" section.
pub fn comparison_page_with(scenarios: &[Scenario], tables: &[ComparisonTable], extra: &str) -> ComparisonPage {
    let mut md = format!(
        "# patchrelax vs baselines on the talk's four figures\n\n\
         Generated by `{COMMAND}` (`patchrelax compare --size large --doc docs`), which regenerates this page and the \
         panels in `docs/img/`; rerun it after any change to the method or a baseline (numbers change only then, \
         except the wall times, and every sentence below is computed from the tables).\n\n\
         Each panel has five tiles per row: input | uniform Laplacian | Delta Mush | Corrective Smooth \
         (length-weighted) | patchrelax. The top row frames all five meshes with one camera; the bottom row is a \
         close-up of the region named in its captions (the elbow, the worst clump, the dense border), through one \
         camera for the whole row. Faces are coloured by the mean log2 ratio of their edge lengths to the rest \
         (white = rest length, blue = shorter, red = longer) with one colour range for all ten tiles. The panels are \
         drawn by the same side-by-side renderer as `patchrelax render A.usda B.usda --focus … --range …` \
         ({TILE_WIDTH}×{TILE_HEIGHT} tiles, 256-colour PNGs).\n\n\
         Columns: **edge err** / **edge max** mean / max `|l / l_ref − 1|` against the ground truth where the scenario \
         has one (else the rest); **inverted** faces whose normal opposes the reference's; **vol change** on closed \
         meshes; **span var** mean `|ln(r / r_ref)|` of opposite-spoke ratios along quad edge loops against the \
         reference, **span vs in** the same against the input; **truth dist** mean distance to the ground truth and \
         **max disp** largest move from the input, both in mean rest edge lengths; **ms** wall time including \
         precompute (2-core machine, shared). Every iterative method gets the scenario's iteration count (Taubin: \
         that many λ|μ pairs; Delta Mush and Corrective Smooth: that many smoothing steps, bound on the rest). \
         **corrective smooth lw** is Blender's Corrective Smooth modifier with the length-weighted smooth type, \
         reimplemented from `MOD_correctivesmooth.cc` (`patchrelax::baselines::corrective_smooth`: factor 0.5, \
         angle-weighted corner frames). The cotangent baseline clamps negative cotangents (unclamped, it diverged on \
         the clumped inputs). The note under each table is computed: the best non-input row per column, ties within \
         2 %.\n\n",
    );
    let mut panels = Vec::with_capacity(scenarios.len());
    for (scenario, table) in scenarios.iter().zip(tables) {
        let file = format!("img/{}.png", scenario.name);
        let _ = write!(
            md,
            "## {}\n\n![{} panel]({file})\n\n{}\n\n```text\n{}```\n\n",
            scenario.name,
            scenario.name,
            guide(table),
            table.to_text()
        );
        panels.push((file, comparison_panel(scenario, table)));
    }
    md.push_str(extra);
    md.push_str(
        "## Left out / measured but not shown\n\n\
         * The shape-preserving modeling mode (`--pass-band`, `--layout-prefilter`) and the defaults-vs-literal \
         comparison are measured notes with their commands in [modeling.md](modeling.md).\n\
         * edge_flows span variation is tied, not beaten: `pre60 a1` transfers the prefiltered layout, i.e. converges \
         to Taubin's spacing (the prefilter is Taubin pairs), and smoothing with the prefiltered weights (`pre60`, \
         α 0) stays behind at its fixed point, since span-aware weights reproduce a star exactly only when its \
         opposite spokes are collinear. The variants tried are in [modeling.md](modeling.md).\n\
         * The volume rows that win (`a1 b0.8 nesterov`) are rigging mode against the clean sphere with the \
         acceleration option; the default row is the talk's Fig. 4 run (α 0, β 0.8) and does not win there, \
         hence \"met with that option\" in the guide.\n\
         * An annulus whose rings densify geometrically towards the hole was the first edge-flows input. Its grading \
         is nearly conformal, which uniform Laplacian smoothing already preserves, while span-aware smoothing (α 0, \
         3D mode) contracted the circular loops towards the hole; the figure uses straight loops instead.\n\
         * The volume figure uses a generated cube-sphere; the bunny of tests/data/ (triangles) is not read.\n",
    );
    ComparisonPage { markdown: md, panels }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Size, all_scenarios, compare};

    #[test]
    fn page_has_a_section_panel_and_table_per_scenario_and_names_its_command() {
        let scenarios = all_scenarios(Size::Small);
        let tables: Vec<ComparisonTable> = scenarios.iter().map(compare).collect();
        let page = comparison_page(&scenarios, &tables);
        assert!(page.markdown.contains(COMMAND));
        for s in &scenarios {
            assert!(page.markdown.contains(&format!("## {}\n\n![{} panel](img/{}.png)", s.name, s.name, s.name)));
            assert!(page.markdown.contains(&format!("{}: {}", s.name, s.description)), "{} table missing", s.name);
        }
        assert_eq!(
            page.panels.iter().map(|(f, _)| f.as_str()).collect::<Vec<_>>(),
            [
                "img/edge_flows.png",
                "img/clumping.png",
                "img/articulation.png",
                "img/volume.png",
                "img/limb.png",
                "img/tube.png"
            ]
        );
        assert!(!page.markdown.contains("NaN"), "a number the guide quotes is missing");
    }

    #[test]
    fn verdict_says_not_met_only_when_a_peer_is_better_by_more_than_the_tie_margin() {
        let mut t = compare(&crate::edge_flows(Size::Small, 1));
        let m = t.rows.iter().position(|r| r.method == METHOD).unwrap();
        let l = t.rows.iter().position(|r| r.method == LAPLACIAN).unwrap();
        t.rows[m].edge_error = 0.100;
        for r in t.rows.iter_mut().filter(|r| r.method != METHOD) {
            r.edge_error = 1.0;
        }
        t.rows[l].edge_error = 0.099;
        let v = verdict(&t, "edge error", |r| Some(r.edge_error));
        assert!(v.contains("a tie") && !v.contains("not met"), "a 1 % lead is a tie: {v}");
        t.rows[l].edge_error = 0.090;
        let v = verdict(&t, "edge error", |r| Some(r.edge_error));
        assert!(v.contains("laplacian") && v.contains("not met"), "{v}");
        // A variant row within the margin of the best peer: tied with that option, named.
        let o = t.rows.iter().position(|r| r.method != METHOD && ours(r)).expect("edge_flows has variant rows");
        t.rows[o].edge_error = 0.0915;
        let v = verdict(&t, "edge error", |r| Some(r.edge_error));
        assert!(v.contains("a tie (within 2 %) with that option") && v.contains(&t.rows[o].method), "{v}");
        t.rows[o].edge_error = 0.0925;
        let v = verdict(&t, "edge error", |r| Some(r.edge_error));
        assert!(v.contains("not met"), "a 2.8 % gap is not a tie: {v}");
        t.rows[o].edge_error = 1.0;
        t.rows[l].edge_error = 0.5;
        let v = verdict(&t, "edge error", |r| Some(r.edge_error));
        assert!(v.starts_with("Best edge error: patchrelax (0.100; next laplacian 0.500)"), "{v}");
    }
}
