//! The relax job: stage in, new layer out.
//!
//! For each selected mesh: settings (schema + overrides) → topology → [`patchrelax::Stencils`] (once) → posed
//! points at every stage time sample → rest ([`crate::input::layout`]) → [`patchrelax::Rest`] (once, or per frame
//! in `current` layout) → [`patchrelax::relax`](fn@patchrelax::relax) per frame, frames in parallel with rayon →
//! extent and normals → [`crate::output::write`]. Every destination is checked before any work and written through
//! a temporary file, so a failure leaves no output behind.
//!
//! With a frame range ([`Job::frames`]) only samples in that closed range are relaxed; the other samples are
//! copied unchanged into the output layer, because a stronger layer with samples hides every weaker sample. A mesh
//! whose `points` have no samples (only a default) is relaxed whatever the range.
//!
//! Chunked runs ([`Job::chunk_frames`], see [`crate::output::clips`]) cut the samples into chunks and run the same
//! steps per chunk on that chunk's samples only (read, relax, derive, write its value clip, drop), then write the top
//! layer; [`Job::clip`] writes a single chunk's clip (a farm task).
//!
//! | file | step |
//! |---|---|
//! | this file | orchestration: destinations, the unchunked and chunked runs, in memory, the report |
//! | [`targets`] | which meshes, each with which rest prim |
//! | [`chunks`] | the chunk plan of a chunked run, the clip folder's checks, merged reports |
//! | [`mesh`] | reading one mesh: settings, topology, posed points, rest, mask, envelopes |
//! | [`frames`] | relaxing one mesh: stencils and rest once, then its frames in parallel |
//! | [`envelope`] | blending each relaxed frame with its input |
//! | [`normals`] | authored normals recomputed, motion vectors blocked |
//! | [`metadata`] | the output's provenance (`customLayerData`), dates, shell quoting, the preview's time range |

mod chunks;
mod envelope;
mod frames;
mod mesh;
mod metadata;
mod normals;
mod targets;

pub use chunks::{check_clip_folder, plan_chunks};
pub use metadata::shell_words;
pub use normals::MOTION;

use crate::error::{Advice, Error, Result};
use crate::input::read::{self, Input, LayerMetadata};
use crate::output::atomic::{self, Staged};
use crate::output::clips;
use crate::output::report::{PrimFailure, PrimReport, Report, Timings, Totals};
use crate::output::write::{self, PrimOutput};
use crate::panics;
use crate::schema::{Overrides, RestOverride};
use chunks::{merge_reports, plan};
use frames::relax_prim;
use mesh::pose_times;
use metadata::{custom_layer_data, frames_label, preview_metadata};
use openusd::sdf;
use std::path::{Path, PathBuf};
use std::time::Instant;
use targets::{rests_per_prim, select_prims};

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
    /// ([`crate::input::samples`]); `None`: [`read::HOLLOW_ABOVE`].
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
    let result = panics::contain(&job.input.display().to_string(), || run_contained(job, dests, progress));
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
    panics::contain(&job.input.display().to_string(), || build_layer(job, None, progress, Instant::now()))
}

/// [`relax_in_memory`] for a command that writes `dests` (each checked against every layer the stage composes).
pub(crate) fn relax_for(
    job: &Job,
    dests: &atomic::Destinations,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<InMemory> {
    panics::contain(&job.input.display().to_string(), || build_layer(job, Some(dests), progress, Instant::now()))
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
        (true, None) => {
            return Err(
                Error::Usage("a single value clip needs a frame range (START:END)".into()).advised(Advice::ClipFrames)
            );
        }
        (true, Some((a, b))) => {
            let mut windows = Vec::new();
            for path in targets {
                let times = pose_times(input, path)?;
                windows.push(Some(clips::clip_times(&times, a, b)).filter(|w| !w.is_empty()));
            }
            if windows.iter().all(Option::is_none) {
                return Err(Error::Usage(format!(
                    "{}: no points samples of {} in frames {a}:{b}",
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
                if job.keep_going
                    && matches!(e.unadvised(), Error::Prim { .. } | Error::Attribute { .. } | Error::Core { .. }) =>
            {
                failed.push(PrimFailure { path: path.clone(), error: e.to_string(), advice: e.advice() });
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

/// Destinations: formats, folders, no two the same, none an input (see [`atomic::Destinations`]).
pub(super) fn check_destinations(job: &Job) -> Result<atomic::Destinations> {
    write::check_format(&job.output)?;
    if let Some(n) = job.chunk_frames {
        clips::check_request(&job.output, n)?;
        if job.frames.is_some() || job.clip || job.keep_going {
            return Err(Error::Usage(
                "a chunked output covers every sample in value clips: it cannot be combined with a frame range, a \
                 single clip or keep-going"
                    .into(),
            )
            .advised(Advice::ChunkedAlone));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contradictory_options_are_refused_before_any_work_in_the_library_s_words() {
        let chunked = Job {
            input: "in.usda".into(),
            output: "out.usda".into(),
            chunk_frames: Some(4),
            frames: Some((1.0, 2.0)),
            ..Default::default()
        };
        let e = check_destinations(&chunked).unwrap_err();
        assert_eq!(e.advice(), Some(Advice::ChunkedAlone));
        let zero = Job { chunk_frames: Some(0), frames: None, ..chunked.clone() };
        let z = check_destinations(&zero).unwrap_err();
        assert_eq!(z.advice(), Some(Advice::ChunkSize));
        for e in [e, z] {
            let msg = e.to_string();
            assert!(!msg.contains("--"), "a library message names no flag: {msg}");
        }
    }
}
