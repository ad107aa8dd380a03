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
