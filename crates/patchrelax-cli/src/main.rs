//! `patchrelax`: Pixar's patch-based surface relaxation for USD stages, from the command line.
//!
//! Subcommands: `relax` (stage in, new layer out), `info` (what a stage holds), `core` (the relaxation without
//! USD, JSON in and out), `demo` (a self-contained example scene), `bench` (an end-to-end timing run), `compare`
//! (the method against the smoothing baselines on the talk's scenarios), `render` (a mesh of a stage to PNG) and
//! `farm` (a chunked shot as array jobs on Slurm or local workers, and their assembly).
//! Errors print one line on stderr and exit with status 1; usage errors exit with status 2.

mod advice;
mod bench;
mod bench_frame;
mod compare;
mod compare_shot;
mod core_cmd;
mod demo;
mod farm;
mod info;
mod live_plugin;
mod progress;
mod relax;
mod render_cmd;
mod setting_args;
mod shapes;
mod signals;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// Patch-based surface relaxation (de Goes et al., SIGGRAPH 2018) for USD meshes.
///
/// Relaxed points are written as a new layer of overrides; input files are never modified.
#[derive(Parser, Debug)]
#[command(name = "patchrelax", version, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "\
Examples:
  patchrelax relax shot.usda -o shot.relaxed.usda --preview shot.preview.usda
  patchrelax relax shot.usdc -o shot.relaxed.usda --chunk-frames 24
  patchrelax farm plan shot.usdc -o shot.relaxed.usda --chunk-frames 24 --engine slurm
  patchrelax farm assemble shot.relaxed.usda
  patchrelax info shot.usda
  patchrelax core case.json -o result.json
  patchrelax demo demo-out/
  patchrelax bench --vertices 100000 --frames 48
  patchrelax compare --json compare.json --png panels/
  patchrelax compare shot.usdc --prim /World/Char/Geo/body --rest-prim /World/Char/Rest --png cmp/
  patchrelax render shot.usda --prim /World/cloth --frame 12 --rest-prim /World/clothRest -o cloth.png";

#[derive(Subcommand, Debug)]
enum Command {
    Relax(Box<relax::RelaxArgs>),
    Info(info::InfoArgs),
    Core(core_cmd::CoreArgs),
    Demo(demo::DemoArgs),
    Bench(bench::BenchArgs),
    Compare(compare::CompareArgs),
    Render(Box<render_cmd::RenderArgs>),
    /// A chunked shot on a render farm: plan the tasks (Slurm, OpenCue, local workers), assemble the clips.
    #[command(subcommand)]
    Farm(farm::FarmCommand),
}

/// An error at the command's edge: one line for the user.
pub type CliResult<T = ()> = Result<T, String>;

/// What `patchrelax --version` prints after the name, one item per line: the version, then the git commit the binary
/// was built from when known (build.rs). The single place to add build or run-time facts (e.g. the SIMD level).
pub fn version_text() -> String {
    let mut text = env!("CARGO_PKG_VERSION").to_owned();
    let commit = env!("PATCHRELAX_GIT_COMMIT");
    if !commit.is_empty() {
        text.push_str(&format!("\ncommit {commit}"));
    }
    text.push_str(&format!("\nsimd {} (block kernels, chosen at run time)", patchrelax::simd_level()));
    text
}

fn main() -> ExitCode {
    signals::install();
    // `--version` (long form; `-V` stays the bare version). Computed at run time so that run-time facts can join
    // it; clap wants a `&'static str`, and this one string lives as long as the process anyway.
    let version: &'static str = Box::leak(version_text().into_boxed_str());
    let matches = Cli::command().long_version(version).get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    // Panics become the usual one-line error (reader panics on crafted files are already caught closer to the
    // read and name the file; this is the last line).
    patchrelax_usd::panics::quiet_panics();
    let result = patchrelax_usd::panics::caught(|| match cli.command {
        Command::Relax(args) => relax::run(*args),
        Command::Info(args) => info::run(args),
        Command::Core(args) => core_cmd::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Render(args) => render_cmd::run(*args),
        Command::Farm(cmd) => farm::run(cmd),
    })
    .unwrap_or_else(|e| Err(format!("internal error: {e}")));
    // A signal being handled ends the process with its own status, never 0.
    patchrelax_usd::output::atomic::settle();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("patchrelax: error: {}", message.replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}

/// The most `--threads` accepts: four per available core (more only adds scheduling overhead).
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Parse `--threads N`: a whole number in `1..=max_threads()`.
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let max = max_threads();
    match s.trim().parse::<i64>() {
        Ok(n) if (1..=max as i64).contains(&n) => Ok(n as usize),
        _ => Err(format!("must be a whole number from 1 to {max} (4 x the available cores), got {s:?}")),
    }
}

/// Parse a number that must be finite (time codes).
pub fn parse_finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("must be a finite number, got {s:?}")),
        Err(_) => Err(format!("{s:?} is not a number")),
    }
}

/// Parse a whole number >= 0 (iteration counts), with a message that speaks for negative values too.
pub fn parse_count(s: &str) -> Result<u32, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if (0..=u32::MAX as i64).contains(&n) => Ok(n as u32),
        _ => Err(format!("must be a whole number from 0 to {}, got {s:?}", u32::MAX)),
    }
}

/// Size rayon's global pool (`--threads`, already range-checked); absent keeps rayon's default (one thread per
/// core).
pub fn init_threads(threads: Option<usize>) -> CliResult {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| format!("cannot start {n} threads: {e}"))?;
    }
    Ok(())
}
