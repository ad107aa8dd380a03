//! SIGINT and SIGTERM during a real run: the temporary file being written is removed and the exit status is
//! 128 + the signal (130, 143), so an interrupted run leaves nothing behind.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A large animated torus (`bench --keep`), so writing its relaxed layer takes long enough to be interrupted.
fn big_input(dir: &TempDir) -> std::path::PathBuf {
    let gen_dir = dir.sub("gen");
    let g = gen_dir.to_str().unwrap();
    ok(&["bench", "--vertices", "60000", "--frames", "12", "--iterations", "1", "--keep", g]);
    std::fs::remove_file(gen_dir.join("bench.relaxed.usda")).unwrap();
    gen_dir.join("bench.usdc")
}

/// The temporary files in `dir` and their sizes.
fn temporaries(dir: &Path) -> Vec<(String, u64)> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let e = e.ok()?;
            let name = e.file_name().to_string_lossy().into_owned();
            name.ends_with(".tmp").then(|| (name, e.metadata().map(|m| m.len()).unwrap_or(0)))
        })
        .collect()
}

/// Relax `input` into a fresh folder, send `signal` once the output's temporary file holds more than 1 MB, and
/// check the exit status and that the folder is empty afterwards.
fn interrupt_while_writing(dir: &TempDir, input: &Path, signal: i32, tag: &str) {
    let out_dir = dir.sub(tag);
    let out = out_dir.join("o.usda");
    let report = out_dir.join("r.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["relax", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--iterations", "1"])
        .args(["--report", report.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let seen = loop {
        if let Some(t) = temporaries(&out_dir).into_iter().find(|(_, len)| *len > 1 << 20) {
            break t;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("{tag}: the run ended ({status}) before its output was seen being written; make the input larger");
        }
        assert!(start.elapsed() < Duration::from_secs(120), "{tag}: no temporary output after 120 s");
        std::thread::sleep(Duration::from_millis(1));
    };
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(128 + signal), "{tag}: status {status}, stderr: {stderr}");
    assert!(stderr.contains("interrupted"), "{tag}: {stderr}");
    let left: Vec<_> = std::fs::read_dir(&out_dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "{tag}: {left:?} left behind (the signal came while {} held {} bytes)", seen.0, seen.1);
}

#[test]
fn sigint_and_sigterm_while_writing_leave_nothing() {
    let dir = TempDir::new("signals");
    let input = big_input(&dir);
    interrupt_while_writing(&dir, &input, libc::SIGINT, "int");
    interrupt_while_writing(&dir, &input, libc::SIGTERM, "term");
}

#[test]
fn sigterm_before_writing_exits_143() {
    let dir = TempDir::new("signals-early");
    let out_dir = dir.sub("out");
    let out = out_dir.join("o.usda");
    // A long relax of a generated scene: the signal comes while it computes (or generates).
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["bench", "--vertices", "40000", "--frames", "50", "--keep", out_dir.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "bench ended within 300 ms; make it larger");
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert!(temporaries(&out_dir).is_empty(), "temporary files left: {:?}", temporaries(&out_dir));
    assert!(!out.exists());
}

/// Run `relax input -o DIR/o.usda --preview DIR/p.usda --report DIR/r.json`, send SIGTERM as soon as the layer
/// appears (its rename is the first of the final three) and return (status code, stderr, which outputs exist).
fn interrupt_at_the_renames(input: &Path, out_dir: &Path) -> (Option<i32>, String, [bool; 3]) {
    let outs = [out_dir.join("o.usda"), out_dir.join("p.usda"), out_dir.join("r.json")];
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["relax", input.to_str().unwrap(), "-o", outs[0].to_str().unwrap(), "--iterations", "1"])
        .args(["--preview", outs[1].to_str().unwrap(), "--report", outs[2].to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !outs[0].exists() && child.try_wait().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(120), "no output after 120 s");
        std::hint::spin_loop();
    }
    // SAFETY: sending a signal to our own child process (it may have exited: then kill fails harmlessly).
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    (status.code(), stderr, outs.map(|p| p.exists()))
}

#[test]
fn sigterm_during_the_final_renames_gives_all_outputs_or_none_and_never_exit_0_with_a_signal() {
    let dir = TempDir::new("signals-renames");
    let input = big_input(&dir);
    for round in 0..4 {
        let out_dir = dir.sub(&format!("r{round}"));
        let (code, stderr, exist) = interrupt_at_the_renames(&input, &out_dir);
        assert!(temporaries(&out_dir).is_empty(), "round {round}: temporaries left: {:?}", temporaries(&out_dir));
        match code {
            // The signal came after the run had decided to exit: every output is there.
            Some(0) => assert_eq!(exist, [true; 3], "round {round}: exit 0 with a partial set; {stderr}"),
            Some(143) if exist == [true; 3] => {
                assert!(stderr.contains("had all been written"), "round {round}: all outputs written, but: {stderr}")
            }
            Some(143) => {
                assert_eq!(exist, [false; 3], "round {round}: a partial set of outputs; {stderr}");
                assert!(stderr.contains("no output written"), "round {round}: {stderr}");
            }
            other => panic!("round {round}: status {other:?}, stderr {stderr}"),
        }
    }
}

#[test]
fn a_later_run_removes_the_temporaries_a_killed_run_left() {
    let dir = TempDir::new("signals-stale");
    let input = big_input(&dir);
    let out_dir = dir.sub("out");
    let out = out_dir.join("o.usda");
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["relax", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--iterations", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !temporaries(&out_dir).iter().any(|(_, len)| *len > 1 << 20) {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before its output was seen being written");
        assert!(start.elapsed() < Duration::from_secs(120), "no temporary output after 120 s");
        std::thread::sleep(Duration::from_millis(1));
    }
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGKILL) }, 0);
    child.wait().unwrap();
    let stale = temporaries(&out_dir);
    assert_eq!(stale.len(), 1, "SIGKILL cannot be handled: its temporary stays ({stale:?})");
    // Not ours to remove: another name, and a live process's temporary (this test's own id).
    let foreign =
        [format!(".o.usda.{}-0.tmp", std::process::id()), ".o.usda.notours.tmp".into(), ".x.usda.1-0.tmp".into()];
    for f in &foreign {
        std::fs::write(out_dir.join(f), "x").unwrap();
    }
    let scene = write(&grid_scene(&[]), &dir, "small.usda");
    ok(&["relax", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let left: Vec<String> = temporaries(&out_dir).into_iter().map(|(n, _)| n).collect();
    assert!(!left.contains(&stale[0].0), "the killed run's temporary was not removed: {left:?}");
    for f in &foreign {
        assert!(left.contains(f), "{f} was removed: {left:?}");
    }
    assert!(out.is_file());
}

/// The ids of running processes whose command line mentions `needle`.
fn processes_mentioning(needle: &str) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| {
            let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
            String::from_utf8_lossy(&cmd).contains(needle).then_some(pid)
        })
        .collect()
}

#[test]
fn sigterm_to_a_local_farm_stops_its_task_processes() {
    let dir = TempDir::new("signals-farm");
    let input = big_input(&dir);
    let out_dir = dir.sub("farm");
    let top = out_dir.join("t.usda");
    let mut child = Command::new(env!("CARGO_BIN_EXE_patchrelax"))
        .args(["farm", "plan", input.to_str().unwrap(), "-o", top.to_str().unwrap(), "--chunk-frames", "1"])
        .args(["--engine", "local", "--workers", "1", "--iterations", "20"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let clips = out_dir.join("t.clips");
    let needle = clips.to_str().unwrap().to_owned();
    let start = Instant::now();
    while processes_mentioning(&needle).is_empty() {
        assert!(child.try_wait().unwrap().is_none(), "the farm ended before a task was seen running");
        assert!(start.elapsed() < Duration::from_secs(120), "no task after 120 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(143), "{stderr}");
    let running = processes_mentioning(&needle);
    assert!(running.is_empty(), "task processes still running after the farm ended: {running:?}; {stderr}");
    let before: Vec<_> = std::fs::read_dir(&clips).unwrap().map(|e| e.unwrap().file_name()).collect();
    std::thread::sleep(Duration::from_millis(500));
    let after: Vec<_> = std::fs::read_dir(&clips).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(before, after, "clips still being written");
    assert!(temporaries(&clips).is_empty(), "{:?}", temporaries(&clips));
}
