//! ALGORITHM.md §13 as a test: pose = rest + Gaussian noise (σ = 0.05 mean edge), α = 1, K = 400 iterations.
//! With the default settings no run may end above its starting error, on every mesh × rotation × boundary × β row of
//! the table; the literal method (kept selectable) is shown to diverge on the same data, so the test can fail.

mod common;

use common::{Config, Rng, mean_edge, read_usda};
use glam::DVec3;
use patchrelax::{Rest, RotationMode, Settings, Stencils, relax};

const K: u32 = 400;

struct Case {
    stencils: Stencils,
    rest: Vec<DVec3>,
    noisy: Vec<DVec3>,
    unit: f64,
}

fn case(name: &str) -> Case {
    let mesh = read_usda(name);
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let unit = mean_edge(&stencils, &mesh.points);
    let mut rng = Rng::new(7);
    let noisy = mesh.points.iter().map(|p| *p + 0.05 * unit * rng.gaussian3()).collect();
    Case { stencils, rest: mesh.points, noisy, unit }
}

fn error(c: &Case, x: &[DVec3]) -> f64 {
    x.iter().zip(&c.rest).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max) / c.unit
}

fn run(c: &Case, s: &Config) -> f64 {
    let rest = Rest::new(&c.stencils, &c.rest, &s.rest).unwrap();
    let mut x = c.noisy.clone();
    relax(&c.stencils, &rest, &mut x, &s.run).unwrap();
    assert!(x.iter().all(|p| p.is_finite()));
    error(c, &x)
}

fn table(base: &Config) -> Vec<(String, f64, f64)> {
    let mut rows = Vec::new();
    for name in ["suzanne_cc0.usda", "suzanne_cc1.usda", "osd_catmark_pawn.usda", "bunny_npm.usda"] {
        let c = case(name);
        let start = error(&c, &c.noisy);
        for rotation_mode in [RotationMode::Frames, RotationMode::Fit] {
            for pin_boundary in [false, true] {
                for surface_blend in [0.0, 0.8, 1.0] {
                    let run_settings = Settings { iterations: K, pin_boundary, surface_blend, ..base.run.clone() };
                    let s = base.rotation(rotation_mode).with(run_settings);
                    let label = format!("{name} {rotation_mode:?} pinned={pin_boundary} beta={surface_blend}");
                    rows.push((label, start, run(&c, &s)));
                }
            }
        }
    }
    rows
}

#[test]
fn defaults_never_end_above_the_starting_error_on_the_stability_table() {
    let rows = table(&Config::default());
    let bad: Vec<_> = rows.iter().filter(|(_, start, end)| end > start).collect();
    assert!(bad.is_empty(), "unstable rows: {bad:#?}");
}

#[test]
fn literal_method_diverges_on_the_same_table() {
    let rows = table(&Config::literal());
    let worst = rows.iter().map(|(_, start, end)| end / start).fold(0.0, f64::max);
    assert!(worst > 10.0, "the literal method was expected to diverge (worst growth {worst})");
}

#[test]
fn closed_meshes_restore_well_below_the_noise_in_3d_mode() {
    for name in ["osd_catmark_pawn.usda", "bunny_npm.usda"] {
        let c = case(name);
        let end = run(&c, &Config::default().with(Settings { iterations: K, ..Settings::default() }));
        assert!(end < 0.25 * error(&c, &c.noisy), "{name}: {end}");
    }
}
