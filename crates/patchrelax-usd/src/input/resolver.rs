//! The asset resolver every stage is opened with: openusd's default file-system resolver, with every asset it
//! opens checked before openusd decodes it ([`check_asset`]): crate files (also inside a `.usdz`) by
//! [`crate::usdc::guard`], text layers by [`crate::usda::nesting`]; non-regular files refused; large crate files
//! read hollow ([`GuardedResolver::hollowing`]).

use crate::input::samples::Hollowed;
use crate::panics::caught;
use crate::usdc::guard::{MIN_HOLLOW, check_usdc, check_usdc_file, read_hollow};
use crate::usdc::types::MAGIC;
use openusd::ar::{self, Asset, Resolver};
use std::io::{self, Cursor, Read};
use std::os::unix::fs::FileExt;

/// First bytes of a zip archive (`.usdz`).
const ZIP_MAGIC: &[u8] = b"PK\x03\x04";

/// The default file system resolver, checking every asset it opens with [`check_asset`]. Non-regular files
/// (FIFOs, devices, sockets) are refused: reading one can block forever. With [`GuardedResolver::hollowing`], a
/// crate file on disk of at least the given size is checked with positioned reads ([`check_usdc_file`]) and read
/// hollow ([`read_hollow`]: without its `points` samples), recorded in the given [`Hollowed`] list.
#[derive(Default)]
pub struct GuardedResolver(ar::DefaultResolver, Option<(u64, Hollowed)>);

impl GuardedResolver {
    /// A resolver that reads crate files of at least `above` bytes hollow, recording them in `hollowed`.
    pub fn hollowing(above: u64, hollowed: Hollowed) -> Self {
        GuardedResolver(ar::DefaultResolver::default(), Some((above, hollowed)))
    }

    /// A crate file on disk of at least the hollowing size, checked and read hollow; `None` for any other asset.
    fn open_hollow(&self, name: &str, len: u64) -> io::Result<Option<Vec<u8>>> {
        let Some((above, hollowed)) = &self.1 else { return Ok(None) };
        if len < *above {
            return Ok(None);
        }
        let file = std::fs::File::open(name)?;
        let mut head = [0u8; 8];
        if file.read_exact_at(&mut head, 0).is_err() || head != MAGIC {
            return Ok(None);
        }
        let holes = check_usdc_file(&file, len, MIN_HOLLOW.min(*above))
            .map_err(|reason| io::Error::new(io::ErrorKind::InvalidData, format!("{name}: {reason}")))?;
        let bytes = read_hollow(&file, len, &holes.ranges)?;
        if !holes.specs.is_empty() {
            hollowed.record(std::path::Path::new(name), holes.specs);
        }
        Ok(Some(bytes))
    }
}

impl Resolver for GuardedResolver {
    fn create_identifier(&self, asset_path: &str, anchor: Option<&ar::ResolvedPath>) -> String {
        self.0.create_identifier(asset_path, anchor)
    }
    fn resolve(&self, asset_path: &str) -> Option<ar::ResolvedPath> {
        self.0.resolve(asset_path)
    }
    fn resolve_for_new_asset(&self, asset_path: &str) -> Option<ar::ResolvedPath> {
        self.0.resolve_for_new_asset(asset_path)
    }
    fn open_asset(&self, resolved: &ar::ResolvedPath) -> io::Result<Box<dyn Asset>> {
        let name = resolved.to_string();
        if !ar::is_package_relative_path(&name) {
            let meta = std::fs::metadata(&name)?;
            if !meta.is_file() {
                return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("{name}: {}", not_regular(&meta))));
            }
            if let Some(bytes) = self.open_hollow(&name, meta.len())? {
                return Ok(Box::new(Checked(Cursor::new(bytes))));
            }
        }
        let bytes = self.0.open_asset(resolved)?.read_all()?;
        check_asset(&bytes)
            .map_err(|reason| io::Error::new(io::ErrorKind::InvalidData, format!("{name}: {reason}")))?;
        Ok(Box::new(Checked(Cursor::new(bytes))))
    }
    fn get_extension<'a>(&self, asset_path: &'a str) -> &'a str {
        self.0.get_extension(asset_path)
    }
    fn get_asset_info(&self, asset_path: &str, resolved: &ar::ResolvedPath) -> ar::AssetInfo {
        self.0.get_asset_info(asset_path, resolved)
    }
    fn get_modification_timestamp(
        &self,
        asset_path: &str,
        resolved: &ar::ResolvedPath,
    ) -> Option<std::time::SystemTime> {
        self.0.get_modification_timestamp(asset_path, resolved)
    }
    fn identity(&self) -> String {
        self.0.identity()
    }
}

/// A checked asset's bytes. `read_all` hands the buffer over instead of copying it (openusd reads whole layers),
/// so the check costs no second copy of the file in memory.
struct Checked(Cursor<Vec<u8>>);

impl Read for Checked {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl io::Seek for Checked {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        self.0.seek(pos)
    }
}

impl Asset for Checked {
    fn size(&self) -> io::Result<u64> {
        Ok(self.0.get_ref().len() as u64)
    }
    fn read_all(&mut self) -> io::Result<Vec<u8>> {
        if self.0.position() == 0 {
            return Ok(std::mem::take(self.0.get_mut()));
        }
        let mut rest = Vec::new();
        self.0.read_to_end(&mut rest)?;
        Ok(rest)
    }
}

/// Why a path that exists is not a regular file, for messages.
pub fn not_regular(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "is a folder, not a USD layer"
    } else if t.is_fifo() {
        "is a FIFO (named pipe), not a regular file; reading it could block forever"
    } else if t.is_socket() {
        "is a socket, not a regular file"
    } else {
        "is a device, not a regular file"
    }
}

/// Check one asset's bytes: a crate file, or each crate file inside a zip archive. Other content passes.
pub fn check_asset(bytes: &[u8]) -> Result<(), String> {
    if bytes.starts_with(MAGIC) {
        return check_usdc(bytes);
    }
    if bytes.starts_with(ZIP_MAGIC) {
        return caught(|| check_zip(bytes)).unwrap_or_else(|e| Err(format!("the zip reader failed ({e})")));
    }
    crate::usda::nesting::check_text(bytes)
}

fn check_zip(bytes: &[u8]) -> Result<(), String> {
    // An archive the zip reader cannot open is left to openusd to report.
    let Ok(mut archive) = zip::ZipArchive::new(Cursor::new(bytes)) else { return Ok(()) };
    for i in 0..archive.len() {
        // Only the central directory is read here: a compressed entry is refused before anything is inflated
        // (a 2 MB package can deflate to gigabytes; USDZ stores every entry uncompressed, by its spec).
        let Ok(entry) = archive.by_index_raw(i) else { continue };
        if entry.compression() != zip::CompressionMethod::Stored {
            return Err(format!(
                "[{}]: is compressed ({}); a USDZ package stores its files uncompressed (repackage it with usdzip)",
                entry.name(),
                entry.compression()
            ));
        }
        drop(entry);
        let Ok(entry) = archive.by_index(i) else { continue };
        let name = entry.name().to_owned();
        let mut head = Vec::new();
        // Only the entries that are layers (crate files, text layers) are read whole.
        let mut entry = entry;
        if entry.by_ref().take(MAGIC.len() as u64).read_to_end(&mut head).is_err() {
            continue;
        }
        let text = !head.starts_with(MAGIC) && (name.ends_with(".usda") || name.ends_with(".usd"));
        if head != MAGIC && !text {
            continue;
        }
        let mut data = head;
        if entry.read_to_end(&mut data).is_err() {
            continue;
        }
        let checked = if text { crate::usda::nesting::check_text(&data) } else { check_usdc(&data) };
        checked.map_err(|e| format!("[{name}]: {e}"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::test_stage::TestDir;

    #[test]
    fn a_sublayer_that_is_a_folder_is_refused_by_the_resolver_naming_it() {
        let dir = TestDir::new("resolver-folder");
        std::fs::create_dir(dir.path("sub.usda")).unwrap();
        let root = dir.usda("root.usda", "(\n subLayers = [@./sub.usda@]\n)");
        // openusd reports a sublayer it cannot open as a composition error of the stage.
        let msg = match crate::input::read::open(&root) {
            Err(e) => e.to_string(),
            Ok(input) => input.check_composition().err().map(|e| e.to_string()).unwrap_or_default(),
        };
        assert!(msg.contains("sub.usda") && msg.contains("is a folder, not a USD layer"), "{msg}");
    }

    #[test]
    fn assets_are_checked_by_their_format_and_other_bytes_pass() {
        let deep = format!("#usda 1.0\ndef \"a\" {}\n", "{ ".repeat(300));
        let msg = check_asset(deep.as_bytes()).unwrap_err();
        assert!(msg.contains("line 2"), "names the line: {msg}");
        assert!(check_asset(b"#usda 1.0\ndef \"a\" {}\n").is_ok());
        let truncated = [MAGIC, &[0u8; 8]].concat();
        assert!(check_asset(&truncated).is_ok(), "a truncated header is left to the reader to refuse");
        assert!(check_asset(b"not a layer").is_ok(), "openusd reports what it cannot parse");
    }
}
