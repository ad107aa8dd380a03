//! Per-iteration cost probe of the relaxation core (crates/patchrelax/BENCHMARKS.md): CPU seconds per iteration of
//! the defaults, the literal method and the uniform Laplacian on the 100k skinned limb, the defaults on a 100k quad
//! torus and a 1M quad grid, setup in iterations and heap bytes per vertex, all in one process.
//! `cargo run --release -p patchrelax-cli --example cost -- [threads] [iterations]`; `ONLY=limb` runs the limb's
//! defaults alone (for `perf record` or callgrind).

use glam::DVec3;
use patchrelax::baselines::{SmoothParams, smooth_uniform};
use patchrelax::clock::cpu_seconds;
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
use patchrelax_meshgen::{Wrap, quad_grid};
use patchrelax_scenes::limb::limb_with_points;
use patchrelax_scenes::scenario::DEFAULT_SEED;

/// Seeded jitter in [−a, a)³.
fn jitter(seed: &mut u64, a: f64) -> DVec3 {
    let mut next = || {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    DVec3::new(next(), next(), next()) * a
}

struct Case {
    counts: Vec<i32>,
    indices: Vec<i32>,
    rest: Vec<DVec3>,
    pose: Vec<DVec3>,
    rest_settings: RestSettings,
}

fn torus() -> Case {
    let (nu, nv) = (400, 250);
    let patchrelax_meshgen::Topology { counts, indices } = quad_grid(nu, nv, Wrap::Both);
    let mut seed = 0x5eed;
    let edge = std::f64::consts::TAU / nv as f64;
    let at = |u: usize, v: usize, twist: f64| {
        let (a, b) = (std::f64::consts::TAU * u as f64 / nu as f64, std::f64::consts::TAU * v as f64 / nv as f64);
        let b = b + twist * a.sin();
        DVec3::new((3.0 + b.cos()) * a.cos(), (3.0 + b.cos()) * a.sin(), b.sin())
    };
    let rest: Vec<DVec3> = (0..nu * nv).map(|i| at(i % nu, i / nu, 0.0) + jitter(&mut seed, 0.05 * edge)).collect();
    let pose: Vec<DVec3> = (0..nu * nv).map(|i| at(i % nu, i / nu, 0.3) + jitter(&mut seed, 0.2 * edge)).collect();
    Case { counts, indices, rest, pose, rest_settings: RestSettings::default() }
}

fn grid() -> Case {
    let n = 1000;
    let patchrelax_meshgen::Topology { counts, indices } = quad_grid(n, n, Wrap::Open);
    let mut seed = 0xbeef;
    let at = |i: usize| DVec3::new((i % n) as f64, (i / n) as f64, 0.0);
    let rest: Vec<DVec3> = (0..n * n).map(|i| at(i) + jitter(&mut seed, 0.05)).collect();
    let pose: Vec<DVec3> = (0..n * n)
        .map(|i| {
            let p = at(i) - DVec3::new(500.0, 500.0, 0.0);
            at(i) + DVec3::new(0.0, 0.0, 2e-4 * p.length_squared()) + jitter(&mut seed, 0.2)
        })
        .collect();
    Case { counts, indices, rest, pose, rest_settings: RestSettings::default() }
}

/// Best-of-`repeats` CPU seconds of `f`.
fn best(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let c = cpu_seconds();
            f();
            cpu_seconds() - c
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let threads: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let k: u32 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let repeats: usize = std::env::var("REPEATS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let only = std::env::var("ONLY").ok();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    println!("threads {threads}, {k} iterations per call, best of {repeats} (CPU seconds, all threads)");
    pool.install(|| {
        let points = std::env::var("POINTS").ok().and_then(|s| s.parse().ok()).unwrap_or(100_000);
        let sc = limb_with_points(points, DEFAULT_SEED, false);
        let limb = Case {
            counts: sc.counts,
            indices: sc.indices,
            rest: sc.rest,
            pose: sc.pose,
            rest_settings: sc.rest_settings,
        };
        let cases: Vec<(&str, Case)> = if only.is_some() {
            vec![("limb100k", limb)]
        } else {
            vec![("limb100k", limb), ("torus100k", torus()), ("grid1M", grid())]
        };
        for (name, case) in &cases {
            let n = case.rest.len();
            let c = cpu_seconds();
            let stencils = Stencils::from_polygons(&case.counts, &case.indices, n).unwrap();
            let rest = Rest::new(&stencils, &case.rest, &case.rest_settings).unwrap();
            let setup = cpu_seconds() - c;
            let mvits = |cpu: f64| (n as f64 * k as f64) / cpu / 1e6;
            let defaults = Settings { iterations: k, tolerance: None, ..Settings::default() };
            let mut x = case.pose.clone();
            // The hold's rest side is built by the first run: warm it before timing.
            relax(&stencils, &rest, &mut x, &Settings { iterations: 1, ..defaults.clone() }).unwrap();
            let d = best(repeats, || {
                let mut x = case.pose.clone();
                relax(&stencils, &rest, &mut x, &defaults).unwrap();
            });
            // The iterations alone, from a call of one iteration (the rigid hold's fit is once per call).
            let one = Settings { iterations: 1, ..defaults.clone() };
            let d1 = best(repeats, || {
                let mut x = case.pose.clone();
                relax(&stencils, &rest, &mut x, &one).unwrap();
            });
            let per_iteration = (d - d1) / (k - 1) as f64;
            let per_call = d1 - per_iteration;
            let lap = best(repeats, || {
                let mut x = case.pose.clone();
                smooth_uniform(&stencils, &mut x, &SmoothParams { iterations: k, ..SmoothParams::default() }).unwrap();
            });
            println!(
                "{name:<10} defaults per iteration {:.2} ms CPU ({:.2} M v-it/s, ratio to laplacian {:.3}), the hold \
                 {:.1} ms CPU per call",
                per_iteration * 1e3,
                n as f64 / per_iteration / 1e6,
                lap / k as f64 / per_iteration,
                per_call * 1e3
            );
            println!(
                "{name:<10} n {n:>8}: defaults {:>6.2} M v-it/s ({:>6.2} ms CPU/it), laplacian {:>6.1} M v-it/s, \
                 ratio {:.3}; setup {:.1} ms CPU = {:.1} iterations; heap B/vertex: stencils {:.0}, rest {:.0}",
                mvits(d),
                d / k as f64 * 1e3,
                mvits(lap),
                lap / d,
                setup * 1e3,
                setup / (d / k as f64),
                stencils.heap_bytes() as f64 / n as f64,
                rest.heap_bytes() as f64 / n as f64,
            );
            if only.is_some() || *name != "limb100k" {
                continue;
            }
            let lrest = Rest::new(&stencils, &case.rest, &RestSettings::literal()).unwrap();
            let literal = Settings { iterations: k, tolerance: None, ..Settings::literal() };
            let l = best(repeats, || {
                let mut x = case.pose.clone();
                relax(&stencils, &lrest, &mut x, &literal).unwrap();
            });
            println!("{name:<10} literal {:>6.2} M v-it/s, ratio to laplacian {:.3}", mvits(l), lap / l);
        }
    });
}
