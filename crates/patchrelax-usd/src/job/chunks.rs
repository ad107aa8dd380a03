//! The chunk plan of a chunked run ([`Job::chunk_frames`], value clips: see [`crate::output::clips`]): every
//! target's sample times cut into chunks, the clip folder's checks, and the chunks' reports merged into the run's.

use crate::error::{Advice, Error, Result};
use crate::input::read::{self, Input};
use crate::output::atomic;
use crate::output::clips;
use crate::output::report::PrimReport;
use crate::panics;
use std::path::{Path, PathBuf};

use super::mesh::pose_times;
use super::targets::{rests_per_prim, select_prims};
use super::{Job, check_destinations};

/// The chunk plan of a chunked run: every target's `points` sample times cut into chunks of `n`.
pub(super) fn plan(input: &Input, targets: &[String], job: &Job, n: usize) -> Result<clips::ClipPlan> {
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
    panics::contain(&job.input.display().to_string(), || {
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
            return Err(Error::output(folder, "the clip folder exists (from another run); choose another output")
                .advised(Advice::Replace));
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
pub(super) fn merge_reports(merged: &mut Vec<PrimReport>, reports: Vec<PrimReport>) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Advice;
    use crate::input::test_stage::TestDir;

    #[test]
    fn an_existing_clip_folder_is_replaced_only_when_asked_and_never_when_it_holds_input() {
        let dir = TestDir::new("chunks-folder");
        let folder = dir.path("out.clips");
        assert!(check_clip_folder(&folder, false, &[]).is_ok(), "a new folder");
        std::fs::write(&folder, "").unwrap();
        let file = check_clip_folder(&folder, true, &[]).unwrap_err().to_string();
        assert!(file.contains("exists and is not a folder"), "{file}");
        std::fs::remove_file(&folder).unwrap();
        std::fs::create_dir(&folder).unwrap();
        let kept = check_clip_folder(&folder, false, &[]).unwrap_err();
        assert_eq!(kept.advice(), Some(Advice::Replace));
        assert!(!kept.to_string().contains("--"), "{kept}");
        assert!(check_clip_folder(&folder, true, &[]).is_ok());
        let input = folder.join("shot.usda");
        let holds = check_clip_folder(&folder, true, &[input]).unwrap_err().to_string();
        assert!(holds.contains("a layer of the input stage: it cannot be replaced"), "{holds}");
    }
}
