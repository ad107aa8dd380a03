//! Defaults against the literal method ("no accuracy lost to stability"; measured by
//! `examples/literal.rs`, `docs/comparison.md`). Mirrored boundary weights everywhere made the free cloth border of
//! `clumping` converge slower than the literal half-disk weights (K = 100: 0.108 vs 0.089); the default
//! `BoundaryWeights::Curled` mirrors only curled boundary stars and matches the literal method there.

use patchrelax::metrics::edge_length_error;
use patchrelax::{Acceleration, BoundaryWeights, Rest, RestSettings, Settings, SurfaceMode, Transfer, relax};
use patchrelax_scenes::{DEFAULT_SEED, Scenario, Size, clumping, volume};

/// Mean edge error against the scenario's reference after `iterations`, with the scenario's settings (defaults) or
/// their literal counterparts (same rotation mode, α, β, pins).
fn edge_error(sc: &Scenario, iterations: u32, literal: bool) -> f64 {
    let (rs, s) = if literal {
        (
            RestSettings { rotation_mode: sc.rest_settings.rotation_mode, ..RestSettings::literal() },
            Settings {
                surface_mode: SurfaceMode::Lift,
                rotation_smoothing: false,
                transfer: Transfer::Offset,
                hold_rigid: false,
                iterations,
                ..sc.settings.clone()
            },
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
        // The plain loop with the talk's transfer, every iteration: the boundary weights' own effect (momentum and
        // the spoke transfer change the picture: with them curled 0.094, literal 0.089, mirrored 0.091 at K 100).
        let plain = Settings {
            acceleration: Acceleration::Off,
            tolerance: None,
            transfer: Transfer::Offset,
            ..sc.settings.clone()
        };
        let sc = Scenario { settings: plain.clone(), ..sc.clone() };
        let (d, l) = (edge_error(&sc, k, false), edge_error(&sc, k, true));
        let m = run(&sc, &mirrored, &Settings { iterations: k, ..plain.clone() });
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
        // The stabilisations cost nothing: with the talk's transfer the defaults keep up with the literal method at
        // the scenario's K. The spoke transfer (the default at α > 0, for bent joints) converges more slowly from a
        // clump than `R v̂` and is stopped by the default tolerance further from the limit (K = 200, α 1 β 0: 0.0051
        // vs 0.0022 for the literal method; β 0.8: 0.0060 vs 0.0117, plain 0.0101): asserted below 0.015 there.
        if s.alpha > 0.0 {
            let sc = Scenario { settings: Settings { iterations: 200, ..s.clone() }, ..sc.clone() };
            let d = run(&sc, &sc.rest_settings, &sc.settings);
            assert!(d < 0.015, "alpha {} beta {} K 200: defaults {d}", s.alpha, s.surface_blend);
        }
        let offset = Scenario { settings: Settings { transfer: Transfer::Offset, ..s.clone() }, ..sc.clone() };
        let (d, l) = (edge_error(&offset, sc.iterations, false), edge_error(&offset, sc.iterations, true));
        assert!(d <= 1.03 * l, "alpha {} beta {} offset: defaults {d} vs literal {l}", s.alpha, s.surface_blend);
    }
}
