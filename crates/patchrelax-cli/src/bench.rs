//! `patchrelax bench`: an end-to-end timing run. Generates a noisy quad torus of about `--vertices` points with
//! `--frames` time samples and its clean rest prim, writes it as `.usdc` with openusd (fine as input: openusd
//! reads its own crate files), runs the same job as `relax` into a `.usda`, and reports the total time, the
//! read / relax / write shares, frames per second and the peak memory (VmHWM).

use crate::relax::run_job;
use crate::{CliResult, init_threads, shapes};
use clap::Args;
use patchrelax_usd::Job;
use patchrelax_usd::openusd::sdf::Value;
use patchrelax_usd::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

const EXAMPLES: &str = "\
Examples:
  patchrelax bench
  patchrelax bench --vertices 20000 --frames 10 --iterations 10 --threads 2
  patchrelax bench --keep /tmp/bench     # keep bench.usdc and bench.relaxed.usda";

/// Time a full relax run (read .usdc, relax every frame, write .usda) on a generated animated torus.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct BenchArgs {
    /// Approximate number of mesh points.
    #[arg(long, default_value_t = 100_000, allow_negative_numbers = true)]
    pub vertices: usize,
    /// Number of time samples.
    #[arg(long, default_value_t = 48, allow_negative_numbers = true)]
    pub frames: usize,
    /// Relaxation iterations per frame.
    #[arg(long, default_value_t = 20, allow_negative_numbers = true)]
    pub iterations: i32,
    /// Worker threads, 1 to 4 x the available cores (default: one per core).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::parse_threads)]
    pub threads: Option<usize>,
    /// Keep the generated files in this folder instead of a temporary one.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
}

/// Peak resident memory of this process (VmHWM) in bytes, if the kernel reports it.
fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Reset the peak so VmHWM measures the job, not the scene generation (Linux `clear_refs` 5).
fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", b"5").is_ok()
}

fn mib(bytes: u64) -> String {
    format!("{:.0} MiB", bytes as f64 / (1024.0 * 1024.0))
}

pub fn run(args: BenchArgs) -> CliResult {
    init_threads(args.threads)?;
    if args.vertices < 16 || args.frames == 0 || args.iterations < 1 {
        return Err("bench needs --vertices >= 16, --frames >= 1 and --iterations >= 1".into());
    }
    let (dir, temporary) = match &args.keep {
        Some(d) => (d.clone(), false),
        None => (std::env::temp_dir().join(format!("patchrelax-bench-{}", std::process::id())), true),
    };
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: cannot create folder: {e}", dir.display()))?;
    let result = bench(&args, &dir);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

fn bench(args: &BenchArgs, dir: &std::path::Path) -> CliResult {
    // Major segments twice the minor ones: quads of similar shape.
    let nv = ((2.0 * args.vertices as f64).sqrt().round() as usize).max(4);
    let nu = (args.vertices as f64 / nv as f64).round().max(4.0) as usize;
    let n = nu * nv;
    let t = Instant::now();
    let (counts, indices) = shapes::quads(nu, nv, true, false);
    let rest = shapes::torus(nu, nv);
    let noise = 0.25 * std::f64::consts::TAU * 0.35 / nu as f64;
    let input = dir.join("bench.usdc");
    {
        let samples: Vec<(f64, Vec<[f32; 3]>)> =
            (0..args.frames).map(|k| ((k + 1) as f64, shapes::torus_pose(&rest, k, noise))).collect();
        let e = |e: patchrelax_usd::Error| e.to_string();
        let mut s = Scene::new();
        s.metadata("startTimeCode", Value::Double(1.0))
            .metadata("endTimeCode", Value::Double(args.frames as f64))
            .metadata("timeCodesPerSecond", Value::Double(24.0))
            .metadata("upAxis", Value::token("Z"));
        s.def("/Bench", "Xform").map_err(e)?;
        s.mesh("/Bench/Torus", &counts, &indices, None, &samples).map_err(e)?;
        s.mesh("/Bench/Rest", &counts, &indices, Some(&rest), &[]).map_err(e)?;
        s.patch_relax("/Bench/Torus", &[("iterations", Value::Int(args.iterations))], Some("/Bench/Rest"))
            .map_err(e)?;
        s.write(&input).map_err(e)?;
    }
    let generate = t.elapsed().as_secs_f64();
    let generate_peak = peak_memory();
    let reset = reset_peak_memory();

    let job = Job { input: input.clone(), output: dir.join("bench.relaxed.usda"), ..Job::default() };
    let report = run_job(&job)?;
    let peak = peak_memory();

    let size = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    let tm = &report.timings;
    let total = tm.total.max(f64::MIN_POSITIVE);
    let share = |x: f64| format!("{x:>7.2} s  {:>5.1} %", 100.0 * x / total);
    let frames = report.totals.frames;
    println!(
        "bench: torus {nu} x {nv} = {n} points, {} quads, {frames} frames, {} iterations, {} threads",
        counts.len(),
        args.iterations,
        rayon::current_num_threads()
    );
    println!(
        "input  {} ({}, generated in {generate:.2} s)   output {} ({})",
        input.display(),
        mib(size(&input)),
        job.output.display(),
        mib(size(&job.output))
    );
    println!("open      {}", share(tm.open));
    println!("read      {}", share(tm.read));
    println!(
        "relax     {}   ({:.1} frames/s, {:.1} M vertex-iterations/s)",
        share(tm.relax),
        frames as f64 / tm.relax.max(1e-9),
        (n * frames) as f64 * args.iterations as f64 / tm.relax.max(1e-9) / 1e6
    );
    println!("derived   {}", share(tm.derived));
    println!("write     {}", share(tm.write));
    println!("total     {total:>7.2} s            {:.2} frames/s end to end", frames as f64 / total);
    match (peak, reset) {
        (Some(p), true) => println!(
            "peak memory (VmHWM) during the job {}; while generating the scene {}",
            mib(p),
            generate_peak.map(mib).unwrap_or_else(|| "?".into())
        ),
        (Some(p), false) => println!("peak memory (VmHWM, including scene generation) {}", mib(p)),
        (None, _) => println!("peak memory: /proc/self/status not available"),
    }
    Ok(())
}
