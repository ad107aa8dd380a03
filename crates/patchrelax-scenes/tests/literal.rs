//! Defaults against the literal method (issue 12, "no accuracy lost to stability"; measured by
//! `examples/literal.rs`, `docs/comparison.md`): where the defaults trail the literal method it is convergence speed
//! (mirrored boundary weights on the free cloth border), not the accuracy they converge to.

use patchrelax::metrics::edge_length_error;
use patchrelax::{Rest, RestSettings, Settings, SurfaceMode, relax};
use patchrelax_scenes::{DEFAULT_SEED, Scenario, Size, clumping, volume};

/// Mean edge error against the scenario's reference after `iterations`, with the scenario's settings (defaults) or
/// their literal counterparts (same rotation mode, α, β, pins).
fn edge_error(sc: &Scenario, iterations: u32, literal: bool) -> f64 {
    let st = sc.stencils();
    let (rs, s) = if literal {
        (
            RestSettings { rotation_mode: sc.rest_settings.rotation_mode, ..RestSettings::literal() },
            Settings { surface_mode: SurfaceMode::Lift, rotation_smoothing: false, iterations, ..sc.settings.clone() },
        )
    } else {
        (sc.rest_settings, Settings { iterations, ..sc.settings.clone() })
    };
    let rest = Rest::new(&st, &sc.rest, &rs).unwrap();
    let mut x = sc.pose.clone();
    relax(&st, &rest, &mut x, &s).unwrap();
    edge_length_error(&st, &x, sc.reference()).unwrap().mean
}

#[test]
fn defaults_trail_the_literal_method_on_clumping_only_until_converged() {
    let sc = clumping(Size::Large, DEFAULT_SEED);
    let (d100, l100) = (edge_error(&sc, 100, false), edge_error(&sc, 100, true));
    let (d400, l400) = (edge_error(&sc, 400, false), edge_error(&sc, 400, true));
    eprintln!(
        "clumping edge error: K 100 defaults {d100:.4} literal {l100:.4}; K 400 defaults {d400:.4} literal {l400:.4}"
    );
    assert!(d100 > 1.1 * l100, "the K = 100 gap closed ({d100} vs {l100}): update docs/comparison.md");
    assert!(d400 < 0.95 * l400, "defaults at K = 400 {d400} vs literal {l400}");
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
