//! The scenario generators are deterministic, the comparison reproduces the direction of each claim that held when
//! measured (asserted with margin, small sizes), and panels are the promised size and not blank.

use patchrelax_scenes::compare::{DELTA_MUSH, INPUT, LAPLACIAN, METHOD};
use patchrelax_scenes::panel::{PANEL_HEIGHT, PANEL_WIDTH, TILE_HEIGHT, TILES, panel_size};
use patchrelax_scenes::{
    ComparisonTable, DEFAULT_SEED, Scenario, Size, all_scenarios, articulation, clumping, compare, comparison_panel,
    edge_flows, focus, volume,
};

type Generator = fn(Size, u64) -> Scenario;
const GENERATORS: [Generator; 4] = [edge_flows, clumping, articulation, volume];

fn row<'a>(table: &'a ComparisonTable, method: &str) -> &'a patchrelax_scenes::MethodResult {
    let r = table.row(method).unwrap_or_else(|| panic!("no row {method}"));
    assert!(r.error.is_none(), "{method} failed: {:?}", r.error);
    r
}

#[test]
fn generators_are_deterministic_and_seeded() {
    for generate in GENERATORS {
        let (a, b, c) = (generate(Size::Small, 5), generate(Size::Small, 5), generate(Size::Small, 6));
        assert_eq!((&a.rest, &a.pose, &a.ground_truth), (&b.rest, &b.pose, &b.ground_truth), "{}", a.name);
        assert_eq!((&a.counts, &a.indices), (&b.counts, &b.indices));
        assert_ne!(a.pose, c.pose, "{}: the seed must matter", a.name);
        assert_eq!(a.settings.iterations, a.iterations);
        a.stencils();
        assert!(generate(Size::Large, 5).rest.len() > a.rest.len());
    }
    assert_eq!(all_scenarios(Size::Small).len(), 6);
}

#[test]
fn edge_flows_keeps_the_input_spacing_that_uniform_weights_even_out() {
    let table = compare(&edge_flows(Size::Small, 1));
    let (method, laplacian) = (row(&table, METHOD), row(&table, LAPLACIAN));
    assert!(method.span_variation_input < 0.7 * laplacian.span_variation_input, "{}", table.to_text());
    // Uniform weights drift the loops towards even spacing; the method stays nearer the noise-free graded sheet.
    let (m, l) = (method.truth_distance.unwrap(), laplacian.truth_distance.unwrap());
    assert!(m < 0.7 * l, "{}", table.to_text());
    assert!(m < row(&table, INPUT).truth_distance.unwrap());
}

#[test]
fn clumping_is_restored_and_nearly_all_inversions_removed() {
    for seed in 1..=3 {
        let table = compare(&clumping(Size::Small, seed));
        let (input, method) = (row(&table, INPUT), row(&table, METHOD));
        assert!(input.inverted_faces > 10, "the scenario must start with inversions");
        // Measured: 0–2 inversions left at this size, depending on the seed.
        assert!(method.inverted_faces * 10 <= input.inverted_faces, "{}", table.to_text());
        assert!(method.edge_error < 0.5 * input.edge_error, "{}", table.to_text());
        assert!(method.edge_error < 0.5 * row(&table, LAPLACIAN).edge_error, "{}", table.to_text());
        assert!(method.span_variation < 0.5 * row(&table, LAPLACIAN).span_variation, "{}", table.to_text());
    }
}

#[test]
fn clumping_at_docs_size_ends_with_no_inversions() {
    let table = compare(&clumping(Size::Large, DEFAULT_SEED));
    assert_eq!(row(&table, METHOD).inverted_faces, 0, "{}", table.to_text());
    assert!(row(&table, INPUT).inverted_faces > 50);
}

#[test]
fn articulation_restores_edge_lengths_better_than_smoothing() {
    let table = compare(&articulation(Size::Small, 1));
    let (input, method) = (row(&table, INPUT), row(&table, METHOD));
    assert!(method.edge_error_max < 0.2 * input.edge_error_max, "{}", table.to_text());
    assert!(method.edge_error < 0.5 * row(&table, LAPLACIAN).edge_error, "{}", table.to_text());
    assert!(method.span_variation < row(&table, DELTA_MUSH).span_variation, "{}", table.to_text());
}

#[test]
fn volume_surface_blend_loses_less_volume_than_laplacian() {
    let table = compare(&volume(Size::Small, 1));
    let main = row(&table, METHOD).volume_change.unwrap();
    let laplacian = row(&table, LAPLACIAN).volume_change.unwrap();
    let pure_3d = row(&table, "patchrelax a0 b0").volume_change.unwrap();
    assert!(laplacian < -0.1, "smoothing must show shrinkage: {}", table.to_text());
    assert!(main.abs() < 0.5 * laplacian.abs(), "{}", table.to_text());
    assert!(main.abs() < 0.5 * pure_3d.abs(), "{}", table.to_text());
    assert_eq!(row(&table, METHOD).inverted_faces, 0);
}

#[test]
fn table_serialises_and_prints_a_verdict() {
    let table = compare(&volume(Size::Small, 1));
    let json = serde_json::to_string(&table).unwrap();
    assert!(json.contains("\"rows\"") && json.contains("\"volumeChange\"") && !json.contains("\"points\":["));
    let text = table.to_text();
    assert!(text.contains("note: best per column:") && text.lines().count() >= table.rows.len() + 4, "{text}");
}

#[test]
fn panel_has_the_expected_size_and_is_not_blank() {
    let scenario = clumping(Size::Small, 1);
    let image = comparison_panel(&scenario, &compare(&scenario));
    assert_eq!((image.width, image.height), (PANEL_WIDTH, PANEL_HEIGHT));
    let background = &image.rgba[0..4];
    let differing = image.rgba.chunks(4).filter(|p| *p != background).count();
    assert!(differing > image.rgba.len() / 4 / 5, "only {differing} non-background pixels");
    let mut colours: Vec<&[u8]> = image.rgba.chunks(4).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 50, "{} colours", colours.len());
}

#[test]
fn panel_constants_are_the_render_layout_of_two_rows_of_five_tiles() {
    assert_eq!(TILES.len(), 5);
    assert_eq!(panel_size(TILES.len(), true), (PANEL_WIDTH, PANEL_HEIGHT));
    assert_eq!(panel_size(TILES.len(), false), (PANEL_WIDTH, TILE_HEIGHT + 13 + 37));
}

#[test]
fn every_scenario_has_a_close_up_region_on_its_mesh_where_the_input_is_distorted() {
    for scenario in all_scenarios(Size::Large) {
        let f = focus(&scenario).unwrap_or_else(|| panic!("{} has no close-up", scenario.name));
        let c = glam::DVec3::from_array(f.center);
        let inside = scenario.pose.iter().filter(|p| (**p - c).length() <= f.radius).count();
        // A region of interest, not the whole mesh: some vertices, but well under all of them.
        assert!(inside >= 8 && inside < scenario.pose.len() / 2, "{}: {inside} vertices in the ball", scenario.name);
    }
    // The clumps are found in the data: the worst clump of the cloth is a compressed region of the input.
    let scenario = clumping(Size::Large, DEFAULT_SEED);
    let f = focus(&scenario).unwrap();
    let c = glam::DVec3::from_array(f.center);
    let near: Vec<usize> =
        (0..scenario.pose.len()).filter(|&v| (scenario.pose[v] - c).length() < 0.3 * f.radius).collect();
    let spread = |pts: &[glam::DVec3]| {
        let m = near.iter().map(|&v| pts[v]).sum::<glam::DVec3>() / near.len() as f64;
        near.iter().map(|&v| (pts[v] - m).length()).sum::<f64>() / near.len() as f64
    };
    assert!(near.len() >= 3 && spread(&scenario.pose) < 0.5 * spread(&scenario.rest), "the input is clumped there");
}

#[test]
fn clumping_with_nesterov_beats_the_plain_run_in_a_third_to_a_half_of_the_iterations() {
    use patchrelax_scenes::clumping::PLAIN;
    // Nesterov is the default at α = 1. Measured with the spoke transfer: in the same 60 iterations it ends 24 % below
    // the plain loop (seed 1: 0.118 vs 0.154) and removes every inversion where the plain loop keeps 13.
    for seed in 1..=3 {
        let table = compare(&clumping(Size::Small, seed));
        let (method, plain) = (row(&table, METHOD), row(&table, PLAIN));
        assert!(method.edge_error < 0.9 * plain.edge_error, "{}", table.to_text());
        assert!(method.inverted_faces <= plain.inverted_faces, "{}", table.to_text());
    }
    let table = compare(&clumping(Size::Large, DEFAULT_SEED));
    let (method, plain) = (row(&table, METHOD), row(&table, PLAIN));
    assert_eq!(table.iterations, 100);
    assert!(method.edge_error < 0.9 * plain.edge_error, "{}", table.to_text());
    assert_eq!(method.inverted_faces, 0, "{}", table.to_text());
}

#[test]
fn articulation_fold_free_keeps_the_inputs_inversions_and_the_best_edge_error() {
    use patchrelax_scenes::articulation::FOLD_FREE;
    for seed in [1, DEFAULT_SEED] {
        let table = compare(&articulation(Size::Small, seed));
        let (input, method, guarded) = (row(&table, INPUT), row(&table, METHOD), row(&table, FOLD_FREE));
        assert!(guarded.inverted_faces <= input.inverted_faces, "{}", table.to_text());
        assert!(guarded.inverted_faces < method.inverted_faces, "{}", table.to_text());
        // The guard trades edge error for inversions: the default run (spoke transfer) restores edge lengths better.
        assert!(method.edge_error < guarded.edge_error, "{}", table.to_text());
    }
    // Docs size (measured: 0.0963 and 12 inverted vs Delta Mush 0.1046 and 38, input 12, plain 52).
    let table = compare(&articulation(Size::Large, DEFAULT_SEED));
    let (input, guarded) = (row(&table, INPUT), row(&table, FOLD_FREE));
    assert!(guarded.inverted_faces <= input.inverted_faces, "{}", table.to_text());
    assert!(guarded.edge_error < 0.95 * row(&table, DELTA_MUSH).edge_error, "{}", table.to_text());
}

/// Volume: the rigging run (α 1, rest = the sphere, β 0.8) is still converging at the scenario's K = 40; with
/// Nesterov acceleration (the default at α = 1) in the same 40 iterations it beats Delta Mush and Corrective Smooth
/// on edge error and distance and keeps the volume (measured with the spoke transfer: 0.022 vs 0.034 / 0.036,
/// distance 0.195 vs 0.258 / 0.254, −0.05 %; the plain loop 0.043).
#[test]
fn volume_rigging_run_with_nesterov_beats_delta_mush_and_keeps_the_volume() {
    use patchrelax_scenes::compare::CORRECTIVE_SMOOTH;
    use patchrelax_scenes::volume::ACCELERATED;
    let table = compare(&volume(Size::Large, DEFAULT_SEED));
    let (fast, plain) = (row(&table, ACCELERATED), row(&table, "patchrelax a1 b0.8"));
    let (mush, cs) = (row(&table, DELTA_MUSH), row(&table, CORRECTIVE_SMOOTH));
    assert_eq!(table.iterations, 40);
    assert!(fast.edge_error < 0.7 * mush.edge_error.min(cs.edge_error), "{}", table.to_text());
    assert!(fast.edge_error < 0.6 * plain.edge_error, "{}", table.to_text());
    let dist = |r: &patchrelax_scenes::MethodResult| r.truth_distance.unwrap();
    assert!(dist(fast) < 0.9 * dist(mush).min(dist(cs)), "{}", table.to_text());
    assert!(fast.volume_change.unwrap().abs() < 0.002, "{}", table.to_text());
    assert_eq!(fast.inverted_faces, 0, "{}", table.to_text());
}
