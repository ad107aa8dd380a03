//! All-or-nothing file output: every file (output layer, preview, report) is written to a temporary file in its
//! destination folder and renamed over the destination only when everything succeeded, so a failed run leaves no
//! new or half-written file behind.

use crate::error::{Advice, Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Temporary files that exist right now (being written, or written and waiting for their rename), so that a
/// signal handler can remove them: see [`remove_temporaries`].
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn forget(tmp: &Path) {
    live().retain(|p| p != tmp);
}

/// Remove every temporary file this process is writing and keep any new one from being created; for a
/// signal handler (SIGINT, SIGTERM) that then exits. Returns how many were removed. The lock is kept, so a
/// writer thread still running blocks before it can create, rename or register another file.
pub fn remove_temporaries() -> usize {
    let mut guard = live();
    let n = guard.iter().filter(|p| std::fs::remove_file(p).is_ok() || std::fs::remove_dir_all(p).is_ok()).count();
    guard.clear();
    std::mem::forget(guard);
    n
}

/// A written temporary file waiting to be renamed to its destination; removed when dropped uncommitted.
#[derive(Debug)]
pub struct Staged {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Staged {
    /// Write `dest` through a temporary sibling: `write` fills the file, which is then flushed and synced.
    pub fn write(dest: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<Staged> {
        let tmp = temp_path(dest)?;
        let file = {
            let mut live = live();
            let file = File::create(&tmp).map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
            live.push(tmp.clone());
            file
        };
        let staged = Staged { tmp, dest: dest.to_owned(), committed: false };
        let mut out = BufWriter::with_capacity(1 << 20, file);
        write(&mut out).map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
        let file = out.into_inner().map_err(|e| Error::output(dest, format!("cannot write: {}", e.error())))?;
        file.sync_data().map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
        Ok(staged)
    }

    /// Rename the temporary file to its destination.
    pub fn commit(mut self) -> Result<()> {
        self.rename(&mut live())
    }

    /// The rename, under the caller's hold of the temporary-file list.
    fn rename(&mut self, live: &mut Vec<PathBuf>) -> Result<()> {
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| Error::output(&self.dest, format!("cannot write: {e}")))?;
        live.retain(|p| *p != self.tmp);
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
            forget(&self.tmp);
        }
    }
}

/// A folder written as a whole (the value clips of a chunked output): filled under a hidden temporary sibling,
/// then renamed to its destination; an existing destination is replaced only when asked ([`StagedFolder::commit`]),
/// and even then atomically (the old folder is renamed away first and removed after the new one is in place).
/// Removed when dropped uncommitted, and by [`remove_temporaries`] on a signal.
#[derive(Debug)]
pub struct StagedFolder {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl StagedFolder {
    /// Create the hidden temporary folder next to `dest`.
    pub fn create(dest: &Path) -> Result<StagedFolder> {
        let tmp = temp_path(dest)?;
        {
            let mut live = live();
            std::fs::create_dir(&tmp).map_err(|e| Error::output(dest, format!("cannot create the folder: {e}")))?;
            live.push(tmp.clone());
        }
        Ok(StagedFolder { tmp, dest: dest.to_owned(), committed: false })
    }

    /// Where to write the folder's files now.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Rename the temporary folder to its destination, replacing an existing one when `replace` (checked before
    /// any work by the caller; refused here too).
    pub fn commit(mut self, replace: bool) -> Result<()> {
        let old = self.rename(replace, &mut live())?;
        if let Some(old) = old {
            let _ = std::fs::remove_dir_all(old);
        }
        Ok(())
    }

    /// The rename, under the caller's hold of the temporary-file list; returns the replaced folder's new name,
    /// to remove once the hold is released.
    fn rename(&mut self, replace: bool, live: &mut Vec<PathBuf>) -> Result<Option<PathBuf>> {
        let fail = |e: std::io::Error| Error::output(&self.dest, format!("cannot write: {e}"));
        let old = if self.dest.exists() {
            if !replace {
                return Err(Error::output(&self.dest, "exists (from another run)").advised(Advice::Replace));
            }
            let old = temp_path(&self.dest)?;
            std::fs::rename(&self.dest, &old).map_err(fail)?;
            Some(old)
        } else {
            None
        };
        std::fs::rename(&self.tmp, &self.dest).map_err(fail)?;
        live.retain(|p| *p != self.tmp);
        self.committed = true;
        Ok(old)
    }
}

impl Drop for StagedFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
            forget(&self.tmp);
        }
    }
}

/// Whether a run's outputs were put in place ([`commit_all`], [`commit_outputs`]), for the signal handler's message.
static WRITTEN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether this process has put its outputs in place (a signal after that is too late to undo them).
pub fn outputs_written() -> bool {
    WRITTEN.load(Ordering::SeqCst)
}

/// Commit several staged files, the run's outputs; all were fully written before the first rename.
pub fn commit_all(staged: Vec<Staged>) -> Result<()> {
    commit_outputs(Vec::new(), staged)
}

/// Commit a run's outputs: staged folders (each replacing an existing one when its flag says so), then staged
/// files. The renames happen under one hold of the temporary-file list, so a signal (whose handler takes the list
/// to remove what is left) comes before all of them or after all of them: never a partial set.
pub fn commit_outputs(folders: Vec<(StagedFolder, bool)>, staged: Vec<Staged>) -> Result<()> {
    commit_locked(folders, staged, true)
}

/// [`commit_outputs`] for files that are not yet the run's outputs (a farm plan's job and clip folders).
pub fn commit_together(folders: Vec<(StagedFolder, bool)>, staged: Vec<Staged>) -> Result<()> {
    commit_locked(folders, staged, false)
}

fn commit_locked(folders: Vec<(StagedFolder, bool)>, staged: Vec<Staged>, outputs: bool) -> Result<()> {
    let mut replaced = Vec::new();
    let result = (|| -> Result<()> {
        let mut live = live();
        for (mut folder, replace) in folders {
            replaced.extend(folder.rename(replace, &mut live)?);
        }
        for mut s in staged {
            s.rename(&mut live)?;
        }
        if outputs {
            WRITTEN.store(true, Ordering::SeqCst);
        }
        Ok(())
    })();
    for old in replaced {
        let _ = std::fs::remove_dir_all(old);
    }
    result
}

/// Wait for a signal being handled to finish (its handler keeps the temporary-file list and exits the process),
/// so a process that received SIGINT or SIGTERM never exits 0; call before exiting.
pub fn settle() {
    drop(live());
}

/// Check that `dest` can be written: its folder exists and accepts a new file, and it is not a folder itself.
/// Run before any work so a bad destination fails fast.
pub fn check_destination(dest: &Path) -> Result<()> {
    if dest.is_dir() {
        return Err(Error::output(dest, "is a folder; give a file name"));
    }
    let tmp = temp_path(dest)?;
    // Under the lock, so a signal's cleanup cannot miss the probe file.
    let created = {
        let _live = live();
        let created = File::create(&tmp);
        if created.is_ok() {
            let _ = std::fs::remove_file(&tmp);
        }
        created
    };
    created
        .map(drop)
        .map_err(|e| Error::output(dest, format!("cannot write into folder {}: {e}", folder(dest).display())))
}

/// The folder a file goes into (`.` for a bare name).
pub fn folder(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// Longest prefix of the destination's name kept in its temporary name (which adds at most 37 bytes).
const TEMP_STEM: usize = 200;

/// A unique hidden sibling of `dest`, after checking the folder exists.
fn temp_path(dest: &Path) -> Result<PathBuf> {
    let dir = folder(dest);
    if !dir.is_dir() {
        return Err(Error::output(dest, format!("output folder {} does not exist", dir.display())));
    }
    let name = dest.file_name().ok_or_else(|| Error::output(dest, "has no file name"))?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    // A legal name of up to 255 bytes must not make an illegal temporary name: keep at most TEMP_STEM bytes.
    let name = name.to_string_lossy();
    let mut cut = name.len().min(TEMP_STEM);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    remove_stale(&dir, &name[..cut]);
    Ok(dir.join(format!(".{}.{}-{n}.tmp", &name[..cut], std::process::id())))
}

/// Remove the temporaries a killed run (SIGKILL, a crash: nothing could clean up) left for the same destination
/// in `dir`: only entries named exactly as [`temp_path`] names them for `stem` (`.STEM.PID-N.tmp`) whose process
/// no longer exists. Another run writing there now is alive, so its files stay.
fn remove_stale(dir: &Path, stem: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let prefix = format!(".{stem}.");
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&prefix)).and_then(|r| r.strip_suffix(".tmp"))
        else {
            continue;
        };
        let Some((pid, n)) = rest.split_once('-') else { continue };
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if !digits(n) || pid == std::process::id() || process_exists(pid) {
            continue;
        }
        let path = entry.path();
        let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
    }
}

/// Whether a process with this id exists (on Linux, `/proc/PID`).
fn process_exists(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// `dest` as an absolute path with its folder resolved through symlinks (the file itself need not exist), for
/// comparing destinations with inputs.
pub fn absolute(dest: &Path) -> PathBuf {
    let dir = folder(dest);
    let dir = dir.canonicalize().unwrap_or(dir);
    match dest.file_name() {
        Some(name) => {
            let joined = dir.join(name);
            joined.canonicalize().unwrap_or(joined)
        }
        None => dir,
    }
}

/// The files one command writes, checked together before any work, so that no command can destroy what it
/// reads: each destination must have the extension of what is written into it, must not be one of the inputs
/// (compared as absolute paths with `..` and symlinks resolved, and by file identity, which also catches hard
/// links), must not be another destination of the same run, and its folder must accept a new file. Layers the
/// input stage composes (sublayers, references, payloads) are checked with [`Destinations::check_layers`] once the
/// stage is open.
#[derive(Debug, Default)]
pub struct Destinations {
    inputs: Vec<(PathBuf, Option<FileId>)>,
    dests: Vec<(PathBuf, &'static str)>,
}

/// Device and inode of an existing file.
type FileId = (u64, u64);

fn file_id(path: &Path) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

impl Destinations {
    /// Destinations of a command reading `inputs`.
    pub fn new(inputs: &[&Path]) -> Self {
        let inputs = inputs.iter().map(|p| (absolute(p), file_id(p))).collect();
        Destinations { inputs, dests: Vec::new() }
    }

    /// Check one destination (`what` names it in messages: "output", "preview", "report", …) against the inputs,
    /// the destinations added before and `extensions` (lowercase, without the dot; empty: any). Returns its
    /// absolute path.
    pub fn add(&mut self, path: &Path, what: &'static str, extensions: &[&str]) -> Result<PathBuf> {
        check_extension(path, what, extensions)?;
        let abs = absolute(path);
        let id = file_id(path);
        if self.inputs.iter().any(|(p, i)| *p == abs || (id.is_some() && *i == id)) {
            return Err(Error::output(
                path,
                format!("the {what} path is an input file; choose a new file (inputs are never modified)"),
            ));
        }
        if let Some((_, other)) = self.dests.iter().find(|(p, _)| *p == abs) {
            return Err(Error::output(path, format!("the {what} path is also the {other} path")));
        }
        check_destination(path)?;
        self.dests.push((abs.clone(), what));
        Ok(abs)
    }

    /// Refuse every destination that is one of `layers` (the files an opened stage composes).
    pub fn check_layers(&self, layers: &[PathBuf]) -> Result<()> {
        let layers: Vec<(PathBuf, Option<FileId>)> =
            layers.iter().map(|p| (p.canonicalize().unwrap_or_else(|_| p.clone()), file_id(p))).collect();
        for (dest, what) in &self.dests {
            let id = file_id(dest);
            if layers.iter().any(|(p, i)| p == dest || (id.is_some() && *i == id)) {
                return Err(Error::output(
                    dest,
                    format!(
                        "the {what} path is a layer of the input stage; choose a new file (inputs are never modified)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The checked destinations (absolute paths) with their roles.
    pub fn paths(&self) -> &[(PathBuf, &'static str)] {
        &self.dests
    }
}

/// Refuse a destination whose extension is not one of `extensions` (case-insensitive; empty: any).
pub fn check_extension(path: &Path, what: &str, extensions: &[&str]) -> Result<()> {
    if extensions.is_empty() {
        return Ok(());
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or_default().to_ascii_lowercase();
    if extensions.contains(&ext.as_str()) {
        return Ok(());
    }
    let wanted: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
    let found = if ext.is_empty() { "no extension".to_owned() } else { format!("extension .{ext}") };
    Err(Error::output(path, format!("the {what} is written as {}, but the path has {found}", wanted.join(" or "))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_stage_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("patchrelax-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let dest = dir.join("a.txt");
        let staged = Staged::write(&dest, |w| w.write_all(b"x")).unwrap();
        drop(staged);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        Staged::write(&dest, |w| w.write_all(b"y")).unwrap().commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"y");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
