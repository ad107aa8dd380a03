//! All-or-nothing file output: every file (output layer, preview, report) is written to a temporary file in its
//! destination folder and renamed over the destination only when everything succeeded, so a failed run leaves no
//! new or half-written file behind.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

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
        let staged = Staged { tmp: tmp.clone(), dest: dest.to_owned(), committed: false };
        let file = File::create(&tmp).map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        write(&mut out).map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
        let file = out.into_inner().map_err(|e| Error::output(dest, format!("cannot write: {}", e.error())))?;
        file.sync_data().map_err(|e| Error::output(dest, format!("cannot write: {e}")))?;
        Ok(staged)
    }

    /// Rename the temporary file to its destination.
    pub fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| Error::output(&self.dest, format!("cannot write: {e}")))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Commit several staged files; all were fully written before the first rename.
pub fn commit_all(staged: Vec<Staged>) -> Result<()> {
    staged.into_iter().try_for_each(Staged::commit)
}

/// Check that `dest` can be written: its folder exists and accepts a new file, and it is not a folder itself.
/// Run before any work so a bad destination fails fast.
pub fn check_destination(dest: &Path) -> Result<()> {
    if dest.is_dir() {
        return Err(Error::output(dest, "is a folder; give a file name"));
    }
    let tmp = temp_path(dest)?;
    match File::create(&tmp) {
        Ok(_) => {
            let _ = std::fs::remove_file(&tmp);
            Ok(())
        }
        Err(e) => Err(Error::output(dest, format!("cannot write into folder {}: {e}", folder(dest).display()))),
    }
}

/// The folder a file goes into (`.` for a bare name).
pub fn folder(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// A unique hidden sibling of `dest`, after checking the folder exists.
fn temp_path(dest: &Path) -> Result<PathBuf> {
    let dir = folder(dest);
    if !dir.is_dir() {
        return Err(Error::output(dest, format!("output folder {} does not exist", dir.display())));
    }
    let name = dest.file_name().ok_or_else(|| Error::output(dest, "has no file name"))?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{}.{}-{n}.tmp", name.to_string_lossy(), std::process::id())))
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
