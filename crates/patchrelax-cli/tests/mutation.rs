//! Crafted and corrupt input files: a deterministic, seeded mutation campaign over small `.usda`, `.usdc` and
//! `.usdz` files this test generates (byte flips, truncations, count and length fields set to huge values,
//! numbers in the text replaced by huge or odd ones). For every mutant, `patchrelax info` and `patchrelax relax`
//! must exit with 0, 1 or 2 — never a signal (abort, segfault) and never a panic's 101 — print one line when they
//! fail, and leave no output or temporary file behind when they fail. The number of mutants is
//! `PATCHRELAX_MUTANTS` (default 2400); the crashing mutants found while building the guard are kept in
//! `tests/corpus/` and replayed by `corpus_files_are_refused_cleanly`.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// xorshift64*: a tiny deterministic generator (the campaign must be the same on every machine).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a length or count field is set to.
const HUGE: [u64; 8] = [1_000_000_000, 1 << 62, 1 << 60, 1 << 48, 1 << 40, u64::MAX, (1 << 32) + 15, 1 << 31];

/// A stored (uncompressed) zip archive with one entry, as USDZ requires.
fn zip_stored(name: &str, data: &[u8]) -> Vec<u8> {
    let crc = {
        let mut c = !0u32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
            }
        }
        !c
    };
    // The entry's data must start on a 64-byte boundary (USDZ); pad with an extra field.
    let header = 30 + name.len();
    let pad = (64 - (header + 4) % 64) % 64;
    let mut z = Vec::new();
    let (n, len) = (name.len() as u16, data.len() as u32);
    z.extend(b"PK\x03\x04");
    z.extend([10, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    z.extend(crc.to_le_bytes());
    z.extend(len.to_le_bytes());
    z.extend(len.to_le_bytes());
    z.extend(n.to_le_bytes());
    z.extend(((pad + 4) as u16).to_le_bytes());
    z.extend(name.as_bytes());
    z.extend([0x34, 0x12]);
    z.extend((pad as u16).to_le_bytes());
    z.extend(std::iter::repeat_n(0u8, pad));
    z.extend(data);
    let cd = z.len() as u32;
    z.extend(b"PK\x01\x02");
    z.extend([20, 0, 10, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    z.extend(crc.to_le_bytes());
    z.extend(len.to_le_bytes());
    z.extend(len.to_le_bytes());
    z.extend(n.to_le_bytes());
    z.extend([0u8; 12]);
    z.extend(0u32.to_le_bytes());
    z.extend(name.as_bytes());
    let cd_len = z.len() as u32 - cd;
    z.extend(b"PK\x05\x06");
    z.extend([0, 0, 0, 0, 1, 0, 1, 0]);
    z.extend(cd_len.to_le_bytes());
    z.extend(cd.to_le_bytes());
    z.extend([0, 0]);
    z
}

/// The seed files: the grid scene as text and crate, and the crate packed into a usdz.
fn seeds(dir: &TempDir) -> Vec<(&'static str, Vec<u8>)> {
    let scene = grid_scene(&[("iterations", patchrelax_usd::openusd::sdf::Value::Int(3))]);
    let usda = std::fs::read(write(&scene, dir, "seed.usda")).unwrap();
    let usdc = std::fs::read(write(&scene, dir, "seed.usdc")).unwrap();
    let usdz = zip_stored("seed.usdc", &usdc);
    vec![("usda", usda), ("usdc", usdc), ("usdz", usdz)]
}

/// Offsets of little-endian u64 (and, in old crate versions, u32) fields holding small counts, the likely length
/// fields of a crate file.
fn count_fields(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..b.len().saturating_sub(8) {
        let v = u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        if (1..=4096).contains(&v) {
            out.push((i, 8));
        }
    }
    out
}

/// Numbers in a text layer (start, end).
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].is_ascii_digit() {
            let s = i;
            while i < text.len() && (text[i].is_ascii_digit() || text[i] == b'.') {
                i += 1;
            }
            out.push((s, i));
        }
        i += 1;
    }
    out
}

/// Mutant number `k` of `seed` (deterministic in `k`).
fn mutate(kind: &str, seed: &[u8], k: u64, crate_seed: &[u8]) -> Vec<u8> {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ (k.wrapping_mul(0xD1B5_4A32_D192_ED03)) | 1);
    let mut b = seed.to_vec();
    if kind == "usdz" && rng.below(4) != 0 {
        // Mutate the packed crate file and repack it (valid CRC); else the archive bytes themselves.
        return zip_stored("seed.usdc", &mutate("usdc", crate_seed, k ^ 0xABCD, crate_seed));
    }
    match rng.below(if kind == "usda" { 4 } else { 3 }) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8) as u8 | rng.next() as u8;
            }
        }
        1 => {
            let n = rng.below(b.len());
            b.truncate(n);
        }
        2 if kind == "usda" => {
            let ns = numbers(&b);
            let (s, e) = ns[rng.below(ns.len())];
            let with: &[u8] =
                [&b"99999999999999999999"[..], b"1e308", b"-1e308", b"nan", b"inf", b"4294967311", b"-2147483649"]
                    [rng.below(7)];
            b.splice(s..e, with.iter().copied());
        }
        2 => {
            let fields = count_fields(&b);
            for _ in 0..1 + rng.below(2) {
                let (i, w) = fields[rng.below(fields.len())];
                let v = HUGE[rng.below(HUGE.len())];
                b[i..i + w].copy_from_slice(&v.to_le_bytes()[..w]);
            }
        }
        _ => {
            // Delete or duplicate a span of text.
            let i = rng.below(b.len());
            let n = 1 + rng.below(40).min(b.len() - i);
            if rng.below(2) == 0 {
                b.drain(i..(i + n).min(b.len()));
            } else {
                let span: Vec<u8> = b[i..(i + n).min(b.len())].to_vec();
                b.splice(i..i, span);
            }
        }
    }
    b
}

/// What went wrong with one run, if anything.
fn judge(args: &[&str], out_dir: &Path, produced: Option<&Path>) -> Option<String> {
    // PATCHRELAX_MUTATE_BIN runs the campaign against another build (e.g. one without the guard).
    let bin = std::env::var_os("PATCHRELAX_MUTATE_BIN").unwrap_or_else(|| env!("CARGO_BIN_EXE_patchrelax").into());
    let mut child = Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run patchrelax");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            let _ = child.wait();
            return Some("hung for 30 s".into());
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    let Some(code) = status.code() else {
        use std::os::unix::process::ExitStatusExt;
        return Some(format!("killed by signal {:?}: {}", status.signal(), stderr.lines().next().unwrap_or("")));
    };
    if !(0..=2).contains(&code) {
        return Some(format!("exit {code}: {}", stderr.trim().replace('\n', " | ")));
    }
    let left: Vec<String> = std::fs::read_dir(out_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| code != 0 || Some(p.as_path()) != produced)
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    if !left.is_empty() {
        return Some(format!("exit {code} left {left:?}"));
    }
    if code != 0 && stderr.lines().filter(|l| !l.trim().is_empty()).count() != 1 {
        return Some(format!("exit {code} without a one-line reason: {stderr:?}"));
    }
    None
}

/// Run `info` and `relax` on one file; returns the problems found.
fn exercise(file: &Path, out_dir: &Path) -> Vec<String> {
    let out = out_dir.join("o.usda");
    let mut problems = Vec::new();
    let f = file.to_str().unwrap();
    for args in [vec!["info", f], vec!["relax", f, "-o", out.to_str().unwrap(), "--iterations", "2"]] {
        if let Some(p) = judge(&args, out_dir, Some(&out)) {
            problems.push(format!("{}: {p}", args[0]));
        }
        let _ = std::fs::remove_file(&out);
    }
    problems
}

#[test]
fn mutated_files_never_crash_and_leave_nothing() {
    let dir = TempDir::new("mutation");
    let seeds = seeds(&dir);
    let total: u64 = std::env::var("PATCHRELAX_MUTANTS").ok().and_then(|s| s.parse().ok()).unwrap_or(2400);
    let keep = std::env::var_os("PATCHRELAX_KEEP_CRASHES").map(PathBuf::from);
    let workers = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 4);
    // The unmutated seeds must relax: a guard refusing everything would pass the campaign.
    for (kind, bytes) in &seeds {
        let (file, out) = (dir.path(&format!("clean.{kind}")), dir.path(&format!("clean-{kind}.usda")));
        std::fs::write(&file, bytes).unwrap();
        ok(&["info", file.to_str().unwrap()]);
        ok(&["relax", file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(samples(&out, "/Root/grid", "points").len(), 3, "{kind} seed: three relaxed samples");
    }
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let start = Instant::now();
    std::thread::scope(|s| {
        for w in 0..workers {
            let (dir, seeds, failures, keep) = (&dir, &seeds, &failures, &keep);
            s.spawn(move || {
                let work = dir.sub(&format!("w{w}"));
                let out_dir = dir.sub(&format!("out{w}"));
                for k in (w as u64..total).step_by(workers) {
                    let (kind, seed) = &seeds[(k % seeds.len() as u64) as usize];
                    let bytes = mutate(kind, seed, k, &seeds[1].1);
                    let file = work.join(format!("m{k}.{kind}"));
                    std::fs::write(&file, &bytes).unwrap();
                    let problems = exercise(&file, &out_dir);
                    if !problems.is_empty() {
                        if let Some(keep) = keep {
                            std::fs::create_dir_all(keep).unwrap();
                            std::fs::copy(&file, keep.join(format!("m{k}.{kind}"))).unwrap();
                        }
                        failures.lock().unwrap().push(format!("mutant {k} ({kind}): {}", problems.join("; ")));
                    }
                    let _ = std::fs::remove_file(&file);
                    for e in std::fs::read_dir(&out_dir).unwrap() {
                        let _ = std::fs::remove_file(e.unwrap().path());
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    eprintln!(
        "mutation campaign: {total} mutants x 2 commands in {:.1} s on {workers} workers, {} failing",
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    assert!(failures.is_empty(), "{} of {total} mutants misbehave:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn corpus_files_are_refused_cleanly() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&corpus).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e != "md"));
    files.sort();
    assert!(!files.is_empty(), "no corpus files in {}", corpus.display());
    let dir = TempDir::new("corpus");
    let out_dir = dir.sub("out");
    let mut problems = Vec::new();
    for f in &files {
        for p in exercise(f, &out_dir) {
            problems.push(format!("{}: {p}", f.file_name().unwrap().to_string_lossy()));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
