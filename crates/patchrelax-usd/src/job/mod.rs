//! The relax job: stage in, new layer out.
//!
//! For each selected mesh: settings (schema + overrides) → topology → [`patchrelax::Stencils`] (once) → posed
//! points at every stage time sample → rest ([`crate::input::layout`]) → [`patchrelax::Rest`] (once, or per frame in
//! `current` layout) → [`patchrelax::relax`] per frame, frames in parallel with rayon → extent and normals →
//! [`crate::output::write`]. Every destination is checked before any work and written through a temporary file, so a
//! failure leaves no output behind.
//!
//! With `--frames START:END` only samples in that closed range are relaxed; the other samples are copied
//! unchanged into the output layer, because a stronger layer with samples hides every weaker sample. A mesh
//! whose `points` have no samples (only a default) is relaxed whatever the range.
//!
//! Chunked runs ([`Job::chunk_frames`], see [`crate::output::clips`]) cut the samples into chunks and run the same steps
//! per chunk on that chunk's samples only (read, relax, derive, write its value clip, drop), then write the top
//! layer; [`Job::clip`] writes a single chunk's clip (a farm task).

use crate::error::{Error, Result};
use crate::input::layout::{self, RestLayout};
use crate::input::read::{self, Input, LayerMetadata};
use crate::input::skel::Skinned;
use crate::output::atomic::{self, Staged};
use crate::output::clips;
use crate::output::derived::{self, Interpolation, SmoothingGroups};
use crate::output::report::{FrameStats, PrimFailure, PrimReport, PrimTimings, Report, SkinnedReport, Timings, Totals};
use crate::output::write::{self, NormalsOutput, PrimOutput};
use crate::schema::{self, Overrides, PrimSettings, RestOverride};
use openusd::sdf::{self, Value};
use openusd::usd;
use patchrelax::{Stats, Stencils};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One relax run.
#[derive(Debug, Clone, Default)]
pub struct Job {
    /// Input stage (usda, usdc, usdz).
    pub input: PathBuf,
    /// Output layer (`.usdc` or `.usd`: crate, `.usda`: text; see [`write::check_format`]).
    pub output: PathBuf,
    /// Prims to relax; empty: every Mesh applying `PatchRelaxAPI`.
    pub prims: Vec<String>,
    /// One rest prim per entry of `prims`, in the same order (empty: none; the rest comes from `overrides` or the
    /// schema). A rest prim in `overrides` is for a single mesh: with several it is refused as ambiguous.
    pub rest_prims: Vec<String>,
    /// Command-line settings.
    pub overrides: Overrides,
    /// Closed range of stage times to relax.
    pub frames: Option<(f64, f64)>,
    /// Preview root layer.
    pub preview: Option<PathBuf>,
    /// JSON report.
    pub report: Option<PathBuf>,
    /// Relax the meshes that can be and report the others ([`Report::failed`]) instead of stopping at the first
    /// failure; still an error when none can be relaxed.
    pub keep_going: bool,
    /// The command that made the job, as the caller gives it (recorded in the output's `customLayerData`; empty:
    /// not recorded).
    pub command_line: Vec<String>,
    /// Chunked output ([`crate::output::clips`]): this many stage time samples per value clip, written into the clip
    /// folder next to `output` (which is then the `.usda` top layer naming the clips).
    pub chunk_frames: Option<usize>,
    /// Write one value clip: only the samples in `frames` (the unit of work of a farm task; `farm assemble` writes
    /// the top layer).
    pub clip: bool,
    /// Replace an existing clip folder (from another run) of a chunked output.
    pub force: bool,
    /// Read crate input layers of at least this many bytes hollow, their `points` samples one at a time
    /// ([`crate::samples`]); `None`: [`read::HOLLOW_ABOVE`].
    pub hollow_above: Option<u64>,
}

/// Progress notifications (called from worker threads).
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// Prim `index` of `count` starts with `frames` frames to relax.
    Prim { index: usize, count: usize, path: &'a str, frames: usize },
    /// One more frame of the current prim is relaxed.
    Frame,
    /// Writing the output layers starts.
    Write { path: &'a Path },
}

/// Run the job; `progress` is told about prims and frames as they go.
/// A run that fails after its destinations were checked still writes `job.report` when given, holding the error
/// (and no layer).
pub fn run(job: &Job, progress: &(dyn Fn(Progress) + Sync)) -> Result<Report> {
    let start = Instant::now();
    let dests = check_destinations(job)?;
    // openusd reads values lazily: a reader panic anywhere in the job is reported as an error of the input.
    let result = crate::panics::contain(&job.input.display().to_string(), || run_contained(job, dests, progress));
    match (result, &job.report) {
        (Err(e), Some(path)) => {
            let mut report = make_report(job, Vec::new(), Vec::new(), Timings::default());
            report.error = Some(e.to_string());
            report.timings.total = start.elapsed().as_secs_f64();
            match report.stage(path).and_then(Staged::commit) {
                Ok(()) => Err(e),
                Err(w) => Err(Error::Usage(format!("{e} (and the report could not be written: {w})"))),
            }
        }
        (result, _) => result,
    }
}

fn run_contained(job: &Job, dests: atomic::Destinations, progress: &(dyn Fn(Progress) + Sync)) -> Result<Report> {
    let start = Instant::now();
    let mut timings = Timings::default();

    let input = read::open_with(&job.input, Some(job.hollow_above.unwrap_or(read::HOLLOW_ABOVE)))?;
    let targets = select_prims(&input, &job.prims, job.keep_going)?;
    let rests = rests_per_prim(job, &targets)?;
    input.check_composition()?;
    dests.check_layers(&input.layer_files())?;
    timings.open = start.elapsed().as_secs_f64();

    let meta = input.layer_metadata()?;
    let mut staged: Vec<Staged> = Vec::new();
    let mut folder = None;
    let mut write_time = 0.0;
    let (prims, failed) = if let Some(n) = job.chunk_frames {
        let plan = plan(&input, &targets, job, n)?;
        check_clip_folder(&plan.folder(), job.force, &input.layer_files())?;
        input.keep_queries();
        let dir = atomic::StagedFolder::create(&plan.folder())?;
        let mut merged: Vec<PrimReport> = Vec::new();
        for chunk in &plan.chunks {
            let windows: Vec<Option<Vec<f64>>> = plan
                .prims
                .iter()
                .map(|p| Some(clips::clip_times(&p.times, chunk.first, chunk.last)).filter(|w| !w.is_empty()))
                .collect();
            let (outputs, reports, _) =
                relax_targets(&input, &targets, &rests, job, Some(&windows), &mut timings, progress)?;
            let t = Instant::now();
            let dest = dir.path().join(&chunk.file);
            progress(Progress::Write { path: &dest });
            let custom = custom_layer_data(&input, &reports, job, &format!("{}:{}", chunk.first, chunk.last))?;
            let data = write::build(&meta, outputs, custom)?;
            write::stage_layer(&data, &dest)?.commit()?;
            drop(data);
            merge_reports(&mut merged, reports);
            write_time += t.elapsed().as_secs_f64();
        }
        let t = Instant::now();
        progress(Progress::Write { path: &job.output });
        let custom = custom_layer_data(&input, &merged, job, &frames_label(job))?;
        let mut layers = clips::assemble(&plan, dir.path(), Some(custom))?.into_iter();
        layers.next().map(Staged::commit).transpose()?; // the manifest, inside the staged folder
        staged.extend(layers);
        folder = Some(dir);
        write_time += t.elapsed().as_secs_f64();
        (merged, Vec::new())
    } else {
        let (data, prims, failed) = unchunked_layer(&input, &targets, &rests, job, &meta, &mut timings, progress)?;
        let t = Instant::now();
        staged.push(write::stage_layer(&data, &job.output)?);
        drop(data);
        write_time += t.elapsed().as_secs_f64() + timings.write;
        (prims, failed)
    };
    let t = Instant::now();
    if let Some(preview) = &job.preview {
        staged.push(crate::output::preview::stage_preview(
            &preview_metadata(&meta, &prims),
            preview,
            &job.output,
            &job.input,
        )?);
    }
    timings.write = write_time + t.elapsed().as_secs_f64();

    let mut report = make_report(job, prims, failed, timings);
    report.timings.total = start.elapsed().as_secs_f64();
    if let Some(path) = &job.report {
        staged.push(report.stage(path)?);
    }
    atomic::commit_outputs(folder.into_iter().map(|d| (d, job.force)).collect(), staged)?;
    report.timings.write += t.elapsed().as_secs_f64() - (report.timings.write - write_time);
    report.timings.total = start.elapsed().as_secs_f64();
    Ok(report)
}

/// The relaxed layer of a job, built in memory: the same layer [`run`] writes (`job.output`, `job.preview` and
/// `job.report` are not written, nor checked), for hosts that take it without a file — the USD file-format plugin
/// (`usd_plugin/`, through `patchrelax-cxx`) and [`crate::recipe`]. Not for chunked jobs (value clips are files).
pub fn relax_in_memory(job: &Job, progress: &(dyn Fn(Progress) + Sync)) -> Result<InMemory> {
    crate::panics::contain(&job.input.display().to_string(), || build_layer(job, None, progress, Instant::now()))
}

/// [`relax_in_memory`] for a command that writes `dests` (each checked against every layer the stage composes).
pub(crate) fn relax_for(
    job: &Job,
    dests: &atomic::Destinations,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<InMemory> {
    crate::panics::contain(&job.input.display().to_string(), || build_layer(job, Some(dests), progress, Instant::now()))
}

/// A job's result in memory: the output layer, the input's layer metadata (for a preview) and the report.
#[derive(Debug)]
pub struct InMemory {
    pub data: sdf::Data,
    pub meta: LayerMetadata,
    pub report: Report,
}

/// Open the input, relax the selected meshes and build the output layer in memory: [`relax_in_memory`] on the
/// code path [`run`] takes for an unchunked job ([`unchunked_layer`]).
fn build_layer(
    job: &Job,
    dests: Option<&atomic::Destinations>,
    progress: &(dyn Fn(Progress) + Sync),
    start: Instant,
) -> Result<InMemory> {
    if job.chunk_frames.is_some() {
        return Err(Error::Usage("a chunked job (value clips) writes files: it cannot be relaxed in memory".into()));
    }
    let mut timings = Timings::default();
    let input = read::open_with(&job.input, Some(job.hollow_above.unwrap_or(read::HOLLOW_ABOVE)))?;
    let targets = select_prims(&input, &job.prims, job.keep_going)?;
    let rests = rests_per_prim(job, &targets)?;
    input.check_composition()?;
    if let Some(dests) = dests {
        dests.check_layers(&input.layer_files())?;
    }
    timings.open = start.elapsed().as_secs_f64();
    let meta = input.layer_metadata()?;
    let (data, prims, failed) = unchunked_layer(&input, &targets, &rests, job, &meta, &mut timings, progress)?;
    let mut report = make_report(job, prims, failed, timings);
    report.timings.total = start.elapsed().as_secs_f64();
    Ok(InMemory { data, meta, report })
}

/// The output layer of an unchunked job (with `clip`: only its `frames`' samples), in memory; `timings.write` is
/// the time to build it.
#[allow(clippy::type_complexity)]
fn unchunked_layer(
    input: &Input,
    targets: &[String],
    rests: &[Option<String>],
    job: &Job,
    meta: &LayerMetadata,
    timings: &mut Timings,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(sdf::Data, Vec<PrimReport>, Vec<PrimFailure>)> {
    let windows = match (job.clip, job.frames) {
        (false, _) => None,
        (true, None) => return Err(Error::Usage("a value clip (--clip) needs --frames START:END".into())),
        (true, Some((a, b))) => {
            let mut windows = Vec::new();
            for path in targets {
                let times = pose_times(input, path)?;
                windows.push(Some(clips::clip_times(&times, a, b)).filter(|w| !w.is_empty()));
            }
            if windows.iter().all(Option::is_none) {
                return Err(Error::Usage(format!(
                    "{}: no points samples of {} in --frames {a}:{b}",
                    input.file,
                    targets.join(", ")
                )));
            }
            Some(windows)
        }
    };
    let (outputs, prims, failed) = relax_targets(input, targets, rests, job, windows.as_deref(), timings, progress)?;
    let t = Instant::now();
    progress(Progress::Write { path: &job.output });
    let custom = custom_layer_data(input, &prims, job, &frames_label(job))?;
    let data = write::build(meta, outputs, custom)?;
    timings.write = t.elapsed().as_secs_f64();
    Ok((data, prims, failed))
}

/// The preview's layer metadata: the input root layer's, and, when it authors no time range (a small layer that
/// sublayers the shot and applies the schema), the range of the relaxed and copied samples, so usdview plays them.
fn preview_metadata(meta: &LayerMetadata, prims: &[PrimReport]) -> LayerMetadata {
    let mut out = meta.clone();
    if meta.start_time_code.is_none() && meta.end_time_code.is_none() {
        let times = prims.iter().flat_map(|p| p.frames.iter().flatten().chain(&p.copied_frames)).copied();
        let (lo, hi) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)));
        if lo <= hi {
            (out.start_time_code, out.end_time_code) = (Some(lo), Some(hi));
        }
    }
    out
}

/// The distinct stage times relaxed over all prims (a default value counts as one frame): two meshes of a 24-frame
/// shot are 24 frames, not 48.
fn distinct_frames(prims: &[PrimReport]) -> usize {
    let mut times: Vec<Option<u64>> =
        prims.iter().flat_map(|p| p.frames.iter().map(|t| t.map(|t| (t + 0.0).to_bits()))).collect();
    times.sort_unstable();
    times.dedup();
    times.len()
}

/// The report of a job (its `total` time is set by the caller).
fn make_report(job: &Job, prims: Vec<PrimReport>, failed: Vec<PrimFailure>, timings: Timings) -> Report {
    let totals = Totals {
        prims: prims.len(),
        frames: distinct_frames(&prims),
        prim_frames: prims.iter().map(|p| p.frames.len()).sum(),
        vertices: prims.iter().map(|p| p.points).sum(),
        vertex_frames: prims.iter().map(|p| p.points * p.frames.len()).sum(),
    };
    Report {
        tool: "patchrelax",
        version: env!("CARGO_PKG_VERSION"),
        input: job.input.display().to_string(),
        output: job.output.display().to_string(),
        preview: job.preview.as_ref().map(|p| p.display().to_string()),
        frame_range: job.frames.map(|(a, b)| [a, b]),
        prims,
        failed,
        error: None,
        totals,
        timings,
    }
}

/// Relax every target (with `windows`: only the given sample times of each, skipping those with `None`), in
/// order; with `keep_going` a mesh that cannot be relaxed is listed instead of stopping the run.
#[allow(clippy::type_complexity)]
fn relax_targets(
    input: &Input,
    targets: &[String],
    rests: &[Option<String>],
    job: &Job,
    windows: Option<&[Option<Vec<f64>>]>,
    timings: &mut Timings,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Vec<PrimOutput>, Vec<PrimReport>, Vec<PrimFailure>)> {
    let mut outputs = Vec::with_capacity(targets.len());
    let mut prims = Vec::with_capacity(targets.len());
    let mut failed = Vec::new();
    for (index, path) in targets.iter().enumerate() {
        let window = match windows.map(|w| w[index].as_deref()) {
            Some(None) => continue,
            Some(Some(w)) => Some(w),
            None => None,
        };
        let overrides = match &rests[index] {
            Some(rest) => Overrides { rest: Some(RestOverride::Prim(rest.clone())), ..job.overrides.clone() },
            None => job.overrides.clone(),
        };
        let result = relax_prim(input, path, job, &overrides, window, &|p| match p {
            Progress::Prim { frames, .. } => progress(Progress::Prim { index, count: targets.len(), path, frames }),
            other => progress(other),
        });
        let (out, rep) = match result {
            Ok(r) => r,
            Err(e)
                if job.keep_going && matches!(e, Error::Prim { .. } | Error::Attribute { .. } | Error::Core { .. }) =>
            {
                failed.push(PrimFailure { path: path.clone(), error: e.to_string() });
                continue;
            }
            Err(e) => return Err(e),
        };
        timings.read += rep.timings.read;
        timings.relax += rep.timings.setup + rep.timings.relax;
        timings.derived += rep.timings.derived;
        outputs.push(out);
        prims.push(rep);
    }
    input.check_composition()?;
    if outputs.is_empty()
        && let Some(first) = failed.first()
    {
        return Err(Error::Usage(format!(
            "none of the {} meshes could be relaxed; the first: {}",
            failed.len(),
            first.error
        )));
    }
    Ok((outputs, prims, failed))
}

/// The chunk plan of a chunked run: every target's `points` sample times cut into chunks of `n`.
fn plan(input: &Input, targets: &[String], job: &Job, n: usize) -> Result<clips::ClipPlan> {
    let mut prims = Vec::with_capacity(targets.len());
    for path in targets {
        let times = pose_times(input, path)?;
        prims.push(clips::PlanPrim { path: path.clone(), times });
    }
    let mut plan = clips::ClipPlan::new(&job.input, &job.output, n, prims)?;
    plan.command_line = job.command_line.clone();
    Ok(plan)
}

/// Plan the chunks of `job` (its `chunk_frames`) without relaxing anything: for `patchrelax farm plan`.
pub fn plan_chunks(job: &Job) -> Result<clips::ClipPlan> {
    crate::panics::contain(&job.input.display().to_string(), || {
        let n = job.chunk_frames.unwrap_or(0);
        clips::check_request(&job.output, n)?;
        let dests = check_destinations(job)?;
        let input = read::open_with(&job.input, Some(job.hollow_above.unwrap_or(read::HOLLOW_ABOVE)))?;
        let targets = select_prims(&input, &job.prims, false)?;
        rests_per_prim(job, &targets)?;
        input.check_composition()?;
        dests.check_layers(&input.layer_files())?;
        let plan = plan(&input, &targets, job, n)?;
        check_clip_folder(&plan.folder(), job.force, &input.layer_files())?;
        Ok(plan)
    })
}

/// A chunked output's clip folder may exist only with `force`, and may never hold a layer of the input.
pub fn check_clip_folder(folder: &Path, force: bool, layers: &[PathBuf]) -> Result<()> {
    if folder.exists() {
        if !folder.is_dir() {
            return Err(Error::output(folder, "exists and is not a folder; the clip folder of the output goes here"));
        }
        if !force {
            return Err(Error::output(
                folder,
                "the clip folder exists (from another run); give --force to replace it, or choose another output",
            ));
        }
        let dir = atomic::absolute(folder);
        if let Some(l) = layers.iter().find(|l| atomic::absolute(l).starts_with(&dir)) {
            return Err(Error::output(
                folder,
                format!("holds {}, a layer of the input stage: it cannot be replaced", l.display()),
            ));
        }
    }
    Ok(())
}

/// Add one chunk's prim reports to the whole run's: frames appended, timings summed.
fn merge_reports(merged: &mut Vec<PrimReport>, reports: Vec<PrimReport>) {
    for rep in reports {
        let Some(m) = merged.iter_mut().find(|m| m.path == rep.path) else {
            merged.push(rep);
            continue;
        };
        m.frames.extend(rep.frames);
        m.stats.extend(rep.stats);
        m.timings.read += rep.timings.read;
        m.timings.setup += rep.timings.setup;
        m.timings.relax += rep.timings.relax;
        m.timings.derived += rep.timings.derived;
    }
}

fn frames_label(job: &Job) -> String {
    match (job.frames, job.chunk_frames) {
        (Some((a, b)), _) => format!("{a}:{b}"),
        (None, Some(n)) => format!("all (value clips of {n} samples)"),
        (None, None) => "all".to_owned(),
    }
}

/// Destinations: formats, folders, no two the same, none an input (see [`atomic::Destinations`]).
fn check_destinations(job: &Job) -> Result<atomic::Destinations> {
    write::check_format(&job.output)?;
    if let Some(n) = job.chunk_frames {
        clips::check_request(&job.output, n)?;
        if job.frames.is_some() || job.clip || job.keep_going {
            return Err(Error::Usage(
                "--chunk-frames covers every sample in value clips: it cannot be combined with --frames, --clip \
                 or --keep-going"
                    .into(),
            ));
        }
    }
    let mut dests = atomic::Destinations::new(&[&job.input]);
    dests.add(&job.output, "output", &write::LAYER_EXTENSIONS)?;
    if let Some(p) = &job.preview {
        // The preview root only sublayers two files: it stays text, readable and editable.
        dests.add(p, "preview", &["usda"])?;
    }
    if let Some(p) = &job.report {
        dests.add(p, "report", &["json"])?;
    }
    Ok(dests)
}

/// The rest prim of each target from `job.rest_prims` (paired with `job.prims` in order), checking the counts.
fn rests_per_prim(job: &Job, targets: &[String]) -> Result<Vec<Option<String>>> {
    if job.rest_prims.is_empty() {
        if let (Some(RestOverride::Prim(rest)), true) = (&job.overrides.rest, targets.len() > 1) {
            return Err(Error::Usage(format!(
                "one rest prim ({rest}) for {} meshes ({}) is ambiguous: give one rest prim per mesh, in order",
                targets.len(),
                targets.join(", ")
            )));
        }
        return Ok(vec![None; targets.len()]);
    }
    if job.rest_prims.len() != job.prims.len() {
        return Err(Error::Usage(format!(
            "{} rest prims for {} prims: give exactly one rest prim per prim, in the same order",
            job.rest_prims.len(),
            job.prims.len()
        )));
    }
    let mut pairs: Vec<(&String, &String)> = Vec::new();
    for (prim, rest) in job.prims.iter().zip(&job.rest_prims) {
        match pairs.iter().find(|(p, _)| *p == prim) {
            Some((_, other)) if *other != rest => {
                return Err(Error::Usage(format!("{prim} is given twice with different rest prims ({other}, {rest})")));
            }
            Some(_) => {}
            None => pairs.push((prim, rest)),
        }
    }
    Ok(targets.iter().map(|t| pairs.iter().find(|(p, _)| *p == t).map(|(_, r)| (*r).clone())).collect())
}

/// The prims to relax: the given paths (checked), or every Mesh applying `PatchRelaxAPI`.
fn select_prims(input: &Input, explicit: &[String], keep_going: bool) -> Result<Vec<String>> {
    let targets = select_prims_unchecked(input, explicit, keep_going)?;
    // The output authors an `over` for every component of each target's path: a name that is not a USD identifier
    // (a corrupt or hand-edited layer; openusd's text reader takes `def Mesh "a b"`) is refused before any work.
    for path in &targets {
        let names = path.split('/').filter(|n| !n.is_empty() && !n.contains('{'));
        if let Some(name) = names.into_iter().find(|n| !openusd::sdf::Path::is_valid_identifier(n)) {
            return Err(Error::prim(
                &input.file,
                path,
                format!(
                    "the prim name \"{name}\" is not a USD identifier (a letter or _, then letters, digits or _), \
                     so no layer can override it; Pixar's USD refuses such a layer (rename the prim)"
                ),
            ));
        }
    }
    Ok(targets)
}

fn select_prims_unchecked(input: &Input, explicit: &[String], keep_going: bool) -> Result<Vec<String>> {
    // Traverse the whole stage even for explicit prims: openusd reports composition errors (a missing reference
    // anywhere) only for what was composed, and `relax` must refuse the same stages `info` refuses.
    let meshes = input.meshes()?;
    if !explicit.is_empty() {
        let mut out: Vec<String> = Vec::new();
        for p in explicit {
            if !keep_going {
                input.mesh(p)?; // else checked (and reported) when the prim is relaxed
            }
            if !out.contains(p) {
                out.push(p.clone());
            }
        }
        return Ok(out);
    }
    let selected: Vec<&read::MeshEntry> = meshes.iter().filter(|m| m.has_api).collect();
    if selected.is_empty() {
        input.check_composition()?;
        let found = if meshes.is_empty() {
            "none".to_owned()
        } else {
            meshes.iter().map(|m| m.path.as_str()).collect::<Vec<_>>().join(", ")
        };
        return Err(Error::NothingToRelax { file: input.file.clone(), found });
    }
    if let Some(m) = selected.iter().find(|m| m.instance.is_some() && !keep_going) {
        // Reported like an explicit --prim: the over would be ignored.
        input.mesh(&m.path)?;
    }
    Ok(selected.into_iter().map(|m| m.path.clone()).collect())
}

/// One mesh's relax: read it, build its stencils and rest, relax the selected frames, derive extent and normals.
fn relax_prim(
    input: &Input,
    path: &str,
    job: &Job,
    overrides: &Overrides,
    window: Option<&[f64]>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(PrimOutput, PrimReport)> {
    let mut timings = PrimTimings::default();
    let t = Instant::now();
    let mut mesh = read_mesh(input, path, job, overrides, window)?;
    timings.read = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let prepared = prepare(input.file.as_str(), path, &mesh)?;
    timings.setup = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let relaxed = relax_frames(input.file.as_str(), path, &mut mesh, &prepared, progress)?;
    timings.relax = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (extents, normals) = derive(&mesh);
    timings.derived = t.elapsed().as_secs_f64();

    let report = PrimReport {
        path: path.to_owned(),
        rest: mesh.rest.describe(),
        points: mesh.point_count(),
        faces: mesh.topo.counts.len(),
        frames: relaxed.frames,
        copied_frames: relaxed.copied,
        stats: relaxed.stats,
        normals: mesh.normals.iter().map(AuthoredNormals::describe).collect(),
        skinned: mesh.skinned.as_ref().map(|s| SkinnedReport {
            skel_root: s.skel_root.clone(),
            skeleton: s.skeleton.clone(),
            animation: s.animation.clone(),
            normalised_weights: s.normalised,
            rigid_vertices: mesh.rigid_prior.as_deref().unwrap_or_default().iter().filter(|&&p| p >= 1.0).count(),
        }),
        settings: mesh.settings,
        timings,
    };
    let unbind_skeleton = mesh.skinned.is_some();
    let output =
        PrimOutput { path: path.to_owned(), times: mesh.times, points: mesh.poses, extents, normals, unbind_skeleton };
    Ok((output, report))
}

/// Everything read from the stage for one mesh.
struct MeshInput {
    settings: PrimSettings,
    topo: read::Topology,
    /// Stage times of the `points` samples (`None`: a default value only).
    times: Option<Vec<f64>>,
    /// Which of them `--frames` selects.
    selected: Vec<bool>,
    poses: Vec<Vec<[f32; 3]>>,
    rest: RestLayout,
    /// Per-run core settings (with the mask primvar read) and the rest settings.
    core: patchrelax::Settings,
    rest_settings: patchrelax::RestSettings,
    /// A time-sampled mask read at each selected frame (same layout as `poses`; `None` for the others); empty when
    /// the mask is static (then it is `core.mask`) or there is none.
    frame_masks: Vec<Option<Vec<f64>>>,
    /// The envelope of each pose: output = input + envelope · (relaxed − input).
    envelopes: Vec<f64>,
    normals: Vec<AuthoredNormals>,
    /// The UsdSkel skinning when the mesh is skinned (`poses` are then its skinned points, see [`crate::input::skel`]).
    skinned: Option<Skinned>,
    /// For a skinned mesh, the per-vertex rigid prior from its skin weights (one entry per point: the largest
    /// normalised joint weight, 1.0 for a vertex fully weighted to one joint, lower in blend zones, 0.5 halfway
    /// between two joints); `None` for other meshes. Not used by the core yet: it is the input of the core's
    /// rigidity measure, to be handed to it with the other per-run core data.
    rigid_prior: Option<Vec<f64>>,
}

/// An authored normals attribute and, for `faceVarying`/`uniform` values that fit the topology, the smoothing
/// groups its values define (kept by the recomputed normals, see [`crate::output::derived`]).
struct AuthoredNormals {
    output: NormalsOutput,
    groups: Option<SmoothingGroups>,
}

impl AuthoredNormals {
    /// For the report, e.g. `normals (faceVarying, recomputed keeping 500 smoothing groups)`.
    fn describe(&self) -> String {
        let n = &self.output;
        match (n.interpolation, &self.groups) {
            (None, _) if MOTION.contains(&n.attr.as_str()) => format!("{} (blocked: {MOTION_REASON})", n.attr),
            (None, _) => format!("{} (blocked)", n.attr),
            (Some(i), Some(g)) => {
                format!("{} ({}, recomputed keeping {} smoothing groups)", n.attr, i.token(), g.len())
            }
            (Some(i @ (Interpolation::FaceVarying | Interpolation::Uniform)), None) => format!(
                "{} ({}, recomputed without smoothing groups: the authored values do not fit the topology)",
                n.attr,
                i.token()
            ),
            (Some(i), None) => format!("{} ({}, recomputed)", n.attr, i.token()),
        }
    }
}

impl MeshInput {
    fn point_count(&self) -> usize {
        self.poses[0].len()
    }
}

/// Read a mesh's settings (schema, then overrides), topology, posed points, rest, mask and authored normals.
/// With `window`, only those sample times are read and relaxed (a value clip's).
fn read_mesh(input: &Input, path: &str, job: &Job, overrides: &Overrides, window: Option<&[f64]>) -> Result<MeshInput> {
    let file = input.file.as_str();
    let prim = input.mesh(path)?;
    let mut settings = PrimSettings::read_except(input, &prim, overrides)?;
    settings.apply(overrides);
    settings.check(file, path)?;
    let topo = input.topology(&prim)?;
    let skinned = Skinned::read(input, &prim)?;
    let (times, selected) = match window {
        Some(w) => (Some(w.to_vec()), vec![true; w.len()]),
        None => {
            let all_times = match &skinned {
                Some(s) => s.times.clone().unwrap_or_default(),
                None => input.sample_times(&prim, "points")?,
            };
            let times = (!all_times.is_empty()).then_some(all_times);
            let selected = select_frames(file, path, times.as_deref(), job.frames)?;
            (times, selected)
        }
    };
    let poses = match &skinned {
        Some(s) => s.poses(input, times.as_deref())?,
        None => input.read_vec3(&prim, "points", times.as_deref())?,
    };
    let point_count = poses[0].len();
    let rest = match skinned.as_ref().and_then(|s| skinned_rest(input, path, s, &settings).transpose()) {
        Some(rest) => rest?,
        None => layout::resolve(input, &prim, &topo, point_count, &settings)?,
    };
    let mut core = settings.core();
    let mut frame_masks = Vec::new();
    if !settings.mask_primvar.is_empty() {
        let name = layout::mask_attribute(input, &prim, &settings.mask_primvar)?;
        match times.as_deref() {
            Some(ts) if layout::mask_is_animated(input, &prim, &name)? => {
                frame_masks = ts
                    .iter()
                    .zip(&selected)
                    .map(|(&t, &sel)| {
                        sel.then(|| layout::read_mask(input, &prim, &name, point_count, Some(t))).transpose()
                    })
                    .collect::<Result<_>>()?;
            }
            _ => core.mask = Some(layout::read_mask(input, &prim, &name, point_count, None)?),
        }
    }
    if !settings.pin_subset.is_empty() {
        // Pinned vertices get mask 0 in the static mask and in every frame's mask.
        let pinned = layout::subset_vertices(input, &prim, &topo, &settings.pin_subset, point_count)?;
        let pin = |mask: &mut Vec<f64>| pinned.iter().for_each(|&v| mask[v] = 0.0);
        if frame_masks.is_empty() {
            pin(core.mask.get_or_insert_with(|| vec![1.0; point_count]));
        }
        frame_masks.iter_mut().flatten().for_each(pin);
    }
    let envelopes = schema::envelopes(input, &prim, &settings, overrides.envelope.is_some(), times.as_deref())?;
    let normals = authored_normals(input, &prim, &topo)?;
    let rest_settings = settings.rest();
    let rigid_prior = skinned.as_ref().map(|s| s.rigid_prior.clone());
    Ok(MeshInput {
        settings,
        topo,
        times,
        selected,
        poses,
        rest,
        core,
        rest_settings,
        frame_masks,
        envelopes,
        normals,
        skinned,
        rigid_prior,
    })
}

/// The rest of a skinned mesh where it differs from [`layout::resolve`]'s: with no rest prim (the default layout
/// `restPrim` unset) the bind pose, the mesh's own `points`; with layout `restTime` the skinned pose at that time
/// (unauthored: the animation's first sample). `None`: as for any mesh.
fn skinned_rest(input: &Input, path: &str, skinned: &Skinned, settings: &PrimSettings) -> Result<Option<RestLayout>> {
    Ok(match settings.layout {
        schema::Layout::RestPrim if settings.rest_prim.is_none() => Some(RestLayout::Fixed {
            points: skinned.bind_pose(),
            source: format!(
                "{path}.points through primvars:skel:geomBindTransform (the bind pose of the skinned mesh)"
            ),
        }),
        schema::Layout::RestTime => {
            let time = settings.rest_time.or_else(|| skinned.times.as_ref().and_then(|t| t.first().copied()));
            Some(RestLayout::Fixed {
                points: skinned.pose(input, time)?,
                source: format!("{path} skinned by {} at {}", skinned.animation, crate::error::Time(time)),
            })
        }
        _ => None,
    })
}

/// The stage times a mesh is posed at: its animation's samples when UsdSkel skins it, else its `points` samples.
fn pose_times(input: &Input, path: &str) -> Result<Vec<f64>> {
    let prim = input.mesh(path)?;
    match Skinned::read(input, &prim)? {
        Some(s) => Ok(s.times.unwrap_or_default()),
        None => input.sample_times(&prim, "points"),
    }
}

/// Which samples `--frames START:END` selects (all without it; the single default value when there are no samples);
/// a range that selects none of the mesh's samples is an error naming them.
fn select_frames(file: &str, path: &str, times: Option<&[f64]>, frames: Option<(f64, f64)>) -> Result<Vec<bool>> {
    let selected: Vec<bool> = match (times, frames) {
        (Some(ts), Some((a, b))) => ts.iter().map(|t| (a..=b).contains(t)).collect(),
        (Some(ts), None) => vec![true; ts.len()],
        (None, _) => vec![true],
    };
    if let (Some(ts), Some((a, b))) = (times, frames)
        && !selected.contains(&true)
    {
        let (first, last) = (ts[0], ts[ts.len() - 1]);
        return Err(Error::prim(
            file,
            path,
            format!("no points samples in --frames {a}:{b} (its {} samples lie in {first}..{last})", ts.len()),
        ));
    }
    Ok(selected)
}

/// The mesh's stencils and, for a fixed rest, its rest precompute (built once, shared by every frame).
struct Prepared {
    stencils: Stencils,
    rest: Option<patchrelax::Rest>,
}

fn prepare(file: &str, path: &str, mesh: &MeshInput) -> Result<Prepared> {
    let point_count = mesh.point_count();
    let stencils = Stencils::from_polygons(&mesh.topo.counts, &mesh.topo.indices, point_count)
        .map_err(|e| Error::core(file, path, " (topology)", e))?;
    mesh.core.validate(point_count).map_err(|e| Error::core(file, path, "", e))?;
    let rest = match &mesh.rest {
        RestLayout::Fixed { points, source } => Some(
            patchrelax::Rest::new(&stencils, points, &mesh.rest_settings)
                .map_err(|e| Error::core(file, path, format!(" (rest {source})"), e))?,
        ),
        RestLayout::Current => None,
    };
    Ok(Prepared { stencils, rest })
}

/// What relaxing a mesh's frames did: the relaxed and the copied sample times, and the core's stats per frame.
struct Relaxed {
    frames: Vec<Option<f64>>,
    copied: Vec<f64>,
    stats: Vec<FrameStats>,
}

/// Relax the selected frames in place, in parallel (each from its own input pose, A30); the first failure, in time
/// order, is the error.
fn relax_frames(
    file: &str,
    path: &str,
    mesh: &mut MeshInput,
    prepared: &Prepared,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Relaxed> {
    let frame_count = mesh.selected.iter().filter(|s| **s).count();
    progress(Progress::Prim { index: 0, count: 1, path, frames: frame_count });
    let (stencils, times, rest_settings) = (&prepared.stencils, &mesh.times, &mesh.rest_settings);
    let (frame_masks, envelopes) = (&mesh.frame_masks, &mesh.envelopes);
    let results: Vec<Option<std::result::Result<Stats, (String, patchrelax::Error)>>> = mesh
        .poses
        .par_iter_mut()
        .zip(mesh.selected.par_iter())
        .enumerate()
        .map(|(i, (pose, &sel))| {
            if !sel {
                return None;
            }
            let at = match times {
                Some(ts) => format!(" at time {}", ts[i]),
                None => " at the default time".to_owned(),
            };
            let framed;
            let core = match frame_masks.get(i) {
                Some(Some(mask)) => {
                    framed = patchrelax::Settings { mask: Some(mask.clone()), ..mesh.core.clone() };
                    &framed
                }
                _ => &mesh.core,
            };
            let envelope = envelopes[i];
            let before = (envelope < 1.0).then(|| pose.clone());
            let result = match &prepared.rest {
                Some(r) => patchrelax::relax(stencils, r, pose, core).map_err(|e| (at, e)),
                None => patchrelax::Rest::new(stencils, pose, rest_settings)
                    .and_then(|r| patchrelax::relax(stencils, &r, pose, core))
                    .map_err(|e| (at, e)),
            };
            if let (Ok(_), Some(before)) = (&result, before) {
                blend(pose, &before, envelope);
            }
            progress(Progress::Frame);
            Some(result)
        })
        .collect();
    let mut relaxed =
        Relaxed { frames: Vec::with_capacity(frame_count), copied: Vec::new(), stats: Vec::with_capacity(frame_count) };
    for (i, r) in results.into_iter().enumerate() {
        let time = times.as_ref().map(|ts| ts[i]);
        match r {
            None => relaxed.copied.extend(time),
            Some(Err((at, e))) => return Err(Error::core(file, path, at, e)),
            Some(Ok(s)) => {
                relaxed.frames.push(time);
                relaxed.stats.push(FrameStats { time, envelope: mesh.envelopes[i], stats: s });
            }
        }
    }
    Ok(relaxed)
}

/// `relaxed ← input + envelope · (relaxed − input)`, per coordinate in f64 (envelope 0 gives the input back exactly).
fn blend(relaxed: &mut [[f32; 3]], input: &[[f32; 3]], envelope: f64) {
    for (r, p) in relaxed.iter_mut().zip(input) {
        for k in 0..3 {
            let (a, b) = (f64::from(p[k]), f64::from(r[k]));
            r[k] = (a + envelope * (b - a)) as f32;
        }
    }
}

/// Extent of every frame and the authored normals recomputed for the relaxed points, keeping their smoothing
/// groups (blocked ones stay blocked).
fn derive(mesh: &MeshInput) -> (Vec<[[f32; 3]; 2]>, Vec<NormalsOutput>) {
    let extents = mesh.poses.par_iter().map(|p| derived::extent(p)).collect();
    let normals = mesh
        .normals
        .iter()
        .map(|n| NormalsOutput {
            values: match n.output.interpolation {
                Some(interp) => mesh
                    .poses
                    .par_iter()
                    .map(|p| derived::normals_keeping(&mesh.topo, p, interp, n.groups.as_ref()))
                    .collect(),
                None => Vec::new(),
            },
            ..n.output.clone()
        })
        .collect();
    (extents, normals)
}

/// The normals attributes the mesh authors (`normals`, `primvars:normals`) with their interpolation and, for
/// faceVarying and uniform ones, the smoothing groups of their values (default, else earliest sample; indices
/// expanded).
fn authored_normals(input: &Input, prim: &usd::Prim, topo: &read::Topology) -> Result<Vec<AuthoredNormals>> {
    let path = prim.path().as_str();
    let mut out = Vec::new();
    for (name, fallback) in [("normals", Interpolation::Vertex), ("primvars:normals", Interpolation::Constant)] {
        let attr = prim.attribute(name);
        let Some(type_name) = attr.type_name().map_err(|e| input.attr_err(path, name, &e))? else { continue };
        let Some(value) = input.static_value(&attr)? else { continue };
        let interp = attr.get_metadata::<Value>("interpolation").map_err(|e| input.attr_err(path, name, &e))?;
        let interpolation = match interp.as_ref().and_then(|v| v.as_str()) {
            None => Some(fallback),
            Some(token) => Interpolation::parse(token),
        };
        let indices = layout::primvar_indices(input, prim, name, None)?;
        let block_indices = indices.is_some();
        let groups = match interpolation {
            Some(i @ (Interpolation::FaceVarying | Interpolation::Uniform)) => {
                // Values that are not 3-vectors or indices out of range: no groups (recomputed as without them).
                let values = read::vec3_array(value).ok();
                let values = match (values, &indices) {
                    (Some(v), Some(ix)) => ix
                        .iter()
                        .map(|&k| usize::try_from(k).ok().and_then(|k| v.get(k).copied()))
                        .collect::<Option<Vec<_>>>(),
                    (v, None) => v,
                    (None, Some(_)) => None,
                };
                values.and_then(|v| SmoothingGroups::new(&topo.counts, &topo.indices, i, &v))
            }
            _ => None,
        };
        let output = NormalsOutput {
            attr: name.to_owned(),
            type_name: type_name.as_str().to_owned(),
            interpolation,
            values: Vec::new(),
            block_indices,
        };
        out.push(AuthoredNormals { output, groups });
    }
    // Velocities and accelerations are blocked, not recomputed: the input's describe the unrelaxed motion (motion
    // blur would disagree with the relaxed points by the correction's change per frame), and ones derived from
    // the relaxed samples would need each frame's neighbours, which a chunk or a `--frames` run does not have.
    // Blocked, renderers interpolate the relaxed points' own samples, which is consistent in every run.
    for name in MOTION {
        let attr = prim.attribute(name);
        let Some(type_name) = attr.type_name().map_err(|e| input.attr_err(path, name, &e))? else { continue };
        let sampled = attr.num_time_samples().map_err(|e| input.attr_err(path, name, &e))? > 0;
        let default = attr.get::<Value>().map_err(|e| input.attr_err(path, name, &e))?;
        if !sampled && default.is_none_or(|v| v.is_value_block()) {
            continue;
        }
        let type_name = type_name.as_str().to_owned();
        let output = NormalsOutput {
            attr: name.to_owned(),
            type_name,
            interpolation: None,
            values: Vec::new(),
            block_indices: false,
        };
        out.push(AuthoredNormals { output, groups: None });
    }
    Ok(out)
}

/// The motion attributes the output blocks when the mesh authors them (see [`authored_normals`]).
pub const MOTION: [&str; 2] = ["velocities", "accelerations"];

/// Why [`MOTION`] attributes are blocked, in the report.
const MOTION_REASON: &str =
    "the input's values describe the unrelaxed motion; renderers use the relaxed points' samples";

/// The output's `customLayerData`: the input root layer's own entries, and
/// `patchRelax = { tool, version, input, inputLayer, commandLine, frames, time, prims = { "/path" = { settings…,
/// rest } } }` — the provenance of the run (the input layer as given, the command line, the frame range, the UTC
/// time) and each mesh's settings.
fn custom_layer_data(input: &Input, prims: &[PrimReport], job: &Job, frames: &str) -> Result<Value> {
    let per_prim = prims.iter().map(|p| {
        let mut settings = serde_json::to_value(&p.settings).unwrap_or_default();
        if let Some(obj) = settings.as_object_mut() {
            obj.insert("rest".into(), serde_json::Value::String(p.rest.clone()));
        }
        (p.path.clone(), write::from_json(&settings).unwrap_or_else(|| write::dictionary([])))
    });
    let frames = frames.to_owned();
    let mut ours = vec![
        ("tool".to_owned(), Value::String("patchrelax".into())),
        ("version".to_owned(), Value::String(env!("CARGO_PKG_VERSION").into())),
        ("input".to_owned(), Value::String(input_name(&input.path))),
        ("inputLayer".to_owned(), Value::String(job.input.display().to_string())),
        ("frames".to_owned(), Value::String(frames)),
        ("time".to_owned(), Value::String(utc_now())),
        ("prims".to_owned(), write::dictionary(per_prim)),
    ];
    if !job.command_line.is_empty() {
        ours.push(("commandLine".to_owned(), Value::String(shell_words(&job.command_line))));
    }
    let mut all = match input.custom_layer_data()? {
        Some(Value::Dictionary(d)) => d,
        _ => Default::default(),
    };
    all.insert("patchRelax".to_owned(), write::dictionary(ours));
    Ok(Value::Dictionary(all))
}

/// Words joined with spaces, each quoted when it needs to be for a POSIX shell.
pub fn shell_words(words: &[String]) -> String {
    let quote = |w: &String| {
        let plain = !w.is_empty() && w.chars().all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
        if plain { w.clone() } else { format!("'{}'", w.replace('\'', "'\\''")) }
    };
    words.iter().map(quote).collect::<Vec<_>>().join(" ")
}

/// The current UTC time as ISO 8601 (`2026-12-15T14:30:00Z`), from the system clock (days to a civil date by
/// Hinnant's algorithm; no time-zone data needed).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    iso8601(secs)
}

fn iso8601(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn input_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_times_are_iso_8601() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso8601(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(iso8601(1_797_345_000), "2026-12-15T14:30:00Z");
        assert_eq!(iso8601(-86_400), "1969-12-31T00:00:00Z");
    }

    #[test]
    fn command_lines_are_quoted_for_a_shell() {
        let words = ["patchrelax", "relax", "my shot.usda", "-o", "it's.usdc", "--frames", "1:5"].map(String::from);
        assert_eq!(shell_words(&words), "patchrelax relax 'my shot.usda' -o 'it'\\''s.usdc' --frames 1:5");
    }
}
