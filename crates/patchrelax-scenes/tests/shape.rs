//! The shape-preserving modeling mode's rows (`shape.rs`) against Taubin on the two smoothing scenarios,
//! at the size `docs/comparison.md` reports: each asserted direction is one that held when measured, with margin.

use patchrelax_scenes::compare::{METHOD, TAUBIN};
use patchrelax_scenes::shape::{PASS_BAND, shape_runs, transfer_label};
use patchrelax_scenes::{ComparisonTable, DEFAULT_SEED, MethodResult, Size, compare, edge_flows, volume};

fn row<'a>(table: &'a ComparisonTable, method: &str) -> &'a MethodResult {
    let r = table.row(method).unwrap_or_else(|| panic!("no row {method}"));
    assert!(r.error.is_none(), "{method} failed: {:?}", r.error);
    r
}

#[test]
fn lambda_mu_beats_taubin_on_the_clumped_sphere_and_keeps_its_volume() {
    let scenario = volume(Size::Large, DEFAULT_SEED);
    let runs = shape_runs(&scenario);
    assert_eq!(runs.len(), 1, "rest is the clean sphere: no prefilter row");
    let table = compare(&scenario);
    let (shape, taubin, plain) = (row(&table, &runs[0].0), row(&table, TAUBIN), row(&table, "patchrelax a0 b0"));
    let dist = |r: &MethodResult| r.truth_distance.unwrap();
    let vol = |r: &MethodResult| r.volume_change.unwrap().abs();
    eprintln!("{}", table.to_text());
    assert!(dist(shape) < 0.97 * dist(taubin), "distance {} vs Taubin {}", dist(shape), dist(taubin));
    assert!(shape.span_variation < 0.95 * taubin.span_variation);
    assert!(vol(shape) <= 0.01 && vol(plain) > 0.2, "volume change {} (plain smoothing {})", vol(shape), vol(plain));
    assert_eq!(runs[0].2.pass_band, PASS_BAND);
}

#[test]
fn prefiltered_layout_beats_taubin_on_distance_and_drops_the_noise_from_the_spacing() {
    let scenario = edge_flows(Size::Large, DEFAULT_SEED);
    let runs = shape_runs(&scenario);
    assert_eq!(runs.len(), 3);
    let table = compare(&scenario);
    let (taubin, plain) = (row(&table, TAUBIN), row(&table, METHOD));
    for (_, rest, _) in &runs {
        assert_eq!(rest.layout_prefilter, scenario.iterations);
    }
    for (label, _, _) in runs.iter().filter(|(_, _, s)| s.alpha == 0.0) {
        let shape = row(&table, label);
        let dist = shape.truth_distance.unwrap();
        assert!(dist < 0.95 * taubin.truth_distance.unwrap(), "{label}: distance {dist} vs Taubin");
        assert!(shape.span_variation < 0.25 * plain.span_variation, "{label}: span variation {}", shape.span_variation);
    }
}

/// Transferring the prefiltered layout (α 1) instead of smoothing with its weights converges to the filtered layout:
/// Taubin's spacing (a tie on span variation, measured 0.0098 vs 0.0098) from closer to the sheet than Taubin itself
/// (measured 0.0771 vs 0.0804), where the α 0 row keeps 16 % more span variation (0.0114).
#[test]
fn transferring_the_prefiltered_layout_ties_taubin_on_span_variation_and_beats_it_on_distance() {
    let scenario = edge_flows(Size::Large, DEFAULT_SEED);
    let table = compare(&scenario);
    let pre = scenario.iterations;
    let (taubin, transfer, smooth) =
        (row(&table, TAUBIN), row(&table, &transfer_label(pre)), row(&table, &format!("patchrelax pre{pre}")));
    eprintln!("{}", table.to_text());
    assert!(transfer.span_variation <= 1.02 * taubin.span_variation, "span {} vs Taubin", transfer.span_variation);
    assert!(transfer.span_variation < 0.95 * smooth.span_variation, "span {} vs alpha 0", transfer.span_variation);
    let dist = transfer.truth_distance.unwrap();
    assert!(dist < 0.98 * taubin.truth_distance.unwrap(), "distance {dist} vs Taubin");
    assert!(transfer.edge_error <= 1.02 * taubin.edge_error, "edge error {} vs Taubin", transfer.edge_error);
}
