//! Throughput of the relaxation core against the uniform-Laplacian baseline (docs/method.md §8, §11).
//!
//! Meshes: a 100k-vertex quad torus (400 × 250, seeded noise) and a 1M-vertex quad grid (1000 × 1000, seeded noise).
//! Measured separately: setup (`Stencils::from_polygons` + `Rest::new`, which compiles the plan), and the
//! per-iteration cost of the uniform Laplacian baseline and of the method — defaults in 3D mode (`Settings::default()`,
//! α = 1), the literal method, surface mode (β = 0.8) and the `fit` rotation — each through `relax` (block kernels)
//! and, for the first three, through `reference::relax` (the scalar reference code) in the same process, on 1 and 2
//! rayon threads. Throughput is in vertex-iterations per second (`Throughput::Elements(vertices ×
//! iterations)`); each timed call also pays the API's point conversion and buffer copies once. Before the
//! benchmarks it prints the heap bytes per vertex of `Stencils`, `Rest` and the two f64 point buffers; after them a
//! summary table from the per-call wall times (best and median call, ratios to the reference and to the Laplacian,
//! 2-thread speed-ups, setup in iterations), which is more robust than means on a shared machine.
//!
//! `cargo bench -p patchrelax` (a few minutes); filter with e.g. `cargo bench -p patchrelax -- torus`.

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use glam::DVec3;
use patchrelax::baselines::{SmoothParams, smooth_uniform};
use patchrelax::{Rest, RestSettings, RotationMode, Settings, Stencils, reference, relax};
use patchrelax_meshgen::{Wrap, grid_points, quad_grid, torus_point, turn};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// A polygon mesh with a rest shape and a pose to relax.
struct Mesh {
    name: &'static str,
    counts: Vec<i32>,
    indices: Vec<i32>,
    rest: Vec<DVec3>,
    pose: Vec<DVec3>,
    /// Iterations per timed call.
    iterations: u32,
}

/// Tiny linear congruential generator (Knuth's MMIX constants): seeded, reproducible noise without a rand crate.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [−1, 1).
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn jitter(&mut self, amplitude: f64) -> DVec3 {
        DVec3::new(self.next(), self.next(), self.next()) * amplitude
    }
}

/// 400 × 250 quad torus (R = 3, r = 1; the lattice's columns run about the axis): rest with 5 % edge-length noise,
/// pose twisted and with 20 % noise.
fn torus() -> Mesh {
    let (nu, nv) = (400, 250);
    let (counts, indices) = quad_grid(nu, nv, Wrap::Both).into_parts();
    let mut rng = Lcg(0x5eed);
    let edge = std::f64::consts::TAU / nv as f64;
    let at = |u: usize, v: usize, twist: f64| {
        let a = turn(u, nu);
        torus_point(3.0, 1.0, a, turn(v, nv) + twist * a.sin())
    };
    let rest = grid_points(nu, nv, |u, v| at(u, v, 0.0) + rng.jitter(0.05 * edge));
    let pose = grid_points(nu, nv, |u, v| at(u, v, 0.3) + rng.jitter(0.2 * edge));
    Mesh { name: "torus100k", counts, indices, rest, pose, iterations: 10 }
}

/// 1000 × 1000 planar quad grid (unit spacing): rest with 5 % noise, pose bent into a shallow bowl with 20 % noise.
fn grid() -> Mesh {
    let n = 1000;
    let (counts, indices) = quad_grid(n, n, Wrap::Open).into_parts();
    let mut rng = Lcg(0xbeef);
    let at = |i: usize| DVec3::new((i % n) as f64, (i / n) as f64, 0.0);
    let rest: Vec<DVec3> = (0..n * n).map(|i| at(i) + rng.jitter(0.05)).collect();
    let pose: Vec<DVec3> = (0..n * n)
        .map(|i| {
            let p = at(i) - DVec3::new(500.0, 500.0, 0.0);
            at(i) + DVec3::new(0.0, 0.0, 2e-4 * p.length_squared()) + rng.jitter(0.2)
        })
        .collect();
    Mesh { name: "grid1M", counts, indices, rest, pose, iterations: 4 }
}

fn setup(mesh: &Mesh) -> (Stencils, Rest) {
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.rest.len()).expect("valid bench mesh");
    let rest = Rest::new(&stencils, &mesh.rest, &RestSettings::default()).expect("valid bench rest");
    (stencils, rest)
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool")
}

/// Heap bytes per vertex of the state: topology, rest data, and the two f64 point buffers of a Jacobi loop.
fn print_memory(mesh: &Mesh) {
    let (stencils, rest) = setup(mesh);
    let n = mesh.rest.len() as f64;
    let (s, r) = (stencils.heap_bytes() as f64 / n, rest.heap_bytes() as f64 / n);
    let points = 2.0 * std::mem::size_of::<DVec3>() as f64;
    println!(
        "memory {}: {} vertices, {} spokes; bytes/vertex: stencils {s:.1}, rest {r:.1}, state beyond points {:.1}, \
         f64 point buffers {points:.1}, total {:.1}",
        mesh.name,
        mesh.rest.len(),
        stencils.spoke_count(),
        s + r,
        s + r + points,
    );
}

/// Per-call wall and CPU times of every benchmark, for the summary table printed at the end. Criterion's own report
/// gives wall-time means; on a shared, loaded machine the best call and the CPU time (summed over the process's
/// threads from `/proc/self/task/*/schedstat`, Linux only) are more telling.
#[derive(Default)]
struct Timings(RefCell<BTreeMap<String, Vec<(f64, f64)>>>);

/// Summary of one benchmark's calls, in seconds per call.
struct Summary {
    best: f64,
    median: f64,
    /// Median CPU time over all threads (NaN where `/proc` is unavailable).
    cpu: f64,
}

impl Timings {
    /// A criterion `iter_custom` body: `iters` calls of `run` on a fresh `input()` each, recording each call.
    fn time<I, O>(&self, key: &str, iters: u64, input: impl Fn() -> I, run: impl Fn(I) -> O) -> Duration {
        let mut total = Duration::ZERO;
        let mut calls = self.0.borrow_mut();
        let calls = calls.entry(key.to_string()).or_default();
        for _ in 0..iters {
            let data = input();
            let cpu = patchrelax::clock::cpu_seconds();
            let start = Instant::now();
            black_box(run(data));
            let elapsed = start.elapsed();
            calls.push((elapsed.as_secs_f64(), patchrelax::clock::cpu_seconds() - cpu));
            total += elapsed;
        }
        total
    }

    fn stats(&self, key: &str) -> Option<Summary> {
        let calls = self.0.borrow();
        let calls = calls.get(key)?;
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let wall: Vec<f64> = calls.iter().map(|c| c.0).collect();
        (!wall.is_empty()).then(|| Summary {
            best: wall.iter().copied().fold(f64::INFINITY, f64::min),
            median: median(wall),
            cpu: median(calls.iter().map(|c| c.1).collect()),
        })
    }
}

fn bench_setup(c: &mut Criterion, mesh: &Mesh, timings: &Timings) {
    let mut group = c.benchmark_group(format!("setup/{}", mesh.name));
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    group.sampling_mode(SamplingMode::Flat);
    group.throughput(Throughput::Elements(mesh.rest.len() as u64));
    let n = mesh.rest.len();
    group.bench_function("stencils", |b| {
        b.iter_custom(|iters| {
            timings.time(
                &format!("{}/stencils", mesh.name),
                iters,
                || (),
                |_| Stencils::from_polygons(&mesh.counts, &mesh.indices, n).expect("valid bench mesh"),
            )
        })
    });
    let (stencils, _) = setup(mesh);
    group.bench_function("rest", |b| {
        b.iter_custom(|iters| {
            timings.time(
                &format!("{}/rest", mesh.name),
                iters,
                || (),
                |_| Rest::new(&stencils, &mesh.rest, &RestSettings::default()).expect("valid bench rest"),
            )
        })
    });
    group.bench_function("stencils+rest", |b| {
        b.iter_custom(|iters| timings.time(&format!("{}/setup", mesh.name), iters, || (), |_| setup(mesh)))
    });
    group.finish();
}

/// What one iteration benchmark runs.
enum Run {
    Laplacian(SmoothParams),
    /// `relax`: the compiled plan's block kernels (and the exact path for the other vertices), with the rest built
    /// for these rest settings.
    Kernels(RestSettings, Settings),
    /// `reference::relax`: the scalar per-vertex code for every vertex.
    Reference(RestSettings, Settings),
}

/// The configurations of the table, each with its reference where the kernels cover it.
fn runs(k: u32) -> Vec<(&'static str, Run)> {
    let d = Settings { iterations: k, ..Settings::default() };
    let literal = Settings { iterations: k, ..Settings::literal() };
    let surface = Settings { iterations: k, surface_blend: 0.8, ..Settings::default() };
    let (rd, rl) = (RestSettings::default(), RestSettings::literal());
    let rf = RestSettings { rotation_mode: RotationMode::Fit, ..rd };
    vec![
        ("laplacian", Run::Laplacian(SmoothParams { iterations: k, lambda: 0.5, pin_boundary: false })),
        ("method3d", Run::Kernels(rd, d.clone())),
        ("method3d-reference", Run::Reference(rd, d.clone())),
        ("literal", Run::Kernels(rl, literal.clone())),
        ("literal-reference", Run::Reference(rl, literal)),
        ("surface", Run::Kernels(rd, surface.clone())),
        ("surface-reference", Run::Reference(rd, surface)),
        ("fit", Run::Kernels(rf, d)),
    ]
}

fn bench_iterations(c: &mut Criterion, mesh: &Mesh, timings: &Timings) {
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.rest.len()).expect("valid bench mesh");
    let frames = Rest::new(&stencils, &mesh.rest, &RestSettings::default()).expect("valid bench rest");
    let fit_settings = RestSettings { rotation_mode: RotationMode::Fit, ..RestSettings::default() };
    let fit = Rest::new(&stencils, &mesh.rest, &fit_settings).expect("valid bench rest");
    let literal = Rest::new(&stencils, &mesh.rest, &RestSettings::literal()).expect("valid bench rest");
    let k = mesh.iterations;
    let mut group = c.benchmark_group(format!("iterate/{}", mesh.name));
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    group.sampling_mode(SamplingMode::Flat);
    group.throughput(Throughput::Elements(mesh.rest.len() as u64 * k as u64));
    let rest_for = |r: &RestSettings| match r {
        r if *r == fit_settings => &fit,
        r if *r == RestSettings::literal() => &literal,
        _ => &frames,
    };
    for threads in [1, 2] {
        let pool = pool(threads);
        for (name, run) in runs(k) {
            group.bench_with_input(BenchmarkId::new(name, threads), &threads, |b, _| {
                b.iter_custom(|iters| {
                    timings.time(
                        &format!("{}/{name}/{threads}", mesh.name),
                        iters,
                        || mesh.pose.clone(),
                        |mut x| {
                            pool.install(|| match &run {
                                Run::Laplacian(p) => {
                                    smooth_uniform(&stencils, &mut x, p).expect("valid bench input");
                                }
                                Run::Kernels(r, s) => {
                                    relax(&stencils, rest_for(r), &mut x, s).expect("valid bench input");
                                }
                                Run::Reference(r, s) => {
                                    reference::relax(&stencils, rest_for(r), &mut x, s).expect("valid bench input");
                                }
                            });
                            x
                        },
                    )
                })
            });
        }
    }
    group.finish();
}

/// The summary table: per-iteration wall time (best and median call) and CPU time, throughput, ratios to the
/// reference and to the Laplacian, 2-thread speed-ups, setup in iterations.
fn print_summary(meshes: &[Mesh], timings: &Timings) {
    println!("\nsummary: per iteration; M/s = 10^6 vertex-iterations per second; cpu = all threads");
    println!("SIMD level of the block kernels: {}", patchrelax::simd_level());
    println!(
        "{:<32} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9}",
        "benchmark", "best ms", "median ms", "cpu ms", "best M/s", "med M/s", "cpu M/s"
    );
    let names: Vec<&str> = runs(1).into_iter().map(|(n, _)| n).collect();
    for mesh in meshes {
        let (n, k) = (mesh.rest.len() as f64, mesh.iterations as f64);
        let get = |key: &str| timings.stats(&format!("{}/{key}", mesh.name));
        let per_it = |key: &str| get(key).map(|s| Summary { best: s.best / k, median: s.median / k, cpu: s.cpu / k });
        for key in ["stencils", "rest", "setup"] {
            if let Some(s) = get(key) {
                println!(
                    "{:<32} {:>10} {:>10} {:>10}",
                    format!("{}/{key}", mesh.name),
                    ms(s.best),
                    ms(s.median),
                    ms(s.cpu)
                );
            }
        }
        for name in &names {
            for threads in [1, 2] {
                if let Some(s) = per_it(&format!("{name}/{threads}")) {
                    println!(
                        "{:<32} {:>10} {:>10} {:>10} {:>9.1} {:>9.1} {:>9.1}",
                        format!("{}/{name}/{threads}t", mesh.name),
                        ms(s.best),
                        ms(s.median),
                        ms(s.cpu),
                        n / s.best / 1e6,
                        n / s.median / 1e6,
                        n / s.cpu / 1e6,
                    );
                }
            }
        }
        for threads in [1, 2] {
            for name in ["method3d", "literal", "surface", "fit"] {
                let ratio = |base: &str| {
                    let (a, b) = (per_it(&format!("{name}/{threads}"))?, per_it(&format!("{base}/{threads}"))?);
                    Some(format!(
                        "best {:.2}, median {:.2}, cpu {:.2}",
                        b.best / a.best,
                        b.median / a.median,
                        b.cpu / a.cpu
                    ))
                };
                let reference =
                    ratio(&format!("{name}-reference")).map_or(String::new(), |r| format!("; ÷ reference: {r}"));
                if let Some(l) = ratio("laplacian") {
                    println!("  {} {threads}t: {name} throughput ÷ Laplacian: {l}{reference}", mesh.name);
                }
            }
        }
        for name in &names {
            if let (Some(one), Some(two)) = (per_it(&format!("{name}/1")), per_it(&format!("{name}/2"))) {
                println!(
                    "  {}: {name} 2-thread wall speed-up: best {:.2}x, median {:.2}x; cpu(1t)/cpu(2t) {:.2}",
                    mesh.name,
                    one.best / two.best,
                    one.median / two.median,
                    one.cpu / two.cpu
                );
            }
        }
        if let (Some(s), Some(it)) = (get("setup"), per_it("method3d/2")) {
            println!(
                "  {}: setup = {:.1} method3d 2t iterations (best), {:.1} (median)",
                mesh.name,
                s.best / it.best,
                s.median / it.median
            );
        }
    }
}

fn ms(seconds: f64) -> String {
    format!("{:.3}", seconds * 1e3)
}

fn main() {
    let meshes = [torus(), grid()];
    for mesh in &meshes {
        print_memory(mesh);
    }
    let timings = Timings::default();
    let mut c = Criterion::default().configure_from_args();
    for mesh in &meshes {
        bench_setup(&mut c, mesh, &timings);
        bench_iterations(&mut c, mesh, &timings);
    }
    c.final_summary();
    print_summary(&meshes, &timings);
}
