//! `patchrelax relax`: relax the meshes of a stage and write the result as a new layer.

use crate::progress::Progress;
use crate::setting_args::SettingArgs;
use crate::{CliResult, init_threads};
use clap::{ArgGroup, Args};
use patchrelax_usd::{Job, Overrides, Report, RestOverride};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  # every Mesh applying PatchRelaxAPI, settings from the schema attributes
  patchrelax relax shot.usda -o shot.relaxed.usdc
  # one mesh, rest from another prim, preview layer for usdview
  patchrelax relax shot.usda -o out.usda --prim /World/Char/Geo/body --rest-prim /World/Char/Rest --preview view.usda
  # modeling mode: span-aware smoothing of the current shape
  patchrelax relax model.usda -o smooth.usda --prim /Model/mesh --rest-current --alpha 0 --iterations 10
  # two meshes, each with its own rest (one --rest-prim per --prim, in order)
  patchrelax relax shot.usda -o out.usda --prim /World/A --prim /World/B --rest-prim /World/RestA --rest-prim /World/RestB
  # frames 1001..1010 only, with a JSON report, on 4 threads
  patchrelax relax anim.usdc -o fix.usda --frames 1001:1010 --report fix.json --threads 4
  # live: a recipe USD runs when it opens the preview (needs the file-format plugin, usd_plugin/README.md)
  patchrelax relax shot.usda -o shot.patchrelax --live --preview live.usda
  # a long shot in value clips of 24 frames (shot.relaxed.clips/shot.relaxed.1001-1024.usdc, ...): memory stays
  # that of one chunk; shot.relaxed.usda is the small top layer naming them
  patchrelax relax shot.usdc -o shot.relaxed.usda --chunk-frames 24

The output is a new layer of `over`s holding points and extent at every time sample of the input (a
default when it has none); authored normals are recomputed to match their interpolation (vertex/varying:
area-weighted vertex normals; faceVarying and uniform keep the smoothing groups of their authored values, so hard
edges stay hard and equal corners stay equal). Sublayer it
over the input, or use --preview. Command-line settings override the PatchRelaxAPI attributes, which override
the schema fallbacks. With --frames, samples outside the range are copied unchanged (a stronger layer's samples
hide all weaker ones). The output format follows the -o extension: .usdc (recommended: ~5x smaller than
.usda and fast to open) or .usd are binary crate files, checked to read back exactly before they are written;
.usda is text; .usdz is refused. The --preview layer is always .usda. With --live, -o names a .patchrelax
recipe (JSON: the input, prims and settings of this command) instead of a baked layer: USD with patchrelax's
file-format plugin relaxes the points when it opens the recipe, so edits to the input show up on the next open.
The job is run once first, so a recipe that would fail is refused and nothing is written.

A mesh bound to a UsdSkel skeleton (SkelBindingAPI under a SkelRoot) is read posed by the skeleton's animation at
each of its samples, as UsdSkel skins it; its rest is the bind pose (its points) unless a rest is given
(--rest-time T: the skinned pose at T), and the output blocks its skel:skeleton so the relaxed points are shown
instead of being skinned again.

With --chunk-frames N the output is chunked: every N stage time samples are relaxed, written and dropped in
turn, each chunk into a value clip (.usdc; USD interpolates across the seams), and -o names the .usda top layer whose clips metadata composes them (paths relative to it; USD and
usdview read it natively; the composed values equal a single run's at every time). An existing clip folder is
refused unless --force, which replaces it only once the new one is complete. To run the chunks on a render farm,
see `patchrelax farm plan --help`.";

/// Relax meshes and write the relaxed points as a new layer.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
#[command(group(ArgGroup::new("rest").args(["rest_prim", "rest_time", "rest_attr", "rest_current"])))]
pub struct RelaxArgs {
    /// Input stage (.usda, .usdc, .usd, .usdz).
    pub input: PathBuf,
    /// Output layer: .usdc or .usd (binary crate), .usda (text); .usdz is refused. With --live: a .patchrelax recipe.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write -o as a recipe (.patchrelax) that USD's patchrelax file-format plugin runs when a stage opens it,
    /// instead of baking the relaxed points; --preview then sublayers the recipe over the input.
    #[arg(long)]
    pub live: bool,
    /// Mesh to relax (repeatable); default: every Mesh applying PatchRelaxAPI.
    #[arg(long = "prim", value_name = "PATH")]
    pub prims: Vec<String>,
    /// Rest = the points of this prim (layout restPrim). With several meshes give it once per --prim, in the same
    /// order (the first --rest-prim is the first --prim's rest, ...); one --rest-prim for several meshes is refused.
    #[arg(long = "rest-prim", value_name = "PATH")]
    pub rest_prim: Vec<String>,
    /// Rest = the mesh's own points at this time code (layout restTime).
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub rest_time: Option<f64>,
    /// Rest = this point-like attribute or vertex primvar of the mesh (layout restAttr).
    #[arg(long, value_name = "NAME")]
    pub rest_attr: Option<String>,
    /// Rest = each frame itself (layout current, modeling mode; needs --alpha below 1).
    #[arg(long)]
    pub rest_current: bool,
    /// The settings: one flag per row of the core's settings table (see `patchrelax::settings::table`).
    #[command(flatten)]
    pub settings: SettingArgs,
    /// Relax only the time samples in this closed range (others are copied unchanged).
    #[arg(long, value_name = "START:END", allow_hyphen_values = true, value_parser = parse_frames)]
    pub frames: Option<(f64, f64)>,
    /// Also write a root layer sublayering the output over the input (open it in usdview).
    #[arg(long, value_name = "FILE")]
    pub preview: Option<PathBuf>,
    /// Write a JSON report: per prim settings, frames, core statistics, timings.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Relax the meshes that can be relaxed and report the others (on stderr and in the report, exit status 1)
    /// instead of stopping at the first that cannot.
    #[arg(long)]
    pub keep_going: bool,
    /// When stderr is not a terminal (farm logs), print a progress line with the frame rate every N frames of a
    /// mesh (0: none); on a terminal the progress line is rewritten in place instead.
    #[arg(long, value_name = "N", default_value_t = crate::progress::EVERY, allow_negative_numbers = true,
          value_parser = parse_every)]
    pub progress_every: usize,
    /// Worker threads, 1 to 4 x the available cores (default: one per core).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::parse_threads)]
    pub threads: Option<usize>,
    /// Chunked output: relax and write N stage time samples at a time, each chunk into a value clip in
    /// OUTPUT-STEM.clips/ next to the output, which must be a .usda top layer (memory stays that of one chunk).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = parse_chunk)]
    pub chunk_frames: Option<usize>,
    /// Write only one value clip: the samples in --frames (a farm task's unit of work; `patchrelax farm assemble`
    /// writes the top layer). Not with --live (a recipe is relaxed whole when it opens).
    #[arg(long, requires = "frames", conflicts_with = "live")]
    pub clip: bool,
    /// Replace an existing clip folder of a chunked output (only once the new one is complete).
    #[arg(long)]
    pub force: bool,
    /// Read .usdc input layers of at least BYTES hollow: their points samples are read from the file one at a
    /// time instead of held (default 16 MiB; tests use 0 to exercise it on small files).
    #[arg(long, value_name = "BYTES", hide = true)]
    pub hollow_above: Option<u64>,
}

/// `--progress-every`: a whole number of frames, 0 for none.
fn parse_every(s: &str) -> Result<usize, String> {
    crate::parse_count(s).map(|n| n as usize)
}

/// `--chunk-frames`: a whole number of samples, at least 1.
fn parse_chunk(s: &str) -> Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if n >= 1 => Ok(n as usize),
        _ => Err(format!("must be a whole number of time samples, at least 1, got {s:?}")),
    }
}

/// `--envelope`: a number in [0, 1] (the library's check, so the flag and the schema say the same).
pub fn parse_envelope(s: &str) -> Result<f64, String> {
    let e: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    patchrelax_usd::schema::check_envelope(e)?;
    Ok(e)
}

/// Parse `START:END` (closed range, START <= END).
pub fn parse_frames(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once(':').ok_or_else(|| format!("expected START:END, got {s:?}"))?;
    let num = |x: &str| x.trim().parse::<f64>().map_err(|_| format!("{x:?} is not a number in {s:?}"));
    let (a, b) = (num(a)?, num(b)?);
    if !(a.is_finite() && b.is_finite()) {
        return Err(format!("START and END must be finite numbers in {s:?}"));
    }
    if a > b {
        return Err(format!("START must not exceed END in {s:?}"));
    }
    Ok((a, b))
}

impl RelaxArgs {
    /// The job these arguments describe.
    pub fn job(&self) -> CliResult<Job> {
        let (n, m) = (self.rest_prim.len(), self.prims.len());
        if n > 1 && n != m {
            return Err(format!(
                "--rest-prim given {n} times for {m} --prim: give one --rest-prim per --prim, in the same order"
            ));
        }
        let per_prim = n > 1 || (n == 1 && m > 1);
        if per_prim && n != m {
            return Err(format!(
                "one --rest-prim for {m} --prim is ambiguous: give one --rest-prim per --prim, in the same order"
            ));
        }
        let rest = if let (Some(p), false) = (self.rest_prim.first(), per_prim) {
            Some(RestOverride::Prim(p.clone()))
        } else if let Some(t) = self.rest_time {
            Some(RestOverride::Time(t))
        } else if let Some(a) = &self.rest_attr {
            Some(RestOverride::Attr(a.clone()))
        } else if self.rest_current {
            Some(RestOverride::Current)
        } else {
            None
        };
        Ok(Job {
            input: self.input.clone(),
            output: self.output.clone(),
            prims: self.prims.clone(),
            rest_prims: if per_prim { self.rest_prim.clone() } else { Vec::new() },
            overrides: Overrides { rest, ..self.settings.overrides.clone() },
            frames: self.frames,
            preview: self.preview.clone(),
            report: self.report.clone(),
            keep_going: self.keep_going,
            command_line: std::env::args().collect(),
            chunk_frames: self.chunk_frames,
            clip: self.clip,
            force: self.force,
            hollow_above: self.hollow_above,
        })
    }

    /// The settings flags of these arguments (prims, rest, method settings, threads) as command-line words, for
    /// the tasks of a farm plan: everything but the input, output, frames, chunking and side files.
    pub fn setting_flags(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let mut flag = |name: &str, value: Option<String>| {
            out.push(format!("--{name}"));
            out.extend(value);
        };
        for p in &self.prims {
            flag("prim", Some(p.clone()));
        }
        for p in &self.rest_prim {
            flag("rest-prim", Some(p.clone()));
        }
        if let Some(t) = self.rest_time {
            flag("rest-time", Some(format!("{t:?}")));
        }
        if let Some(a) = &self.rest_attr {
            flag("rest-attr", Some(a.clone()));
        }
        if let Some(n) = self.threads {
            flag("threads", Some(n.to_string()));
        }
        if self.rest_current {
            flag("rest-current", None);
        }
        out.extend(self.settings.words());
        out
    }
}

pub fn run(args: RelaxArgs) -> CliResult {
    init_threads(args.threads)?;
    let job = args.job()?;
    let every = args.progress_every;
    let report = if args.live { run_live(&job, every)? } else { run_job_every(&job, every)? };
    if args.live {
        let preview = if report.preview.is_some() { "; the preview shows relaxed points only there" } else { "" };
        println!(
            "{} (a recipe: USD with the patchrelax plugin on PXR_PLUGINPATH_NAME relaxes on open{preview})",
            summary(&report)
        );
        let plugin_path = std::env::var("PXR_PLUGINPATH_NAME").ok();
        if let Some(reason) = crate::live_plugin::unreachable_reason(plugin_path.as_deref()) {
            eprintln!(
                "patchrelax: warning: {reason}: Pixar's USD will not open the recipe (\"Cannot determine file \
                 format\") and shows the input unrelaxed; export PXR_PLUGINPATH_NAME=DIR/lib/usd (the plugin's \
                 install folder)"
            );
        }
    } else {
        println!("{}", summary(&report));
    }
    for line in warnings(&report) {
        eprintln!("{line}");
    }
    if report.failed.is_empty() {
        return Ok(());
    }
    for f in &report.failed {
        eprintln!("patchrelax: not relaxed: {}", with_hint(f.error.clone(), f.advice).replace('\n', " "));
    }
    Err(format!(
        "{} of {} meshes not relaxed (listed above and in the report); the output holds the others",
        report.failed.len(),
        report.failed.len() + report.prims.len()
    ))
}

/// The warning for a prim whose relaxation the divergence guard stopped at some frames (`Stats::diverged`).
pub fn diverged_warning(prim: &patchrelax_usd::output::report::PrimReport) -> Option<String> {
    let diverged: Vec<_> = prim.stats.iter().filter(|f| f.stats.diverged).collect();
    let first = diverged.first()?;
    let time = first.time.map_or("the default time".to_string(), |t| format!("time {t}"));
    Some(format!(
        "patchrelax: warning: {}: the iteration diverged at {} of {} frames (first at {time}); those frames hold the \
         last iterate before it grew ({} iterations, see the report); lower --surface-blend or --step, or try \
         --rotation-mode fit",
        prim.path,
        diverged.len(),
        prim.stats.len(),
        first.stats.iterations
    ))
}

/// The warnings of a finished run, prim by prim: diverged frames, frames that reached the cap, blocked motion.
pub fn warnings(report: &patchrelax_usd::Report) -> Vec<String> {
    let per_prim = |prim| [diverged_warning(prim), capped_warning(prim), motion_warning(prim)];
    report.prims.iter().flat_map(per_prim).flatten().collect()
}

/// The warning for a prim whose frames ran to the iteration cap without meeting the tolerance (a tolerance is set,
/// the frame neither converged nor diverged), naming the frames.
pub fn capped_warning(prim: &patchrelax_usd::output::report::PrimReport) -> Option<String> {
    if prim.settings.tolerance == 0.0 {
        return None;
    }
    let capped: Vec<_> = prim.stats.iter().filter(|f| !f.stats.converged && !f.stats.diverged).collect();
    let first = capped.first()?;
    let times: Vec<String> = capped.iter().take(8).map(|f| f.time.map_or("default".to_string(), num_time)).collect();
    let more = if capped.len() > 8 { format!(" and {} more", capped.len() - 8) } else { String::new() };
    Some(format!(
        "patchrelax: warning: {}: {} of {} frames reached the cap of {} iterations before the tolerance {} (frames \
         {}{more}; last step {:.2e} mean edges at the first): raise --iterations or --tolerance",
        prim.path,
        capped.len(),
        prim.stats.len(),
        prim.settings.iterations,
        prim.settings.tolerance,
        times.join(", "),
        first.stats.last_step
    ))
}

fn num_time(t: f64) -> String {
    if t.fract() == 0.0 && t.abs() < 1e15 { format!("{}", t as i64) } else { format!("{t}") }
}

/// The warning for a prim whose authored `velocities`/`accelerations` the output blocks.
pub fn motion_warning(prim: &patchrelax_usd::output::report::PrimReport) -> Option<String> {
    let blocked: Vec<_> = patchrelax_usd::job::MOTION
        .into_iter()
        .filter(|m| prim.normals.iter().any(|n| n.starts_with(&format!("{m} "))))
        .collect();
    (!blocked.is_empty()).then(|| {
        format!(
            "patchrelax: warning: {}: {} blocked in the output: the input's values describe the unrelaxed motion; \
             motion blur then follows the relaxed points' samples",
            prim.path,
            blocked.join(" and ")
        )
    })
}

/// Run a job with a progress line on a terminal (in logs: a line every [`crate::progress::EVERY`] frames).
pub fn run_job(job: &Job) -> CliResult<Report> {
    run_job_every(job, crate::progress::EVERY)
}

/// [`run_job`] with a progress line every `every` frames off a terminal (0: none).
fn run_job_every(job: &Job, every: usize) -> CliResult<Report> {
    let progress = Progress::stderr(every);
    let result = patchrelax_usd::run(job, &|p| progress.update(p));
    progress.finish();
    result.map_err(|e| with_hint(e.to_string(), e.advice()))
}

/// Write the job as a recipe (`--live`), after running it once, with a progress line on a terminal.
fn run_live(job: &Job, every: usize) -> CliResult<Report> {
    let progress = Progress::stderr(every);
    let result = patchrelax_usd::recipe::write_live(job, &|p| progress.update(p));
    progress.finish();
    result.map_err(|e| with_hint(e.to_string(), e.advice()))
}

/// The command-line spelling of a library error's advice ([`crate::advice`]).
fn with_hint(message: String, advice: Option<patchrelax_usd::error::Advice>) -> String {
    let message = crate::advice::spelled(message, advice);
    if message.contains(patchrelax_usd::schema::IDENTITY_LAYOUT) {
        format!("{message} (on the command line: --alpha 0, or --rest-prim, --rest-time or --rest-attr)")
    } else {
        message
    }
}

/// `relaxed 2 prims, 6 frames, 50 vertices (150 vertex-frames) in 0.04 s -> out.usda`.
pub fn summary(r: &Report) -> String {
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let mut s = format!(
        "relaxed {}, {}, {} ({} vertex-frames) in {:.2} s -> {}",
        plural(r.totals.prims, "prim", "prims"),
        plural(r.totals.frames, "frame", "frames"),
        plural(r.totals.vertices, "vertex", "vertices"),
        r.totals.vertex_frames,
        r.timings.total,
        r.output
    );
    if let Some(p) = &r.preview {
        s.push_str(&format!(" (preview {p})"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Parse {
        #[command(flatten)]
        relax: RelaxArgs,
    }

    fn parse(extra: &[&str]) -> RelaxArgs {
        let args = ["patchrelax", "in.usda", "-o", "out.usda"].iter().chain(extra);
        Parse::try_parse_from(args).unwrap().relax
    }

    #[test]
    fn farm_tasks_get_every_setting_flag() {
        let flags = [
            "--prim",
            "/A",
            "--rest-time",
            "3",
            "--iterations",
            "7",
            "--alpha",
            "0.5",
            "--surface-blend",
            "0.25",
            "--step",
            "0.4",
            "--pin-boundary",
            "--mask-primvar",
            "m",
            "--mask-mode",
            "step",
            "--pin-subset",
            "lips",
            "--envelope",
            "0.5",
            "--tolerance",
            "1e-4",
            "--rotation-mode",
            "fit",
            "--acceleration",
            "nesterov",
            "--max-face-turn",
            "45",
            "--literal",
            "--pass-band",
            "0.05",
            "--layout-prefilter",
            "3",
            "--boundary-weights",
            "mirrored",
            "--rotation-smoothing",
            "true",
            "--weld-seams",
            "false",
            "--divergence-guard",
            "true",
            "--transfer",
            "offset",
            "--hold-rigid",
            "false",
            "--threads",
            "1",
        ];
        let given = parse(&flags);
        let again = given.setting_flags();
        let again: Vec<&str> = again.iter().map(String::as_str).collect();
        let reparsed = parse(&again);
        let (a, b) = (given.job().unwrap(), reparsed.job().unwrap());
        assert_eq!((a.overrides, a.prims), (b.overrides, b.prims));
        for f in flags.iter().filter(|f| f.starts_with("--")) {
            assert!(again.contains(f), "{f} is not passed on: {again:?}");
        }
    }
}
