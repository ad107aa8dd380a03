//! `patchrelax farm`: a chunked shot ([`patchrelax_usd::output::clips`]) as a farm job. `plan` writes a job folder of
//! plain files (one shell script per chunk, each a `patchrelax relax … --frames A:B --clip` into its value clip,
//! a Slurm array script and a dependent assemble script) and, with `--engine local`, runs it here on a number of
//! workers; `assemble` checks every clip and writes the top layer.

use crate::CliResult;
use crate::relax::RelaxArgs;
use clap::{Args, Subcommand, ValueEnum};
use patchrelax_usd::job::shell_words;
use patchrelax_usd::output::atomic::{Staged, StagedFolder};
use patchrelax_usd::output::clips::{self, ClipPlan};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const PLAN_EXAMPLES: &str = "\
Examples:
  # a Slurm array job, one task per 24 frames, then the assemble step once every task succeeded
  patchrelax farm plan shot.usdc -o shot.relaxed.usda --chunk-frames 24 --engine slurm
  sh shot.relaxed.farm/submit-slurm.sh
  # OpenCue: a pyoutline job script (one frame per chunk, then an assemble layer)
  patchrelax farm plan shot.usdc -o shot.relaxed.usda --chunk-frames 24 --engine opencue
  python3 shot.relaxed.farm/opencue-job.py
  # no farm: the same tasks on this machine, 2 at a time, then assembled
  patchrelax farm plan shot.usdc -o shot.relaxed.usda --chunk-frames 24 --engine local --workers 2
  # a failed task is rerun alone, then the top layer is written
  sh shot.relaxed.farm/tasks/0003.sh && patchrelax farm assemble shot.relaxed.usda

The job folder (OUTPUT-STEM.farm/ next to the output) holds plan.json (prims, sample times, chunks), tasks/NNNN.sh
(one `patchrelax relax INPUT -o CLIP --frames A:B --clip ...` per chunk, with the same settings flags),
run-task.sh K, assemble.sh, opencue-job.py (pyoutline), slurm-array.sbatch (#SBATCH --array=0-N),
slurm-assemble.sbatch and submit-slurm.sh (sbatch the array, then the assemble job with --dependency=afterok).
Logs go to logs/. Paths are absolute, so the files run
from any folder of a shared file system; edit the #SBATCH lines for your partition and limits. The clip folder
(OUTPUT-STEM.clips/) is created empty; an existing job or clip folder is refused unless --force.";

const ASSEMBLE_EXAMPLES: &str = "\
Examples:
  patchrelax farm assemble shot.relaxed.usda

Reads OUTPUT-STEM.farm/plan.json, checks that every chunk's clip exists, opens and has every expected time sample
of every mesh, then writes the .usda top layer (clips metadata, attribute declarations, layer metadata and
provenance) and the clips' manifest. A missing or bad chunk is named with its frames and nothing is written.";

#[derive(Subcommand, Debug)]
pub enum FarmCommand {
    /// Write a job folder running a chunked relax as one task per chunk (Slurm array job, OpenCue job, or local
    /// workers).
    Plan(Box<PlanArgs>),
    /// Check every value clip of a plan and write the top layer.
    Assemble(AssembleArgs),
}

/// Where the tasks run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Engine {
    /// Write a Slurm array job (submit it with the folder's submit-slurm.sh).
    Slurm,
    /// Run the tasks on this machine with --workers processes, then assemble.
    Local,
    /// Write an OpenCue job script (opencue-job.py, pyoutline): a layer of one frame per chunk and a dependent
    /// assemble layer; `python opencue-job.py` launches it, `--serialize` prints the job XML.
    Opencue,
}

#[derive(Args, Debug)]
#[command(after_help = PLAN_EXAMPLES)]
#[command(mut_arg("output", |a| a.help("The top layer (.usda; the clips are .usdc in OUTPUT-STEM.clips/ next to it)")))]
#[command(mut_arg("preview", |a| a.help("Also write a root layer sublayering the top layer over the input (by assemble)")))]
#[command(mut_arg("live", |a| a.hide(true)), mut_arg("frames", |a| a.hide(true)), mut_arg("clip", |a| a.hide(true)))]
#[command(mut_arg("report", |a| a.hide(true)), mut_arg("keep_going", |a| a.hide(true)))]
pub struct PlanArgs {
    #[command(flatten)]
    pub relax: RelaxArgs,
    /// Where the tasks run: slurm (write the array job), opencue (write a pyoutline job) or local (run it here now).
    #[arg(long, value_enum)]
    pub engine: Engine,
    /// Tasks run at once with --engine local (default: one per core).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::parse_threads)]
    pub workers: Option<usize>,
}

#[derive(Args, Debug)]
#[command(after_help = ASSEMBLE_EXAMPLES)]
pub struct AssembleArgs {
    /// The top layer the plan was made for (.usda); its plan is OUTPUT-STEM.farm/plan.json next to it.
    pub output: PathBuf,
}

pub fn run(cmd: FarmCommand) -> CliResult {
    match cmd {
        FarmCommand::Plan(args) => plan(*args),
        FarmCommand::Assemble(args) => assemble(&args.output),
    }
}

/// The job folder of a top layer: `DIR/STEM.farm`.
fn job_folder(output: &Path) -> PathBuf {
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    patchrelax_usd::output::atomic::folder(output).join(format!("{stem}.farm"))
}

fn absolute(p: &Path) -> PathBuf {
    patchrelax_usd::output::atomic::absolute(p)
}

fn plan(args: PlanArgs) -> CliResult {
    let r = &args.relax;
    if r.chunk_frames.is_none() {
        return Err("farm plan needs --chunk-frames N (stage time samples per task)".into());
    }
    for (given, flag) in [
        (r.frames.is_some(), "--frames"),
        (r.clip, "--clip"),
        (r.live, "--live"),
        (r.report.is_some(), "--report"),
        (r.keep_going, "--keep-going"),
    ] {
        if given {
            return Err(format!("farm plan: {flag} is not supported (each task relaxes its chunk's frames)"));
        }
    }
    if args.workers.is_some() && args.engine != Engine::Local {
        return Err("--workers is for --engine local".into());
    }
    // The output's folder is created (the job and clip folders go next to the top layer); removed again when
    // the plan is refused.
    let out_folder = patchrelax_usd::output::atomic::folder(&r.output);
    // The folders this creates, deepest first (to remove, empty, if the plan is refused).
    let created: Vec<PathBuf> = out_folder
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .map(Path::to_path_buf)
        .collect();
    if !created.is_empty() {
        std::fs::create_dir_all(&out_folder).map_err(|e| format!("{}: cannot create: {e}", out_folder.display()))?;
    }
    let planned = (|| -> CliResult<_> {
        let mut job = r.job()?;
        job.input = absolute(&job.input);
        job.output = absolute(&job.output);
        if let Some(p) = &mut job.preview {
            *p = absolute(p);
        }
        let plan = patchrelax_usd::job::plan_chunks(&job).map_err(crate::advice::message)?;
        Ok((job, plan))
    })();
    let (job, mut plan) = match planned {
        Ok(p) => p,
        Err(e) => {
            for dir in &created {
                let _ = std::fs::remove_dir(dir);
            }
            return Err(e);
        }
    };
    plan.command_line = std::env::args().collect();
    plan.preview = job.preview.clone();
    let jobs = job_folder(&job.output);
    if jobs.exists() && !r.force {
        return Err(format!(
            "{}: the job folder exists (from another run); give --force to replace it",
            jobs.display()
        ));
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the patchrelax executable: {e}"))?;
    let exe = exe.display().to_string();

    let staged_jobs = StagedFolder::create(&jobs).map_err(|e| e.to_string())?;
    let staged_clips = StagedFolder::create(&plan.folder()).map_err(|e| e.to_string())?;
    let tmp = staged_jobs.path().to_owned();
    let mkdir = |p: PathBuf| std::fs::create_dir(&p).map_err(|e| format!("{}: cannot create: {e}", p.display()));
    mkdir(tmp.join("tasks"))?;
    mkdir(tmp.join("logs"))?;
    let write = |name: &str, text: String| -> CliResult {
        Staged::write(&tmp.join(name), |w| w.write_all(text.as_bytes()))
            .and_then(Staged::commit)
            .map_err(|e| e.to_string())
    };
    let flags = r.setting_flags();
    let folder = plan.folder();
    for (k, chunk) in plan.chunks.iter().enumerate() {
        let mut words = vec![exe.clone(), "relax".into(), job.input.display().to_string(), "-o".into()];
        words.push(folder.join(&chunk.file).display().to_string());
        words.extend(["--frames".into(), format!("{:?}:{:?}", chunk.first, chunk.last), "--clip".into()]);
        words.extend(flags.iter().cloned());
        let text = format!(
            "#!/bin/sh\n# patchrelax farm task {k} of {}: chunk frames {}:{} -> {}\nexec {}\n",
            plan.chunks.len(),
            chunk.first,
            chunk.last,
            chunk.file,
            shell_words(&words)
        );
        write(&format!("tasks/{k:04}.sh"), text)?;
    }
    let q = |p: &Path| shell_words(&[p.display().to_string()]);
    let assemble_cmd = shell_words(&[exe.clone(), "farm".into(), "assemble".into(), job.output.display().to_string()]);
    write(
        "assemble.sh",
        format!("#!/bin/sh\n# patchrelax farm: check every clip and write the top layer\nexec {assemble_cmd}\n"),
    )?;
    let name = format!("patchrelax-{}", job.output.file_stem().unwrap_or_default().to_string_lossy());
    write(
        "run-task.sh",
        format!(
            "#!/bin/sh\n# Run task K of this job (0-based): sh run-task.sh K\nexec sh {}/\"$(printf %04d \"$1\")\".sh\n",
            q(&jobs.join("tasks"))
        ),
    )?;
    write("opencue-job.py", opencue_script(&name, plan.chunks.len(), &jobs))?;
    let n = plan.chunks.len();
    write(
        "slurm-array.sbatch",
        format!(
            "#!/bin/sh\n#SBATCH --job-name={name}\n#SBATCH --array=0-{last}\n#SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n#SBATCH --output={logs}/task-%a.log\n\
             # one task per chunk of {frames} samples: tasks/NNNN.sh; each relaxes on the CPUs Slurm gives it\n\
             export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
             exec sh {tasks}/\"$(printf %04d \"$SLURM_ARRAY_TASK_ID\")\".sh\n",
            last = n - 1,
            logs = jobs.join("logs").display(),
            frames = plan.chunk_frames,
            tasks = q(&jobs.join("tasks")),
        ),
    )?;
    write(
        "slurm-assemble.sbatch",
        format!(
            "#!/bin/sh\n#SBATCH --job-name={name}-assemble\n#SBATCH --ntasks=1\n#SBATCH --output={}/assemble.log\n\
             exec sh {}\n",
            jobs.join("logs").display(),
            q(&jobs.join("assemble.sh"))
        ),
    )?;
    write(
        "submit-slurm.sh",
        format!(
            "#!/bin/sh\n# Submit the array job ({n} tasks), then the assemble job once all of them succeeded.\n\
             set -e\narray=$(sbatch --parsable {})\narray=${{array%%;*}}\n\
             final=$(sbatch --parsable --dependency=afterok:\"$array\" {})\nfinal=${{final%%;*}}\n\
             echo \"$array $final\"\n",
            q(&jobs.join("slurm-array.sbatch")),
            q(&jobs.join("slurm-assemble.sbatch"))
        ),
    )?;
    let staged_plan = clips::stage_plan(&plan, &tmp.join("plan.json")).map_err(|e| e.to_string())?;
    staged_plan.commit().map_err(|e| e.to_string())?;
    patchrelax_usd::output::atomic::commit_together(vec![(staged_clips, r.force), (staged_jobs, r.force)], vec![])
        .map_err(crate::advice::message)?;
    // A top layer from the replaced plan names its clips, which are gone: assemble writes the new one.
    if job.output.is_file() {
        std::fs::remove_file(&job.output)
            .map_err(|e| format!("{}: cannot remove the previous plan's top layer: {e}", job.output.display()))?;
    }
    println!("planned {n} tasks of {} samples -> {}", plan.chunk_frames, jobs.display());
    match args.engine {
        Engine::Slurm => {
            println!("submit: sh {}", q(&jobs.join("submit-slurm.sh")));
            return Ok(());
        }
        Engine::Opencue => {
            println!("submit: python3 {} (needs opencue-pyoutline and a Cuebot)", q(&jobs.join("opencue-job.py")));
            return Ok(());
        }
        Engine::Local => {}
    }
    let workers = args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    run_local(&jobs, &plan, workers)?;
    assemble(&job.output)
}

/// The OpenCue job as a pyoutline script: layer `relax` runs frame K = task K (`range 0-N`, `chunk 1`, the command
/// `sh run-task.sh #IFRAME#`, the token Cuebot fills in at dispatch), layer `assemble` depends on all of it.
fn opencue_script(name: &str, tasks: usize, jobs: &Path) -> String {
    let py = |p: &Path| format!("{:?}", p.display().to_string());
    format!(
        r##"#!/usr/bin/env python3
"""OpenCue job for this patchrelax farm plan (pyoutline, from PyPI opencue-pyoutline + opencue-pycue).

    python3 opencue-job.py              # launch on the Cuebot of your OpenCue configuration
    python3 opencue-job.py --serialize  # print the job XML only (no server needed)

Show, shot and user come from $SHOW, $SHOT and $USER. Cue joins a layer's command words with spaces, so the job
folder's path must not contain spaces.
"""
import os
import sys
import tempfile

os.environ.setdefault("OUTLINE_OUTLINE_SESSION_DIR", tempfile.mkdtemp(prefix="patchrelax-outline-"))
import outline  # noqa: E402
import outline.cuerun  # noqa: E402
from outline.modules.shell import Shell  # noqa: E402

RUN_TASK = {run_task}
ASSEMBLE = {assemble}
TASKS = {tasks}

ol = outline.Outline({name:?}, show=os.environ.get("SHOW", "patchrelax"), shot=os.environ.get("SHOT", "shot"),
                     user=os.environ.get("USER", "patchrelax"))
relax = Shell("relax", command=["sh", RUN_TASK, "#IFRAME#"], range="0-%d" % (TASKS - 1), chunk=1)
ol.add_layer(relax)
assemble = Shell("assemble", command=["sh", ASSEMBLE], range="0-0", chunk=1)
assemble.depend_all(relax)
ol.add_layer(assemble)
launcher = outline.cuerun.OutlineLauncher(ol, nomail=True)
if "--serialize" in sys.argv[1:]:
    print(launcher.serialize(use_pycuerun=False))
else:
    for job in launcher.launch(use_pycuerun=False):
        print(job.name())
"##,
        run_task = py(&jobs.join("run-task.sh")),
        assemble = py(&jobs.join("assemble.sh")),
    )
}

/// Run the tasks of a job folder on this machine, `workers` at a time; the first failure names its chunk and log.
/// Each task gets the cores divided by the workers (a task's own --threads still wins).
fn run_local(jobs: &Path, plan: &ClipPlan, workers: usize) -> CliResult {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / workers.max(1)).max(1);
    let mut pending: Vec<usize> = (0..plan.chunks.len()).rev().collect();
    let mut running: Vec<(usize, Child)> = Vec::new();
    let mut failed: Option<String> = None;
    loop {
        while failed.is_none() && running.len() < workers.max(1) {
            let Some(k) = pending.pop() else { break };
            let log = jobs.join("logs").join(format!("task-{k}.log"));
            let out = std::fs::File::create(&log).map_err(|e| format!("{}: cannot create: {e}", log.display()))?;
            let err = out.try_clone().map_err(|e| format!("{}: {e}", log.display()))?;
            let mut command = Command::new("sh");
            command
                .arg(jobs.join("tasks").join(format!("{k:04}.sh")))
                .env("RAYON_NUM_THREADS", threads.to_string())
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err);
            // Tracked, so SIGINT/SIGTERM to this process stops the task too (it removes its temporaries).
            let child =
                crate::signals::spawn_tracked(&mut command).map_err(|e| format!("cannot start task {k}: {e}"))?;
            running.push((k, child));
        }
        if running.is_empty() {
            break;
        }
        let (k, mut child) = running.remove(0);
        let status = child.wait().map_err(|e| format!("task {k}: {e}"));
        crate::signals::untrack(&child);
        let status = status?;
        if !status.success() && failed.is_none() {
            let chunk = &plan.chunks[k];
            let log = jobs.join("logs").join(format!("task-{k}.log"));
            let last = std::fs::read_to_string(&log).unwrap_or_default().lines().last().unwrap_or_default().to_owned();
            failed = Some(format!(
                "task {k} (frames {}:{}) failed ({status}): {last} (log {}; rerun it with sh {})",
                chunk.first,
                chunk.last,
                log.display(),
                jobs.join("tasks").join(format!("{k:04}.sh")).display()
            ));
        }
    }
    failed.map_or(Ok(()), Err)
}

fn assemble(output: &Path) -> CliResult {
    let plan_path = job_folder(output).join("plan.json");
    let plan = clips::read_plan(&plan_path).map_err(|e| e.to_string())?;
    if absolute(&plan.output) != absolute(output) {
        return Err(format!(
            "{}: the plan is for {}, not {}",
            plan_path.display(),
            plan.output.display(),
            output.display()
        ));
    }
    clips::assemble_plan(&plan).map_err(crate::advice::message)?;
    println!("assembled {} clips -> {}", plan.chunks.len(), output.display());
    Ok(())
}
