//! Checks of crafted or corrupt crate (`.usdc`) files, before openusd decodes them.
//!
//! openusd 0.6.0's crate reader trusts the sizes a file claims: it allocates an array of the claimed length before
//! reading it, so a length field patched to 2⁶² panics ("capacity overflow") and one patched to 2⁶⁰ aborts the
//! process on the allocation, which nothing can catch. So the guarded resolver ([`crate::input::resolver`]) checks
//! every crate file (also inside a `.usdz`) with [`check_usdc`]: every count and size the reader will allocate
//! from — the table of contents, the structural sections, every value the fields section refers to, recursively
//! through time samples, dictionaries and list ops — must fit in the bytes the file actually holds (LZ4 blocks: in
//! the bytes they actually decompress to), and values may not nest deeper than [`MAX_DEPTH`] (the reader recurses
//! once per level). A file that fails is refused with a one-line reason naming the byte offset. Panics the reader
//! may still raise on inconsistent data (an index out of range) are caught by [`crate::panics::contain`] and
//! reported the same way.
//!
//! A large crate file on disk is checked the same way with positioned reads ([`check_usdc_file`]: the structure
//! and every value's header, never the whole file) and read **hollow** ([`read_hollow`]): without the payloads of
//! its [`HOLLOWED`] samples, which [`crate::input::samples`] reads one at a time.

use super::R;
use super::bytes::Source;
use super::types::{
    self, ASSET_PATH, DICTIONARY, DOUBLE_VECTOR, INT_LIST_OP, INT64_LIST_OP, LAYER_OFFSET_VECTOR, PATH_EXPRESSION,
    PATH_LIST_OP, PATH_VECTOR, PAYLOAD_LIST_OP, REFERENCE_LIST_OP, RELOCATES, STRING, STRING_LIST_OP, STRING_VECTOR,
    TIME_SAMPLES, TOKEN_LIST_OP, TOKEN_VECTOR, UINT_LIST_OP, UINT64_LIST_OP, UNREGISTERED_VALUE_LIST_OP,
    VARIANT_SELECTION_MAP, element,
};
use crate::panics::caught;
use std::collections::HashSet;
use std::io::{self, Cursor};
use std::os::unix::fs::FileExt;

/// Deepest nesting of values (time samples, dictionaries) accepted.
pub const MAX_DEPTH: usize = 32;

/// Prims may nest at most [`crate::usda::nesting::MAX_TEXT_DEPTH`] levels deep, as in text layers: openusd 0.6.0's
/// stage traversal checks each prim's ancestors for every ancestor, a cost that grows with the cube of the depth
/// (measured in `docs/guarantees.md`).
fn prim_depth(paths: &[openusd::sdf::Path]) -> R<()> {
    let max = crate::usda::nesting::MAX_TEXT_DEPTH;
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
pub fn check_usdc(bytes: &[u8]) -> R {
    let mut c = Usdc::new(Source::Bytes(bytes));
    c.walk(|| openusd::usdc::CrateFile::open(Cursor::new(bytes))).map(drop)
}

/// [`check_usdc`] for a crate file on disk, read with positioned reads (its structural sections and the headers
/// of its values, never the whole file), also finding what a hollow read of it may leave out: the samples of
/// attributes whose samples total at least `min_hollow` bytes.
pub fn check_usdc_file(file: &std::fs::File, len: u64, min_hollow: u64) -> R<Holes> {
    let mut c = Usdc::new(Source::File(file, len));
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

/// The attributes whose samples a hollow read leaves out: the posed points, the authored normals (only their
/// earliest sample is read, for the smoothing groups; the output recomputes them), and the motion vectors a cache
/// exporter writes for motion blur (`velocities`, `accelerations`: per-vertex 3-vectors at every frame, which the
/// processor never reads but which would otherwise stay resident with the layer and grow with the shot).
pub const HOLLOWED: [&str; 5] = ["points", "normals", "primvars:normals", "velocities", "accelerations"];

/// Whether the attribute (or attribute spec) at `path` is one of [`HOLLOWED`].
pub fn is_hollowed(path: &str) -> bool {
    path.rsplit_once('.').is_some_and(|(_, name)| HOLLOWED.contains(&name))
}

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

struct Usdc<'a> {
    b: Source<'a>,
    ver: (u8, u8, u8),
    /// Value reps already checked, and whether in a hollowable field (see [`Usdc::hollowing`]).
    memo: HashSet<(u64, bool)>,
    /// Walking the value of a field that may be hollowed.
    hollowing: bool,
    /// Payload offsets of 3-vector arrays some value outside the hollowable fields refers to.
    pinned: HashSet<u64>,
}

impl<'a> Usdc<'a> {
    fn new(b: Source<'a>) -> Self {
        Usdc { b, ver: (0, 0, 0), memo: HashSet::new(), hollowing: false, pinned: HashSet::new() }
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
        if types::ty(rep) != types::TIME_SAMPLES || types::is_inlined(rep) {
            return Ok(None);
        }
        let times_at = self.b.jump(types::payload(rep))?;
        let values_at = self.b.jump(times_at + 8)?;
        let n = self.b.u64(values_at)?;
        let mut out = Vec::new();
        for i in 0..n {
            let sample = self.b.u64(values_at + 8 + 8 * i)?;
            let (ty, p) = (types::ty(sample), types::payload(sample));
            if !types::is_array(sample)
                || types::is_inlined(sample)
                || !types::VEC3_ARRAYS.contains(&ty)
                || self.pinned.contains(&p)
            {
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
        let ty = types::ty(rep);
        let (array, inlined, compressed) = (types::is_array(rep), types::is_inlined(rep), types::is_compressed(rep));

        let p = types::payload(rep);
        // The reader takes the array branches before looking at the inlined bit, so an "inlined array" is read
        // at its payload offset like any other: mirror its order exactly.
        match ty {
            t if array && element(t).is_some() => {
                if types::VEC3_ARRAYS.contains(&t) && !self.hollowing {
                    self.pinned.insert(p);
                }
                self.array(p, ty, compressed)?
            }
            STRING | ASSET_PATH | PATH_EXPRESSION if array => self.indexed(p, "string array")?,
            PAYLOAD_LIST_OP => self.list_op(p, ty, depth)?,
            _ if inlined => {}
            DOUBLE_VECTOR => self.array(p, ty, compressed)?,
            PATH_VECTOR | TOKEN_VECTOR | STRING_VECTOR => self.indexed(p, "vector")?,
            TOKEN_LIST_OP..=UINT64_LIST_OP | UNREGISTERED_VALUE_LIST_OP => self.list_op(p, ty, depth)?,
            LAYER_OFFSET_VECTOR => self.claim(p + 8, self.b.u64(p)?, 16, "layer offsets")?,
            VARIANT_SELECTION_MAP => self.claim(p + 8, self.b.u64(p)?, 8, "variant selections")?,
            RELOCATES => self.claim(p + 8, self.b.u64(p)?, 8, "relocates")?,
            TIME_SAMPLES => self.time_samples(p, depth)?,
            DICTIONARY if !array => {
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
                INT_LIST_OP
                | UINT_LIST_OP
                | TOKEN_LIST_OP
                | STRING_LIST_OP
                | PATH_LIST_OP
                | UNREGISTERED_VALUE_LIST_OP => {
                    self.claim(pos, n, 4, "list op")?;
                    pos += 4 * n;
                }
                INT64_LIST_OP | UINT64_LIST_OP => {
                    self.claim(pos, n, 8, "list op")?;
                    pos += 8 * n;
                }
                PAYLOAD_LIST_OP => {
                    let size = if self.at_least(8) { 24 } else { 8 };
                    self.claim(pos, n, size, "payload list")?;
                    pos += size * n;
                }
                REFERENCE_LIST_OP => {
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
/// [`HOLLOWED`] that no other spec shares, with those specs' paths.
fn hollowable_fields<Rd>(file: &openusd::usdc::CrateFile<Rd>) -> Vec<(usize, Vec<String>)> {
    let mut users: std::collections::BTreeMap<usize, (Vec<String>, bool)> = Default::default();
    for spec in &file.specs {
        let Some(path) = file.paths.get(spec.path_index) else { continue };
        let points = spec.spec_type == openusd::sdf::SpecType::Attribute
            && path.is_property_path()
            && is_hollowed(path.as_str());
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
