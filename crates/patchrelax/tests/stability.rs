//! ALGORITHM.md §13 as a test: pose = rest + Gaussian noise (σ = 0.05 mean edge), α = 1, K = 400 iterations.
//! With the default settings no run may end above its starting error, on every mesh × rotation × boundary × β row of
//! the table, and every row must make real progress (the RMS error of the movable vertices at least halves; ⅘ in
//! pure surface mode); the literal method (kept selectable) is shown to diverge on the same data.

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
    error(c, &relaxed(c, s))
}

fn relaxed(c: &Case, s: &Config) -> Vec<DVec3> {
    let rest = Rest::new(&c.stencils, &c.rest, &s.rest).unwrap();
    let mut x = c.noisy.clone();
    relax(&c.stencils, &rest, &mut x, &s.run).unwrap();
    assert!(x.iter().all(|p| p.is_finite()));
    x
}

/// Root-mean-square distance to the rest (in mean edges) over the vertices the settings let move (pinned
/// boundary vertices keep their noise by definition).
fn rms_free(c: &Case, x: &[DVec3], pinned: bool) -> f64 {
    let free: Vec<usize> =
        (0..x.len()).filter(|&i| !(c.stencils.is_frozen(i) || pinned && c.stencils.is_boundary(i))).collect();
    let sum: f64 = free.iter().map(|&i| (x[i] - c.rest[i]).length_squared()).sum();
    (sum / free.len().max(1) as f64).sqrt() / c.unit
}

/// One row of the table: its label, β, the max error before and after, the free RMS error before and after.
struct Row {
    label: String,
    beta: f64,
    start: f64,
    end: f64,
    rms_start: f64,
    rms_end: f64,
}

fn progress_table(base: &Config) -> Vec<Row> {
    let mut rows = Vec::new();
    for name in ["suzanne_cc0.usda", "suzanne_cc1.usda", "osd_catmark_pawn.usda", "bunny_npm.usda"] {
        let c = case(name);
        for rotation_mode in [RotationMode::Frames, RotationMode::Fit] {
            for pin_boundary in [false, true] {
                for surface_blend in [0.0, 0.8, 1.0] {
                    let run_settings = Settings { iterations: K, pin_boundary, surface_blend, ..base.run.clone() };
                    let s = base.rotation(rotation_mode).with(run_settings);
                    let x = relaxed(&c, &s);
                    rows.push(Row {
                        label: format!("{name} {rotation_mode:?} pinned={pin_boundary} beta={surface_blend}"),
                        beta: surface_blend,
                        start: error(&c, &c.noisy),
                        end: error(&c, &x),
                        rms_start: rms_free(&c, &c.noisy, pin_boundary),
                        rms_end: rms_free(&c, &x, pin_boundary),
                    });
                }
            }
        }
    }
    rows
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
    let rows = progress_table(&Config::default());
    let bad: Vec<_> = rows.iter().filter(|r| r.end > r.start).map(|r| &r.label).collect();
    assert!(bad.is_empty(), "unstable rows: {bad:#?}");
}

/// Real progress, not just "not worse" (which a relaxer that does nothing passes): on every row the RMS distance
/// of the movable vertices to the rest at least halves. Pure surface mode (β = 1) slides along the noisy surface
/// and cannot remove the noise normal to it (about √⅓ of the RMS), so there the bound is ⅘.
#[test]
fn defaults_make_real_progress_on_every_row_of_the_stability_table() {
    let rows = progress_table(&Config::default());
    let bound = |beta: f64| if beta < 1.0 { 0.5 } else { 0.8 };
    let bad: Vec<String> = rows
        .iter()
        .filter(|r| r.rms_end > bound(r.beta) * r.rms_start)
        .map(|r| format!("{}: rms {:.4} -> {:.4} (bound {})", r.label, r.rms_start, r.rms_end, bound(r.beta)))
        .collect();
    assert!(bad.is_empty(), "rows without enough progress:\n{}", bad.join("\n"));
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
