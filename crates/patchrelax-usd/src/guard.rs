//! Containment of crafted or corrupt input files.
//!
//! openusd 0.6.0's crate (`.usdc`) reader trusts the sizes a file claims: it allocates an array of the claimed
//! length before reading it, so a length field patched to 2⁶² panics ("capacity overflow") and one patched to
//! 2⁶⁰ aborts the process on the allocation, which nothing can catch. So every layer the stage opens goes through
//! [`GuardedResolver`], which checks a crate file (also inside a `.usdz`) before openusd decodes it: every count
//! and size the reader will allocate from — the table of contents, the structural sections, every value the
//! fields section refers to, recursively through time samples, dictionaries and list ops — must fit in the bytes
//! the file actually holds (LZ4 blocks: in the bytes they actually decompress to), and values may not nest deeper
//! than [`MAX_DEPTH`] (the reader recurses once per level). A file that fails is refused with a one-line reason
//! naming the byte offset. Panics the reader may still raise on inconsistent data (an index out of range) are
//! caught by [`contain`] and reported the same way. Text layers (also `.usda` entries of a `.usdz`) are checked
//! for how deep they nest ([`crate::nesting`]): openusd's text parser recurses once per level, too.
//!
//! A large crate file on disk ([`GuardedResolver::hollowing`]) is checked the same way with positioned reads
//! ([`check_crate_file`]: the structure and every value's header, never the whole file) and read **hollow**
//! ([`read_hollow`]): without the payloads of its `points` samples, which [`crate::samples`] reads one at a time.

use crate::crate_bytes::Source;
use crate::samples::Hollowed;
use openusd::ar::{self, Asset, Resolver};
use std::collections::HashSet;
use std::io::{self, Cursor, Read};
use std::os::unix::fs::FileExt;
use std::panic::{self, AssertUnwindSafe};
use std::sync::Mutex;

/// First bytes of a crate file.
const MAGIC: &[u8] = b"PXR-USDC";
/// First bytes of a zip archive (`.usdz`).
const ZIP_MAGIC: &[u8] = b"PK\x03\x04";
/// Deepest nesting of values (time samples, dictionaries) accepted.
pub const MAX_DEPTH: usize = 32;

/// The default file system resolver, checking every asset it opens with [`check_asset`]. Non-regular files
/// (FIFOs, devices, sockets) are refused: reading one can block forever. With [`GuardedResolver::hollowing`], a
/// crate file on disk of at least the given size is checked with positioned reads ([`check_crate_file`]) and read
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
        let holes = check_crate_file(&file, len, MIN_HOLLOW.min(*above))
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
        return check_crate(bytes);
    }
    if bytes.starts_with(ZIP_MAGIC) {
        return caught(|| check_zip(bytes)).unwrap_or_else(|e| Err(format!("the zip reader failed ({e})")));
    }
    crate::nesting::check_text(bytes)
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
        let checked = if text { crate::nesting::check_text(&data) } else { check_crate(&data) };
        checked.map_err(|e| format!("[{name}]: {e}"))?;
    }
    Ok(())
}

/// Prims may nest at most [`crate::nesting::MAX_TEXT_DEPTH`] levels deep, as in text layers: openusd 0.6.0's
/// stage traversal checks each prim's ancestors for every ancestor, a cost that grows with the cube of the depth
/// (`info` on a 50 KB crate file of 2,000 nested prims took 84 s).
fn prim_depth(paths: &[openusd::sdf::Path]) -> R<()> {
    let max = crate::nesting::MAX_TEXT_DEPTH;
    let prim = |p: &openusd::sdf::Path| p.as_str().split('.').next().unwrap_or_default().matches('/').count();
    let Some(deepest) = paths.iter().max_by_key(|p| prim(p)) else { return Ok(()) };
    let depth = prim(deepest);
    if depth <= max {
        return Ok(());
    }
    let head: Vec<&str> = deepest.as_str().split('/').skip(1).take(3).collect();
    Err(format!("prims nest {depth} levels deep (at /{}/…; at most {max} are read, as in text layers)", head.join("/")))
}

/// Check a crate file: every size it claims fits in the bytes it holds (see the module documentation).
pub fn check_crate(bytes: &[u8]) -> Result<(), String> {
    let mut c = Crate::new(Source::Bytes(bytes));
    c.walk(|| openusd::usdc::CrateFile::open(Cursor::new(bytes))).map(drop)
}

/// [`check_crate`] for a crate file on disk, read with positioned reads (its structural sections and the headers
/// of its values, never the whole file), also finding what a hollow read of it may leave out: the samples of
/// attributes whose samples total at least `min_hollow` bytes.
pub fn check_crate_file(file: &std::fs::File, len: u64, min_hollow: u64) -> Result<Holes, String> {
    let mut c = Crate::new(Source::File(file, len));
    let Some((opened, hollowable)) = c.walk(|| openusd::usdc::CrateFile::open(io::BufReader::new(file)))? else {
        return Ok(Holes::default());
    };
    drop(opened);
    let mut holes = Holes::default();
    for (rep, specs) in hollowable {
        if let Some(ranges) = c.sample_payloads(rep)?
            && ranges.iter().map(|(a, b)| b - a).sum::<u64>() >= min_hollow
        {
            holes.ranges.extend(ranges);
            holes.specs.extend(specs);
        }
    }
    holes.ranges.sort_unstable();
    holes.ranges.dedup();
    Ok(holes)
}

/// What a hollow read of a crate file leaves out: the byte ranges (payloads of `points` time samples, count
/// header included, so they read as empty arrays) and the attribute specs whose `timeSamples` they belong to.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Holes {
    /// Sorted, disjoint `start..end` byte ranges.
    pub ranges: Vec<(u64, u64)>,
    /// Attribute spec paths (layer namespace) whose samples are left out.
    pub specs: Vec<String>,
}

/// The smallest total payload of an attribute's samples worth leaving out of a hollow read (or the layer size
/// from which layers are read hollow, when smaller: 0 leaves out every `points` sample, for tests).
pub const MIN_HOLLOW: u64 = 64 << 10;

/// Value types of 3-vector arrays (`Vec3d`, `Vec3f`, `Vec3h`): the `points` samples a hollow read leaves out.
const VEC3_ARRAYS: [u64; 3] = [23, 24, 25];

/// Read a crate file whole except `holes` (sorted, disjoint): the buffer is allocated zeroed (untouched pages
/// are not resident) and every other byte is read into it.
pub fn read_hollow(file: &std::fs::File, len: u64, holes: &[(u64, u64)]) -> io::Result<Vec<u8>> {
    let mut buf = vec![0u8; len as usize];
    let mut at = 0u64;
    for &(a, b) in holes.iter().chain(std::iter::once(&(len, len))) {
        if a > at {
            file.read_exact_at(&mut buf[at as usize..a as usize], at)?;
        }
        at = at.max(b);
    }
    Ok(buf)
}

/// Run `f`, turning a panic into its message (`panic: MESSAGE, at FILE:LINE`, the location as recorded by
/// [`quiet_panics`]).
pub fn caught<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    panic::catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_owned());
        let at = LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()).take();
        match at {
            Some(at) => format!("panic: {msg}, at {at}"),
            None => format!("panic: {msg}"),
        }
    })
}

/// Where the last panic happened (set by the hook [`quiet_panics`] installs).
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Replace the default panic hook (which prints several lines) by one that only records the location, for a
/// program that reports caught panics as one-line errors (the command line).
pub fn quiet_panics() {
    panic::set_hook(Box::new(|info| {
        let at = info.location().map(|l| format!("{}:{}", source_name(l.file()), l.line()));
        *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = at;
    }));
}

/// A panic location's file as a user may see it: a dependency's source path from the crate onwards
/// (`openusd-0.6.0/src/sdf/value.rs`), without the build machine's cargo folders (`~/.cargo/registry/src/INDEX/`,
/// `git/checkouts/REPO/REV/`) or any other absolute prefix.
pub fn source_name(file: &str) -> String {
    let file = file.replace('\\', "/");
    let parts: Vec<&str> = file.split('/').collect();
    let skip = |marker: [&str; 2], after: usize| {
        parts.windows(2).rposition(|w| w == marker).map(|i| i + 2 + after).filter(|&i| i < parts.len())
    };
    let start = skip(["registry", "src"], 1).or_else(|| skip(["git", "checkouts"], 2));
    match start {
        Some(i) => parts[i..].join("/"),
        // Another absolute path: from its `src` folder's parent (the crate), else the file name.
        None if file.starts_with('/') || file.chars().nth(1) == Some(':') => {
            match parts.iter().rposition(|p| *p == "src").filter(|&i| i > 0) {
                Some(i) => parts[i - 1..].join("/"),
                None => parts.last().copied().unwrap_or_default().to_owned(),
            }
        }
        None => file,
    }
}

/// Run a read of `file` with panics turned into [`crate::Error::Open`].
pub fn contain<T>(file: &str, f: impl FnOnce() -> crate::Result<T>) -> crate::Result<T> {
    caught(f).unwrap_or_else(|e| {
        Err(crate::Error::Open { file: file.to_owned(), reason: format!("the USD reader failed ({e})") })
    })
}

struct Crate<'a> {
    b: Source<'a>,
    ver: (u8, u8, u8),
    /// Value reps already checked, and whether in a hollowable field (see [`Crate::hollowing`]).
    memo: HashSet<(u64, bool)>,
    /// Walking the value of a field that may be hollowed.
    hollowing: bool,
    /// Payload offsets of 3-vector arrays some value outside the hollowable fields refers to.
    pinned: HashSet<u64>,
}

type R<T = ()> = Result<T, String>;

/// Element sizes of the array types the reader allocates `count × size` bytes for, and whether it may store them
/// integer-compressed (`Some(true)` ints, `Some(false)` floats, `None` never).
fn element(ty: u64) -> Option<(u64, Option<bool>)> {
    Some(match ty {
        1 | 2 => (1, None),
        3 | 4 => (4, Some(true)),
        5 | 6 => (8, Some(true)),
        7 => (2, Some(false)),
        8 => (4, Some(false)),
        9 | 48 | 56 => (8, Some(false)),
        11 => (4, None),
        13 => (32, None),
        14 => (72, None),
        15 => (128, None),
        16 => (32, None),
        17 => (16, None),
        18 => (8, None),
        19 => (16, None),
        20 => (8, None),
        21 => (4, None),
        22 => (8, None),
        23 => (24, None),
        24 => (12, None),
        25 => (6, None),
        26 => (12, None),
        27 => (32, None),
        28 => (16, None),
        29 => (8, None),
        30 => (16, None),
        _ => return None,
    })
}

impl<'a> Crate<'a> {
    fn new(b: Source<'a>) -> Self {
        Crate { b, ver: (0, 0, 0), memo: HashSet::new(), hollowing: false, pinned: HashSet::new() }
    }

    /// Check the structure, open the file with openusd's reader and check every field's value. Returns the opened
    /// file and the value reps of its hollowable fields with their specs (`timeSamples` of attributes named
    /// `points`, shared with no other attribute), or `None` when openusd refuses the file itself (left to the real
    /// read to report).
    #[allow(clippy::type_complexity)]
    fn walk<Rd, E>(
        &mut self,
        open: impl FnOnce() -> Result<openusd::usdc::CrateFile<Rd>, E>,
    ) -> R<Option<(openusd::usdc::CrateFile<Rd>, Vec<(u64, Vec<String>)>)>> {
        self.structure()?;
        // The structure is sound, so openusd can read it without a huge allocation; its fields' values are
        // checked next. A structural inconsistency it reports itself is left to the real read.
        let file = match caught(open) {
            Ok(Ok(file)) => file,
            Ok(Err(_)) => return Ok(None),
            Err(e) => return Err(format!("the USD reader failed ({e})")),
        };
        prim_depth(&file.paths)?;
        let hollowable = hollowable_fields(&file);
        for (i, field) in file.fields.iter().enumerate() {
            self.hollowing = hollowable.iter().any(|(f, _)| *f == i);
            self.value(field.value_rep.0, 0)?;
        }
        self.hollowing = false;
        let reps = hollowable.into_iter().map(|(f, specs)| (file.fields[f].value_rep.0, specs)).collect();
        Ok(Some((file, reps)))
    }

    /// The payload ranges of the samples of the time samples value `rep` (all 3-vector arrays), or `None` when
    /// a sample is anything else or its payload is shared with a value outside the hollowable fields.
    fn sample_payloads(&self, rep: u64) -> R<Option<Vec<(u64, u64)>>> {
        if (rep >> 48) & 0xFF != 46 || rep & (1 << 62) != 0 {
            return Ok(None);
        }
        let times_at = self.b.jump(rep & ((1 << 48) - 1))?;
        let values_at = self.b.jump(times_at + 8)?;
        let n = self.b.u64(values_at)?;
        let mut out = Vec::new();
        for i in 0..n {
            let sample = self.b.u64(values_at + 8 + 8 * i)?;
            let ty = (sample >> 48) & 0xFF;
            let p = sample & ((1 << 48) - 1);
            if sample >> 63 != 1 || sample & (1 << 62) != 0 || !VEC3_ARRAYS.contains(&ty) || self.pinned.contains(&p) {
                return Ok(None);
            }
            if p == 0 {
                continue;
            }
            let Some((size, _)) = element(ty) else { return Ok(None) };
            let (pos, count) = match (self.at_least(5), self.at_least(7)) {
                (_, true) => (p + 8, self.b.u64(p)?),
                (true, false) => (p + 4, self.b.u32(p)?),
                (false, false) => (p + 8, self.b.u32(p + 4)?),
            };
            self.claim(pos, count, size, "array")?;
            out.push((p, pos + count * size));
        }
        Ok(Some(out))
    }

    /// `count` elements of `size` bytes starting at `pos` must lie in the file.
    fn claim(&self, pos: u64, count: u64, size: u64, what: &str) -> R {
        let left = self.b.len().saturating_sub(pos);
        match count.checked_mul(size) {
            Some(n) if n <= left => Ok(()),
            _ => Err(format!(
                "{what} at byte {pos} claims {count} elements of {size} bytes, more than the {left} bytes left in the file"
            )),
        }
    }

    fn at_least(&self, minor: u8) -> bool {
        (self.ver.0, self.ver.1) >= (0, minor)
    }

    /// A compressed block at `pos` (u64 size, then TfFastCompression data): its end and decompressed size.
    fn compressed(&self, pos: u64, what: &str) -> R<(u64, u64)> {
        let size = self.b.u64(pos)?;
        self.claim(pos + 8, size, 1, what)?;
        let block = self.b.bytes(pos + 8, size)?;
        let out = match block.split_first() {
            None => 0,
            Some((0, lz4)) => lz4_size(lz4).map_err(|e| format!("{what} at byte {pos}: {e}"))?,
            Some((_, _)) => return Err(format!("{what} at byte {pos}: chunked LZ4 data is not supported")),
        };
        Ok((pos + 8 + size, out))
    }

    /// Integer-coded ints (`count` of them) in a compressed block at `pos`; returns the block's end.
    fn encoded_ints(&self, pos: u64, count: u64, what: &str) -> R<u64> {
        let (end, out) = self.compressed(pos, what)?;
        // Two bits of code per integer follow the (at least 4-byte) common value; the reader allocates ~4 bytes
        // per integer, so the count is bounded by the bytes that really decompress.
        let needed = count.div_ceil(4).saturating_add(4);
        if count > 0 && needed > out {
            return Err(format!("{what} at byte {pos} claims {count} integers but decompresses to {out} bytes"));
        }
        Ok(end)
    }

    fn structure(&mut self) -> R {
        if self.b.len() < 32 {
            return Ok(()); // the reader refuses a truncated header itself
        }
        let b = self.b.bytes(0, 32)?;
        self.ver = (b[8], b[9], b[10]);
        if self.ver.0 != 0 || self.ver.1 > 12 {
            return Ok(()); // refused by the reader's version check
        }
        if !self.at_least(4) {
            return Err(format!("crate version 0.{}.{} is older than 0.4.0, which is not supported", b[9], b[10]));
        }
        let toc = self.b.u64(16)?;
        let count = self.b.u64(toc)?;
        if count == 0 || count >= 64 {
            return Err(format!("table of contents at byte {toc} claims {count} sections"));
        }
        self.claim(toc + 8, count, 32, "table of contents")?;
        let mut sections: Vec<(String, u64)> = Vec::new();
        for i in 0..count {
            let at = toc + 8 + 32 * i;
            let raw = self.b.bytes(at, 16)?;
            let name = String::from_utf8_lossy(raw.split(|&c| c == 0).next().unwrap_or_default()).into_owned();
            let (start, size) = (self.b.u64(at + 16)?, self.b.u64(at + 24)?);
            if start.checked_add(size).is_none_or(|e| e > self.b.len()) {
                return Err(format!(
                    "section {name:?} claims bytes {start}..+{size}, beyond the end of the file ({} bytes)",
                    self.b.len()
                ));
            }
            if !sections.iter().any(|(n, _)| *n == name) {
                sections.push((name, start));
            }
        }
        let find = |name: &str| sections.iter().find(|(n, _)| n == name).map(|(_, s)| *s);
        if let Some(s) = find("TOKENS") {
            let claimed = self.b.u64(s + 8)?;
            let (_, out) = self.compressed(s + 16, "TOKENS")?;
            if claimed != out {
                return Err(format!("TOKENS section claims {claimed} bytes of tokens but decompresses to {out}"));
            }
        }
        if let Some(s) = find("STRINGS") {
            let n = self.b.u64(s)?;
            self.claim(s + 8, n, 4, "STRINGS section")?;
        }
        if let Some(s) = find("FIELDS") {
            let n = self.b.u64(s)?;
            let end = self.encoded_ints(s + 8, n, "FIELDS section")?;
            let (_, out) = self.compressed(end, "FIELDS section values")?;
            if n.checked_mul(8).is_none_or(|need| need > out) {
                return Err(format!("FIELDS section claims {n} fields but its values decompress to {out} bytes"));
            }
        }
        if let Some(s) = find("FIELDSETS") {
            let n = self.b.u64(s)?;
            self.encoded_ints(s + 8, n, "FIELDSETS section")?;
        }
        if let Some(s) = find("PATHS") {
            let (paths, n) = (self.b.u64(s)?, self.b.u64(s + 8)?);
            // Pixar's writer counts one path more than it encodes (the empty path); allow slack, not 10⁹ more.
            if paths > n.saturating_mul(2).saturating_add(1) {
                return Err(format!("PATHS section claims {paths} paths but encodes {n}"));
            }
            let mut at = s + 16;
            for _ in 0..3 {
                at = self.encoded_ints(at, n, "PATHS section")?;
            }
        }
        if let Some(s) = find("SPECS") {
            let n = self.b.u64(s)?;
            let mut at = s + 8;
            for _ in 0..3 {
                at = self.encoded_ints(at, n, "SPECS section")?;
            }
        }
        Ok(())
    }

    /// Check one value rep and everything it refers to.
    fn value(&mut self, rep: u64, depth: usize) -> R {
        if depth > MAX_DEPTH {
            return Err(format!("values nested deeper than {MAX_DEPTH} levels"));
        }
        if self.memo.contains(&(rep, self.hollowing)) {
            return Ok(());
        }
        let ty = (rep >> 48) & 0xFF;
        let (array, inlined, compressed) = (rep >> 63 == 1, rep & (1 << 62) != 0, rep & (1 << 61) != 0);

        let p = rep & ((1 << 48) - 1);
        // The reader takes the array branches before looking at the inlined bit, so an "inlined array" is read
        // at its payload offset like any other: mirror its order exactly.
        match ty {
            t if array && element(t).is_some() => {
                if VEC3_ARRAYS.contains(&t) && !self.hollowing {
                    self.pinned.insert(p);
                }
                self.array(p, ty, compressed)?
            }
            10 | 12 | 57 if array => self.indexed(p, "string array")?,
            55 => self.list_op(p, ty, depth)?,
            _ if inlined => {}
            48 => self.array(p, ty, compressed)?,
            40 | 41 | 50 => self.indexed(p, "vector")?,
            32..=39 | 54 => self.list_op(p, ty, depth)?,
            49 => self.claim(p + 8, self.b.u64(p)?, 16, "layer offsets")?,
            45 => self.claim(p + 8, self.b.u64(p)?, 8, "variant selections")?,
            58 => self.claim(p + 8, self.b.u64(p)?, 8, "relocates")?,
            46 => self.time_samples(p, depth)?,
            31 if !array => {
                self.dictionary(p, depth)?;
            }
            _ => {}
        }
        self.memo.insert((rep, self.hollowing));
        Ok(())
    }

    fn array(&self, p: u64, ty: u64, flagged: bool) -> R {
        let Some((size, kind)) = element(ty) else { return Ok(()) };
        if p == 0 {
            return Ok(());
        }
        let mut pos = if self.at_least(5) { p } else { p + 4 };
        let count = if self.at_least(7) {
            pos += 8;
            self.b.u64(pos - 8)?
        } else {
            pos += 4;
            self.b.u32(pos - 4)?
        };
        let compressed = flagged
            && count >= 4
            && match kind {
                Some(true) => self.at_least(5),
                Some(false) => self.at_least(6),
                None => false,
            };
        if !compressed {
            return self.claim(pos, count, size, "array");
        }
        if kind == Some(true) {
            self.encoded_ints(pos, count, "compressed array")?;
            return Ok(());
        }
        match self.b.u8(pos)? {
            b'i' => self.encoded_ints(pos + 1, count, "compressed array").map(drop),
            b't' => {
                let lut = self.b.u32(pos + 1)?;
                self.claim(pos + 5, lut, size, "array lookup table")?;
                self.encoded_ints(pos + 5 + lut * size, count, "compressed array").map(drop)
            }
            _ => Ok(()),
        }
    }

    fn indexed(&self, p: u64, what: &str) -> R {
        self.claim(p + 8, self.b.u64(p)?, 4, what)
    }

    /// A list op at `p`: a header byte, then one count-prefixed list per flag, in the reader's order.
    fn list_op(&mut self, p: u64, ty: u64, depth: usize) -> R {
        let header = self.b.u8(p)?;
        let mut pos = p + 1;
        for bit in [1, 2, 5, 6, 3, 4] {
            if header & (1 << bit) == 0 {
                continue;
            }
            let n = self.b.u64(pos)?;
            pos += 8;
            match ty {
                36 | 38 | 32 | 33 | 34 | 54 => {
                    self.claim(pos, n, 4, "list op")?;
                    pos += 4 * n;
                }
                37 | 39 => {
                    self.claim(pos, n, 8, "list op")?;
                    pos += 8 * n;
                }
                55 => {
                    let size = if self.at_least(8) { 24 } else { 8 };
                    self.claim(pos, n, size, "payload list")?;
                    pos += size * n;
                }
                35 => {
                    self.claim(pos, n, 32, "reference list")?;
                    for _ in 0..n {
                        pos = self.dictionary(pos + 24, depth + 1)?;
                    }
                }
                _ => return Ok(()),
            }
        }
        Ok(())
    }

    /// A dictionary at `p`; returns where the reader continues after it.
    fn dictionary(&mut self, p: u64, depth: usize) -> R<u64> {
        if depth > MAX_DEPTH {
            return Err(format!("values nested deeper than {MAX_DEPTH} levels"));
        }
        let n = self.b.u64(p)?;
        // Each entry reads at least a key, an offset and a value rep.
        self.claim(p + 8, n, 20, "dictionary")?;
        let mut pos = p + 8;
        for _ in 0..n {
            self.b.u32(pos)?;
            let rep_at = self.b.jump(pos + 4)?;
            let rep = self.b.u64(rep_at)?;
            self.value(rep, depth + 1)?;
            pos = rep_at + 8;
        }
        Ok(pos)
    }

    fn time_samples(&mut self, p: u64, depth: usize) -> R {
        let times_at = self.b.jump(p)?;
        let times = self.b.u64(times_at)?;
        self.value(times, depth + 1)?;
        let values_at = self.b.jump(times_at + 8)?;
        let n = self.b.u64(values_at)?;
        self.claim(values_at + 8, n, 8, "time samples")?;
        for i in 0..n {
            let rep = self.b.u64(values_at + 8 + 8 * i)?;
            self.value(rep, depth + 1)?;
        }
        Ok(())
    }
}

/// The fields a hollow read may leave the samples of: `timeSamples` fields of attribute specs named as in
/// [`crate::samples::HOLLOWED`] that no other spec shares, with those specs' paths.
fn hollowable_fields<Rd>(file: &openusd::usdc::CrateFile<Rd>) -> Vec<(usize, Vec<String>)> {
    let mut users: std::collections::BTreeMap<usize, (Vec<String>, bool)> = Default::default();
    for spec in &file.specs {
        let Some(path) = file.paths.get(spec.path_index) else { continue };
        let points = spec.spec_type == openusd::sdf::SpecType::Attribute
            && path.is_property_path()
            && crate::samples::is_hollowed(path.as_str());
        let mut i = spec.fieldset_index;
        while let Some(Some(f)) = file.fieldsets.get(i) {
            let named = file.fields.get(*f).and_then(|field| file.tokens.get(field.token_index));
            if named.map(String::as_str) == Some("timeSamples") {
                let entry = users.entry(*f).or_default();
                if points {
                    entry.0.push(path.as_str().to_owned());
                } else {
                    entry.1 = true;
                }
            }
            i += 1;
        }
    }
    users.into_iter().filter(|(_, (specs, other))| !specs.is_empty() && !other).map(|(f, (s, _))| (f, s)).collect()
}

/// The decompressed size of an LZ4 block, from its sequence headers (nothing is decompressed).
fn lz4_size(b: &[u8]) -> Result<u64, &'static str> {
    let (mut i, mut out) = (0usize, 0u64);
    let ext = |i: &mut usize, mut n: u64| -> Result<u64, &'static str> {
        loop {
            let x = *b.get(*i).ok_or("truncated LZ4 block")?;
            *i += 1;
            n += x as u64;
            if x != 255 {
                return Ok(n);
            }
        }
    };
    while i < b.len() {
        let token = b[i];
        i += 1;
        let mut lit = (token >> 4) as u64;
        if lit == 15 {
            lit = ext(&mut i, lit)?;
        }
        if lit > (b.len() - i) as u64 {
            return Err("truncated LZ4 block");
        }
        i += lit as usize;
        out += lit;
        if i == b.len() {
            return Ok(out);
        }
        if i + 2 > b.len() {
            return Err("truncated LZ4 block");
        }
        i += 2;
        let mut m = (token & 15) as u64;
        if m == 15 {
            m = ext(&mut i, m)?;
        }
        out += m + 4;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panic_locations_name_no_build_machine_folder() {
        let cases = [
            (
                "/home/builder/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/openusd-0.6.0/src/sdf/value.rs",
                "openusd-0.6.0/src/sdf/value.rs",
            ),
            (
                r"C:\Users\b\.cargo\registry\src\index.crates.io-x\lz4_flex-0.11.3\src\block.rs",
                "lz4_flex-0.11.3/src/block.rs",
            ),
            ("/home/b/.cargo/git/checkouts/openusd-1a2b/3c4d5e6/src/usda/parser.rs", "src/usda/parser.rs"),
            ("/work/ci/checkout/crates/patchrelax-usd/src/read.rs", "patchrelax-usd/src/read.rs"),
            ("crates/patchrelax-usd/src/read.rs", "crates/patchrelax-usd/src/read.rs"),
        ];
        for (file, shown) in cases {
            assert_eq!(source_name(file), shown, "{file}");
        }
    }

    #[test]
    fn lz4_size_matches_the_decompressed_length() {
        for data in [
            b"".to_vec(),
            b"abc".to_vec(),
            vec![7u8; 10_000],
            (0..5000u32).flat_map(|i| (i % 97).to_le_bytes()).collect(),
        ] {
            let block = lz4_flex::block::compress(&data);
            assert_eq!(lz4_size(&block).unwrap(), data.len() as u64);
        }
    }
}
