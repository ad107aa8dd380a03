//! `patchrelax bench`: an end-to-end timing run. Generates a noisy quad torus of about `--vertices` points with
//! `--frames` time samples and its clean rest prim, writes it as `.usdc` (the repaired crate writer, so
//! Pixar's USD opens it too), runs the same job as `relax` into a `.usdc` (the recommended output), and reports
//! the total time, the read / relax / write shares, frames per second and the peak memory (VmHWM). The job is then
//! run again into a `.usda`, to compare the two output formats' write time and size.
//!
//! With `--frame`, only the headline instead: the time to a finished frame on a skinned limb of about `--vertices`
//! points with the default settings, clean and with cache noise (`bench_frame`).
//!
//! Then a core throughput run on the same torus (its rest and frame 1's pose, no USD): `patchrelax::relax` with
//! `Settings::default()` and `Settings::literal()`, best of a few runs, in M vertex-iterations/s. With
//! `--peer-blender PYTHON` the same mesh goes to Blender's Corrective Smooth modifier in the same run: the mesh is
//! written to the bench folder, `crates/patchrelax-cli/peer/peer_blender.py` (embedded in the binary) is run with PYTHON, which must
//! import `bpy`, and its JSON line is tabled against ours with the ratios patchrelax / Blender. Optional; never part
//! of `scripts/test`.

use crate::relax::run_job;
use crate::{CliResult, init_threads, shapes};
use clap::Args;
use patchrelax::{Rest, RestSettings, Settings, Stencils};
use patchrelax_usd::Job;
use patchrelax_usd::authoring::Scene;
use patchrelax_usd::openusd::sdf::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

const EXAMPLES: &str = "\
Examples:
  patchrelax bench
  patchrelax bench --vertices 20000 --frames 10 --iterations 10 --threads 2
  patchrelax bench --keep /tmp/bench     # keep bench.usdc, bench.relaxed.usdc and bench.relaxed.usda
  patchrelax bench --frames 2 --peer-blender /tmp/bpy-venv/bin/python
  patchrelax bench --frame               # the time to a finished frame (100k-point skinned limb), nothing else

--peer-blender PYTHON also times Blender's Corrective Smooth (factor 0.5, the same iterations, SIMPLE and
LENGTH_WEIGHTED, rest = our rest) on the same mesh in the same run and prints the ratios patchrelax / Blender.
PYTHON must import bpy, e.g. after `python3 -m venv /tmp/bpy-venv && /tmp/bpy-venv/bin/pip install bpy` with the
Python version the bpy wheel is built for (a few hundred MB). With --keep the mesh (peer-mesh.bin) and the script
(peer_blender.py) stay in the folder, to rerun the Blender side alone: PYTHON peer_blender.py peer-mesh.bin 20 2";

/// Time a full relax run (read .usdc, relax every frame, write .usdc; then again writing .usda) on a generated
/// animated torus.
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
    /// Chunked output instead (`relax --chunk-frames N`: value clips and a .usda top layer), to measure the peak
    /// memory of a long shot; skips the .usda comparison and the core throughput table.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub chunk_frames: Option<usize>,
    /// Only the time to a finished frame: the skinned limb (about --vertices points, clean and with cache noise)
    /// relaxed with the default settings, checked against K = 1000; no USD job, no throughput table.
    #[arg(long, conflicts_with_all = ["peer_blender", "chunk_frames"])]
    pub frame: bool,
    /// Also time Blender's Corrective Smooth with this Python, which must import bpy (see below).
    #[arg(long, value_name = "PYTHON")]
    pub peer_blender: Option<PathBuf>,
}

/// The Blender side of `--peer-blender`, embedded so that an installed binary carries it.
const PEER_SCRIPT: &str = include_str!("../peer/peer_blender.py");

/// Checks that the interpreter runs and imports bpy; prints Blender's version.
const PEER_PROBE: &str = "\
import sys
try:
    import bpy
except Exception as e:
    sys.exit('cannot import bpy: %s: %s' % (type(e).__name__, e))
print(bpy.app.version_string)
";

/// Timed runs per configuration, of the core and of each smooth type in the Blender script (the best counts).
const REPEATS: usize = 10;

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

fn mib1(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

pub fn run(args: BenchArgs) -> CliResult {
    init_threads(args.threads)?;
    if args.vertices < 16 || args.frames == 0 || args.iterations < 1 {
        return Err("bench needs --vertices >= 16, --frames >= 1 and --iterations >= 1".into());
    }
    if args.frame {
        return crate::bench_frame::run(args.vertices);
    }
    // Before anything is generated or written: a peer that cannot run fails the bench at once.
    let peer = match &args.peer_blender {
        Some(python) => Some(Peer { version: probe_peer(python)?, python: python.clone() }),
        None => None,
    };
    let (dir, temporary) = match &args.keep {
        Some(d) => (d.clone(), false),
        None => (std::env::temp_dir().join(format!("patchrelax-bench-{}", std::process::id())), true),
    };
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: cannot create folder: {e}", dir.display()))?;
    let result = bench(&args, &dir, peer.as_ref());
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

fn bench(args: &BenchArgs, dir: &Path, peer: Option<&Peer>) -> CliResult {
    // Major segments twice the minor ones: quads of similar shape.
    let nv = ((2.0 * args.vertices as f64).sqrt().round() as usize).max(4);
    let nu = (args.vertices as f64 / nv as f64).round().max(4.0) as usize;
    let n = nu * nv;
    let t = Instant::now();
    let (counts, indices) = patchrelax_meshgen::torus_topology(nv, nu).into_parts();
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

    if let Some(chunk) = args.chunk_frames {
        let job = Job {
            input: input.clone(),
            output: dir.join("bench.relaxed.usda"),
            chunk_frames: Some(chunk),
            ..Job::default()
        };
        let report = run_job(&job)?;
        let peak = peak_memory();
        let tm = &report.timings;
        println!(
            "bench: torus {n} points, {} frames in value clips of {chunk}, {} iterations, {} threads: {:.2} s \
             (open {:.2}, read {:.2}, relax {:.2}, derived {:.2}, write {:.2}; {:.2} frames/s end to end)",
            report.totals.frames,
            args.iterations,
            rayon::current_num_threads(),
            tm.total,
            tm.open,
            tm.read,
            tm.relax,
            tm.derived,
            tm.write,
            report.totals.frames as f64 / tm.total.max(1e-9)
        );
        println!(
            "input {} ({}); peak memory (VmHWM) during the job {}{}",
            input.display(),
            mib(std::fs::metadata(&input).map(|m| m.len()).unwrap_or(0)),
            peak.map(mib).unwrap_or_else(|| "?".into()),
            if reset { "" } else { " (including scene generation)" }
        );
        return Ok(());
    }
    let job = Job { input: input.clone(), output: dir.join("bench.relaxed.usdc"), ..Job::default() };
    let report = run_job(&job)?;
    let peak = peak_memory();
    // The same job into the text format, for the output comparison only.
    let text = Job { output: dir.join("bench.relaxed.usda"), ..job.clone() };
    let text_report = run_job(&text)?;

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
    println!("write     {}   (.usdc, repaired and verified)", share(tm.write));
    println!("total     {total:>7.2} s            {:.2} frames/s end to end", frames as f64 / total);
    let (crate_size, text_size) = (size(&job.output), size(&text.output));
    let text_write = text_report.timings.write;
    println!(
        "output formats: .usdc {} written in {:.2} s; .usda {} written in {:.2} s; .usda is {:.1}x the size and \
         {:.1}x the write time",
        mib1(crate_size),
        tm.write,
        mib1(text_size),
        text_write,
        text_size as f64 / crate_size.max(1) as f64,
        text_write / tm.write.max(1e-9)
    );
    match (peak, reset) {
        (Some(p), true) => println!(
            "peak memory (VmHWM) during the job {}; while generating the scene {}",
            mib(p),
            generate_peak.map(mib).unwrap_or_else(|| "?".into())
        ),
        (Some(p), false) => println!("peak memory (VmHWM, including scene generation) {}", mib(p)),
        (None, _) => println!("peak memory: /proc/self/status not available"),
    }
    let pose = shapes::torus_pose(&rest, 0, noise);
    let mesh = MeshData { counts: &counts, indices: &indices, rest: &rest, pose: &pose };
    throughput(args, &mesh, dir, peer)
}

/// The bench mesh for one frame: topology, rest and pose.
struct MeshData<'a> {
    counts: &'a [i32],
    indices: &'a [i32],
    rest: &'a [[f32; 3]],
    pose: &'a [[f32; 3]],
}

/// A `--peer-blender` interpreter that imports bpy, and Blender's version.
struct Peer {
    python: PathBuf,
    version: String,
}

/// One timed configuration: best wall and CPU seconds, and how far it moved the pose (mean distance of the result to
/// the pose: a check that it did the work).
struct Rate {
    name: String,
    wall: f64,
    cpu: f64,
    distance: f64,
}

/// The core on the bench mesh with defaults and literal settings, then the peer when given; prints one table.
fn throughput(args: &BenchArgs, mesh: &MeshData, dir: &Path, peer: Option<&Peer>) -> CliResult {
    let n = mesh.rest.len();
    let k = args.iterations as u32;
    let threads = rayon::current_num_threads();
    let stencils = Stencils::from_polygons(mesh.counts, mesh.indices, n).map_err(|e| e.to_string())?;
    let mut ours = Vec::new();
    for (name, rest_settings, settings) in [
        ("defaults", RestSettings::default(), Settings::default()),
        ("literal", RestSettings::literal(), Settings::literal()),
    ] {
        let settings = Settings { iterations: k, ..settings };
        let rest = Rest::new(&stencils, mesh.rest, &rest_settings).map_err(|e| e.to_string())?;
        let (mut wall, mut cpu, mut out) = (f64::INFINITY, f64::INFINITY, Vec::new());
        for _ in 0..REPEATS {
            let mut x = mesh.pose.to_vec();
            let (t, c) = (Instant::now(), patchrelax::clock::cpu_seconds());
            patchrelax::relax(&stencils, &rest, &mut x, &settings).map_err(|e| e.to_string())?;
            wall = wall.min(t.elapsed().as_secs_f64());
            cpu = cpu.min(patchrelax::clock::cpu_seconds() - c);
            out = x;
        }
        ours.push(Rate { name: format!("patchrelax {name}"), wall, cpu, distance: mean_distance(&out, mesh.pose) });
    }
    let theirs = match peer {
        Some(p) => Some(run_peer(p, mesh, dir, k, threads)?),
        None => None,
    };

    let work = n as f64 * k as f64 / 1e6;
    let rate = |s: f64| if s.is_finite() && s > 0.0 { format!("{:>9.1}", work / s) } else { format!("{:>9}", "?") };
    println!();
    println!(
        "core throughput: the same torus ({n} points), rest and frame 1's pose, {k} iterations, {threads} threads, \
         best of {REPEATS}; CPU {}",
        cpu_model()
    );
    println!("  {:<28} {:>9} {:>11}   mean |x - pose|", "M vertex-iterations/s", "wall", "per CPU s");
    let rows = ours.iter().chain(theirs.iter().flat_map(|(_, r)| r));
    for r in rows {
        println!("  {:<28} {} {:>11}   {:.3e}", r.name, rate(r.wall), rate(r.cpu).trim(), r.distance);
    }
    let Some((info, blender)) = theirs else {
        return Ok(());
    };
    println!("  ratio patchrelax / Blender, wall (per CPU s)");
    print!("  {:<28}", "");
    for b in &blender {
        print!(" {:>26}", b.name.trim_start_matches("Blender "));
    }
    println!();
    for o in &ours {
        print!("  {:<28}", o.name);
        for b in &blender {
            print!(" {:>26}", format!("{:.2} ({:.2})", b.wall / o.wall, b.cpu / o.cpu));
        }
        println!();
    }
    println!("  {info}");
    Ok(())
}

/// Mean distance between two point lists of the same length.
fn mean_distance(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let d = |p: &[f32; 3], q: &[f32; 3]| (0..3).map(|i| (p[i] as f64 - q[i] as f64).powi(2)).sum::<f64>().sqrt();
    a.iter().zip(b).map(|(p, q)| d(p, q)).sum::<f64>() / a.len().max(1) as f64
}

/// The CPU's model name, the CPUs this process may use and the load average (other work on the machine skews the
/// wall times), as far as `/proc` tells.
pub(crate) fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, m)| m.trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let cpus = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load.split_whitespace().next().unwrap_or("?");
    format!("{model}, {cpus} available, load average {load}")
}

/// The last non-empty line of a peer's stderr, or its exit status when it printed nothing.
fn last_line(out: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    match stderr.lines().rev().map(str::trim).find(|l| !l.is_empty()) {
        Some(line) => line.to_string(),
        None => format!("exited with {} and no message", out.status),
    }
}

/// Runs PYTHON with [`PEER_PROBE`]: the interpreter starts and imports bpy; returns Blender's version.
fn probe_peer(python: &Path) -> CliResult<String> {
    let out = Command::new(python)
        .args(["-c", PEER_PROBE])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("--peer-blender {}: cannot run the interpreter: {e}", python.display()))?;
    if !out.status.success() {
        return Err(format!("--peer-blender {}: {}", python.display(), last_line(&out)));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    Ok(stdout.lines().rev().map(str::trim).find(|l| !l.is_empty()).unwrap_or("unknown version").to_string())
}

/// Writes the mesh as `peer-mesh.bin` (layout in crates/patchrelax-cli/peer/peer_blender.py) and the script into `dir`, runs the
/// script with the peer's interpreter and reads its JSON line: an info line and Blender's rates per smooth type.
fn run_peer(
    peer: &Peer,
    mesh: &MeshData,
    dir: &Path,
    iterations: u32,
    threads: usize,
) -> CliResult<(String, Vec<Rate>)> {
    let python = peer.python.display();
    let script = dir.join("peer_blender.py");
    let file = dir.join("peer-mesh.bin");
    let mut bytes = Vec::with_capacity(20 + 4 * (mesh.counts.len() + mesh.indices.len()) + 24 * mesh.rest.len());
    bytes.extend_from_slice(b"PRPEER01");
    for len in [mesh.rest.len(), mesh.counts.len(), mesh.indices.len()] {
        let len = u32::try_from(len).map_err(|_| "--peer-blender: mesh too large for the peer file".to_string())?;
        bytes.extend_from_slice(&len.to_le_bytes());
    }
    for v in mesh.counts.iter().chain(mesh.indices) {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    for p in mesh.rest.iter().chain(mesh.pose) {
        for c in p {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(&file, bytes).map_err(|e| format!("{}: cannot write: {e}", file.display()))?;
    std::fs::write(&script, PEER_SCRIPT).map_err(|e| format!("{}: cannot write: {e}", script.display()))?;
    let out = Command::new(&peer.python)
        .arg(&script)
        .arg(&file)
        .arg(iterations.to_string())
        .arg(threads.to_string())
        .arg(REPEATS.to_string())
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("--peer-blender {python}: cannot run the interpreter: {e}"))?;
    if !out.status.success() {
        return Err(format!("--peer-blender {python}: peer_blender.py failed: {}", last_line(&out)));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json: serde_json::Value = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .and_then(|l| serde_json::from_str(l).ok())
        .filter(|v: &serde_json::Value| v["peer"] == "blender")
        .ok_or_else(|| format!("--peer-blender {python}: peer_blender.py printed no result line"))?;
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let mut rates = Vec::new();
    for mode in ["SIMPLE", "LENGTH_WEIGHTED"] {
        let m = &json["modes"][mode];
        if !m.is_object() {
            return Err(format!("--peer-blender {python}: peer_blender.py reported no {mode} result"));
        }
        rates.push(Rate {
            name: format!("Blender {mode}"),
            wall: num(&m["modifier_wall_s"]),
            cpu: num(&m["modifier_cpu_s"]),
            distance: num(&m["mean_distance_to_pose"]),
        });
    }
    let info = format!(
        "peer: Blender {} (Python {}, {python}), Corrective Smooth factor {}, {} iterations, rest {}, \
         {} CPUs, render threads {}; less {:.2} ms evaluation without the modifier",
        json["blender"].as_str().unwrap_or(&peer.version),
        json["python"].as_str().unwrap_or("?"),
        num(&json["factor"]),
        json["iterations"],
        json["rest_source"].as_str().unwrap_or("?"),
        json["cpus"],
        json["render_threads"],
        1e3 * num(&json["baseline_wall_s"]),
    );
    Ok((info, rates))
}
