//! docs/method.md §13 as a test: pose = rest + Gaussian noise (σ = 0.05 mean edge), α = 1, K = 400 iterations.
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
    noisy_case(name, 0.05)
}

/// Mesh `name` with Gaussian noise of `sigma` mean edges (seed 7).
fn noisy_case(name: &str, sigma: f64) -> Case {
    let mesh = read_usda(name);
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let unit = mean_edge(&stencils, &mesh.points);
    let mut rng = Rng::new(7);
    let noisy = mesh.points.iter().map(|p| *p + sigma * unit * rng.gaussian3()).collect();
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

/// The §13 meshes (the teapot: triangles with unwelded patch seams).
const MESHES: [&str; 4] = ["suzanne_cc0.usda", "suzanne_cc1.usda", "osd_catmark_pawn.usda", "bunny_npm.usda"];

/// The §13 meshes and, with its boundary free, the teapot (two thirds of its vertices are on patch boundaries: pinned,
/// they keep their noise and the rest is out of reach).
fn with_teapot(base: &Config, sigma: f64, k: u32, rotations: &[RotationMode]) -> Vec<Row> {
    let betas = [0.0, 0.8, 1.0];
    let mut rows = table_with(base, &MESHES, sigma, k, &betas, rotations, &[false, true]);
    rows.extend(table_with(base, &["teapot_npm.usda"], sigma, k, &betas, rotations, &[false]));
    rows
}

/// One table: every mesh × rotation × boundary × β, from noise `sigma`, `k` iterations of `base`.
fn table_of(base: &Config, meshes: &[&str], sigma: f64, k: u32, betas: &[f64]) -> Vec<Row> {
    table_with(base, meshes, sigma, k, betas, &[RotationMode::Frames, RotationMode::Fit], &[false, true])
}

/// [`table_of`] for the given rotations and boundary handling only.
fn table_with(
    base: &Config,
    meshes: &[&str],
    sigma: f64,
    k: u32,
    betas: &[f64],
    rotations: &[RotationMode],
    pins: &[bool],
) -> Vec<Row> {
    let mut rows = Vec::new();
    for name in meshes {
        let c = noisy_case(name, sigma);
        for &rotation_mode in rotations {
            for &pin_boundary in pins {
                for &surface_blend in betas {
                    let run_settings = Settings { iterations: k, pin_boundary, surface_blend, ..base.run.clone() };
                    let s = base.rotation(rotation_mode).with(run_settings);
                    let x = relaxed(&c, &s);
                    rows.push(Row {
                        label: format!(
                            "{name} sigma={sigma} K={k} step={} {rotation_mode:?} pinned={pin_boundary} \
                             beta={surface_blend}",
                            base.run.step
                        ),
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

fn progress_table(base: &Config) -> Vec<Row> {
    table_of(base, &MESHES, 0.05, K, &[0.0, 0.8, 1.0])
}

fn table(base: &Config) -> Vec<(String, f64, f64)> {
    progress_table(base).into_iter().map(|r| (r.label, r.start, r.end)).collect()
}

/// Rows whose free RMS error does not at least halve. The surface mode keeps the motion along the input normal
/// partly (β < 1, `stabilise::tangent`: of isotropic noise up to about β√⅓ can stay) or entirely (β = 1: the normal
/// noise, √⅓ of the RMS, and the tangential error it induces on a noisy surface stay; measured up to 0.85 of the
/// start at K = 1000), so the bound is `max(½, 0.8 β)` for β < 1 and 0.9 at β = 1 — still real progress, which a
/// relaxer that does nothing (1.0) fails.
fn without_progress(rows: &[Row]) -> Vec<String> {
    let bound = |beta: f64| if beta < 1.0 { f64::max(0.5, 0.8 * beta) } else { 0.9 };
    rows.iter()
        .filter(|r| r.rms_end.is_nan() || r.rms_end > bound(r.beta) * r.rms_start)
        .map(|r| {
            format!(
                "{}: rms {:.4} -> {:.4} (bound {}), max {:.3} -> {:.3}",
                r.label,
                r.rms_start,
                r.rms_end,
                bound(r.beta),
                r.start,
                r.end
            )
        })
        .collect()
}

#[test]
fn defaults_never_end_above_the_starting_error_on_the_stability_table() {
    let rows = progress_table(&Config::default());
    let bad: Vec<_> = rows.iter().filter(|r| r.end > r.start).map(|r| &r.label).collect();
    assert!(bad.is_empty(), "unstable rows: {bad:#?}");
}

/// Real progress, not just "not worse" (which a relaxer that does nothing passes): on every row the RMS distance
/// of the movable vertices to the rest at least halves (see [`without_progress`] for the surface mode).
#[test]
fn defaults_make_real_progress_on_every_row_of_the_stability_table() {
    let bad = without_progress(&progress_table(&Config::default()));
    assert!(bad.is_empty(), "rows without enough progress:\n{}", bad.join("\n"));
}

/// Issue rows: K = 1000 with the teapot's unwelded seams, and the pawn's free base at β 0.7–0.9 (which grew
/// without the divergence guard: 0.94 mean edges at β 0.8).
#[test]
fn defaults_make_real_progress_at_k_1000_with_seams_and_the_pawn_rows() {
    let mut rows = with_teapot(&Config::default(), 0.05, 1000, &[RotationMode::Frames, RotationMode::Fit]);
    rows.extend(table_of(&Config::default(), &["osd_catmark_pawn.usda"], 0.05, 1000, &[0.7, 0.9]));
    let bad = without_progress(&rows);
    assert!(bad.is_empty(), "rows without enough progress:\n{}", bad.join("\n"));
    let pawn = rows.iter().find(|r| r.label.contains("pawn") && r.label.ends_with("Frames pinned=false beta=0.8"));
    assert!(pawn.unwrap().end < pawn.unwrap().start, "the pawn's free base at beta 0.8 must not grow");
}

/// The largest accepted step, τ = 0.9, makes the same progress at K = 1000 (τ = 1 is refused: it diverges).
#[test]
fn the_largest_step_is_stable_at_k_1000() {
    let base = Config::default().with(Settings { step: patchrelax::settings::MAX_STEP, ..Settings::default() });
    let bad = without_progress(&with_teapot(&base, 0.05, 1000, &[RotationMode::Frames, RotationMode::Fit]));
    assert!(bad.is_empty(), "rows without enough progress:\n{}", bad.join("\n"));
}

/// Strong noise, σ = 0.5 mean edges (folded stars everywhere), K = 1000, on the §13 meshes and the free teapot. In
/// `frames` mode the free teapot does not converge from this noise (its handle, a separate piece, keeps creeping and
/// ended 4 mean edges away): the divergence guard stops it once its motion has grown 8× and returns an iterate of
/// 0.17 RMS, so that row also needs the guard.
#[test]
fn defaults_make_real_progress_from_strong_noise_at_k_1000() {
    let rows = with_teapot(&Config::default(), 0.5, 1000, &[RotationMode::Frames, RotationMode::Fit]);
    let bad = without_progress(&rows);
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

/// The teapot's unwelded patch seams: welded (the default), every seam stays closed and the free teapot converges
/// near its rest; unwelded, its patches drift apart (the row: corners 1.1 mean edges away from σ = 0.05).
#[test]
fn welded_seams_stay_closed_and_stop_the_patches_drifting_apart() {
    let c = noisy_case("teapot_npm.usda", 0.05);
    let welded = Config::default().with(Settings { iterations: 1000, ..Settings::default() });
    // The drift is measured with the talk's transfer, plain iterations and no rigid hold: the defaults' hold keeps a
    // noisy static pose's patches in place by itself, and the spoke transfer with momentum drifts far less
    // (unwelded: 0.067 with the hold, 0.085 without, welded 0.051).
    let loose = Settings {
        iterations: 1000,
        hold_rigid: false,
        transfer: patchrelax::Transfer::Offset,
        acceleration: patchrelax::Acceleration::Off,
        ..Settings::default()
    };
    let welded_loose = Config::default().with(loose.clone());
    let unwelded = Config::default().with(Settings { weld_seams: false, ..loose });
    let rest = Rest::new(&c.stencils, &c.rest, &welded.rest).unwrap();
    assert!(rest.seams().len() > 100, "the teapot's seams were not found: {}", rest.seams().len());
    let x = relaxed(&c, &welded);
    for g in 0..rest.seams().len() {
        let group = rest.seams().group(g);
        assert!(group.iter().all(|&i| x[i as usize] == x[group[0] as usize]), "seam group {group:?} opened");
    }
    let bare = unwelded.with(Settings { divergence_guard: false, ..unwelded.run.clone() });
    assert!(error(&c, &x) < 0.1, "welded with the defaults: {}", error(&c, &x));
    let (on, off, off_bare) = (run(&c, &welded_loose), run(&c, &unwelded), run(&c, &bare));
    // Measured: welded 0.044; unwelded the divergence guard stops the drift early (0.11), without it the corners end
    // 1.9 mean edges away.
    assert!(on < 0.1 && off > 2.0 * on && off_bare > 10.0 * on, "welded {on}, unwelded {off}, unguarded {off_bare}");
}
