//! Defaults against the literal method (issue 12, "no accuracy lost to stability"; measured by
//! `examples/literal.rs`, `docs/comparison.md`). Mirrored boundary weights everywhere made the free cloth border of
//! `clumping` converge slower than the literal half-disk weights (K = 100: 0.108 vs 0.089); the default
//! `BoundaryWeights::Curled` mirrors only curled boundary stars and matches the literal method there.

use patchrelax::metrics::edge_length_error;
use patchrelax::{BoundaryWeights, Rest, RestSettings, Settings, SurfaceMode, relax};
use patchrelax_scenes::{DEFAULT_SEED, Scenario, Size, clumping, volume};

/// Mean edge error against the scenario's reference after `iterations`, with the scenario's settings (defaults) or
/// their literal counterparts (same rotation mode, α, β, pins).
fn edge_error(sc: &Scenario, iterations: u32, literal: bool) -> f64 {
    let (rs, s) = if literal {
        (
            RestSettings { rotation_mode: sc.rest_settings.rotation_mode, ..RestSettings::literal() },
            Settings { surface_mode: SurfaceMode::Lift, rotation_smoothing: false, iterations, ..sc.settings.clone() },
        )
    } else {
        (sc.rest_settings, Settings { iterations, ..sc.settings.clone() })
    };
    run(sc, &rs, &s)
}

fn run(sc: &Scenario, rs: &RestSettings, s: &Settings) -> f64 {
    let st = sc.stencils();
    let rest = Rest::new(&st, &sc.rest, rs).unwrap();
    let mut x = sc.pose.clone();
    relax(&st, &rest, &mut x, s).unwrap();
    edge_length_error(&st, &x, sc.reference()).unwrap().mean
}

#[test]
fn curled_boundary_weights_match_the_literal_method_on_clumping_where_mirrored_ones_trail() {
    let sc = clumping(Size::Large, DEFAULT_SEED);
    assert_eq!(RestSettings::default().boundary_weights, BoundaryWeights::Curled);
    let mirrored = RestSettings { boundary_weights: BoundaryWeights::Mirrored, ..sc.rest_settings };
    for k in [100, 200] {
        let (d, l) = (edge_error(&sc, k, false), edge_error(&sc, k, true));
        let m = run(&sc, &mirrored, &Settings { iterations: k, ..sc.settings.clone() });
        eprintln!("clumping K {k} edge error: defaults {d:.4}, literal {l:.4}, mirrored {m:.4}");
        assert!(d <= 1.02 * l, "K {k}: defaults {d} vs literal {l}");
        assert!(d < 0.9 * m, "K {k}: curled {d} vs mirrored {m}");
    }
}

#[test]
fn defaults_cost_at_most_three_percent_on_the_clumped_sphere() {
    let sc = volume(Size::Large, DEFAULT_SEED);
    let runs = std::iter::once(sc.settings.clone()).chain(sc.variants.iter().map(|(_, s)| s.clone()));
    for s in runs {
        let sc = Scenario { settings: s.clone(), ..sc.clone() };
        let (d, l) = (edge_error(&sc, sc.iterations, false), edge_error(&sc, sc.iterations, true));
        assert!(d <= 1.03 * l, "alpha {} beta {}: defaults {d} vs literal {l}", s.alpha, s.surface_blend);
    }
}
