//! `.usdc` output: openusd 0.6.0's crate writer plus a repair of its two known defects, verified before anything
//! is written.
//!
//! openusd 0.6.0's `CrateWriter` produces crate files that openusd reads back but Pixar's USD does not read
//! correctly (both found against pxr 26.11, both fixed in openusd 0.8.0, which needs Rust 1.96; see
//! `docs/formats.md`). **Remove this file when the crate can be upgraded.**
//!
//! - **Defect (a): vector fields written as arrays.** `sdf::Value` has one variant for token lists and one for
//!   string lists, and the writer's field loop does not know the field's name, so the spec-children and ordering
//!   fields (`primChildren`, `properties`, `variantChildren`, `variantSetChildren`, `primOrder`,
//!   `propertyOrder`) are written as `token[]` *arrays* and `subLayers` as a `string[]` array. Pixar wants the
//!   `TokenVector` / `StringVector` types there and refuses the layer ("Invalid children found in primChildren
//!   field"). The payload (u64 count, u32 indices) is the same; only the value rep's type and array bit differ,
//!   so the repair rewrites the rep in the fields table.
//! - **Defect (b): short int arrays compressed.** The writer integer-compresses int/uint/int64/uint64 arrays of
//!   4 or more elements; Pixar's reader decompresses only arrays of 16 or more and reads a shorter one as raw
//!   bytes whatever its compressed bit says, so a one-quad `faceVertexIndices [0, 1, 2, 3]` reads as
//!   `[8, 0, 90112, 65536]`: silent corruption. The repair decodes each compressed int array of fewer than 16
//!   elements (through openusd's public [`CrateFile::value`]), stores it again uncompressed at the end of the
//!   value heap and repoints its value rep, wherever the rep lives: in the fields table, in a time-sample map's
//!   values, or in a dictionary (recursively).
//!
//! The repaired file is the original's bootstrap and value heap (with the rewritten reps and the appended arrays),
//! its structural sections copied byte for byte except `FIELDS` (re-encoded with the new reps), and a new table of
//! contents. Only openusd's public reading API is used; the crate is not patched or vendored.
//!
//! [`verify`] then checks the result with code independent of the repair: the guard's size checks, Pixar's rules
//! for both defects on every value rep reachable from the fields table, and a full read back through openusd's
//! reader compared spec by spec, field by field and value by value with the layer that was meant to be written.
//! With no short compressed array left, openusd's reader and Pixar's agree on every int array, so this read back
//! stands for Pixar's. Any failure refuses the write.

use super::R;
use super::bytes::Source;
use super::samples::UsdcSamples;
use super::types::{
    ARRAY_BIT, COMPRESSED_BIT, DICTIONARY, INLINED_BIT, INT64, PAYLOAD, REFERENCE_LIST_OP, STRING, STRING_VECTOR,
    TIME_SAMPLES, TOKEN, TOKEN_VECTOR, is_int_array, ty, with_type,
};
use crate::panics::caught;
use openusd::sdf::{self, AbstractData};
use openusd::usdc::{CrateData, CrateFile, CrateWriter};
use std::collections::{HashMap, HashSet};
use std::io::Cursor;

/// Fields Pixar types as `TokenVector`.
const TOKEN_VECTOR_FIELDS: [&str; 6] =
    ["primChildren", "properties", "variantChildren", "variantSetChildren", "primOrder", "propertyOrder"];
/// Fields Pixar types as `StringVector`.
const STRING_VECTOR_FIELDS: [&str; 1] = ["subLayers"];

/// Pixar's `Usd_CrateFile::MinCompressedArraySize`: int arrays shorter than this are never compressed.
const PIXAR_MIN_COMPRESSED: u64 = 16;

/// Bootstrap header: magic, version, table-of-contents offset, reserved.
const BOOTSTRAP_LEN: usize = 32;
const TOC_OFFSET_AT: usize = 16;

/// Write `data` as a crate file Pixar reads: openusd's writer, the repair, then [`verify`]. Returns the bytes
/// to write, or why none may be written.
pub fn write(data: &sdf::Data) -> R<Vec<u8>> {
    let mut raw = Cursor::new(Vec::new());
    CrateWriter::write(data, &mut raw).map_err(|e| format!("the crate writer failed: {e:#}"))?;
    // Repaired in place: a long shot written unchunked holds one copy of its bytes, not two.
    let repaired = repair(raw.into_inner())?;
    verify(&repaired, data)?;
    Ok(repaired)
}

fn open(bytes: &[u8]) -> R<CrateFile<Cursor<&[u8]>>> {
    caught(|| CrateFile::open(Cursor::new(bytes)))
        .map_err(|e| format!("cannot read the written crate back: {e}"))?
        .map_err(|e| format!("cannot read the written crate back: {e:#}"))
}

/// The u64 at `pos` of the crate bytes `b`.
fn le_u64(b: &[u8], pos: u64) -> R<u64> {
    Source::Bytes(b).u64(pos)
}

/// The position a recursive offset (an i64 relative to its own position) at `pos` points to.
fn jump(b: &[u8], pos: u64) -> R<u64> {
    Source::Bytes(b).jump(pos)
}

/// Where the value reps nested in the value `rep` refers to are stored (time-sample values, dictionary
/// entries); `Err` for a value that may nest reps this module does not walk.
fn nested_slots(b: &[u8], rep: u64) -> R<Vec<u64>> {
    if rep & INLINED_BIT != 0 || rep & ARRAY_BIT != 0 {
        return Ok(Vec::new());
    }
    let p = rep & PAYLOAD;
    match ty(rep) {
        TIME_SAMPLES => {
            // [i64 → times rep] … [times rep][i64 → values] … [u64 count][count reps]
            let times_rep = jump(b, p)?;
            let values = jump(b, times_rep + 8)?;
            let count = le_u64(b, values)?;
            if count > b.len() as u64 / 8 {
                return Err(format!("time samples at byte {p} claim {count} values"));
            }
            Ok((0..count).map(|k| values + 8 + 8 * k).collect())
        }
        DICTIONARY => {
            // [u64 count] then per entry: [u32 key][i64 → rep] … [rep]
            let count = le_u64(b, p)?;
            if count > b.len() as u64 / 12 {
                return Err(format!("dictionary at byte {p} claims {count} entries"));
            }
            let mut at = p + 8;
            let mut slots = Vec::with_capacity(count as usize);
            for _ in 0..count {
                let slot = jump(b, at + 4)?;
                slots.push(slot);
                at = slot + 8;
            }
            Ok(slots)
        }
        // A reference's customData is a dictionary inlined in the list op; the output never has references.
        REFERENCE_LIST_OP => Err("references are not supported by the .usdc repair".to_owned()),
        _ => Ok(Vec::new()),
    }
}

struct Repair {
    /// Bootstrap and value heap of the file, repaired in place: nested reps are patched where they are stored
    /// (each read before it is patched), re-encoded arrays appended.
    heap: Vec<u8>,
    /// Reps already repaired: old → new.
    done: HashMap<u64, u64>,
}

impl Repair {
    /// The repaired form of `rep` (defect (b)), after repairing the reps nested in it in place.
    fn value(&mut self, rep: u64, depth: usize) -> R<u64> {
        if depth > super::guard::MAX_DEPTH {
            return Err("values nested too deeply".to_owned());
        }
        if let Some(&new) = self.done.get(&rep) {
            return Ok(new);
        }
        let new = if is_int_array(rep) && rep & COMPRESSED_BIT != 0 && rep & INLINED_BIT == 0 {
            let count = le_u64(&self.heap, rep & PAYLOAD)?;
            if count < PIXAR_MIN_COMPRESSED { self.store_uncompressed(rep, count)? } else { rep }
        } else {
            for slot in nested_slots(&self.heap, rep)? {
                let inner = le_u64(&self.heap, slot)?;
                let fixed = self.value(inner, depth + 1)?;
                if fixed != inner {
                    let at = slot as usize;
                    self.heap[at..at + 8].copy_from_slice(&fixed.to_le_bytes());
                }
            }
            rep
        };
        self.done.insert(rep, new);
        Ok(new)
    }

    /// Store the compressed int array `rep` (of `count` elements) raw at the end of the heap; its new rep.
    fn store_uncompressed(&mut self, rep: u64, count: u64) -> R<u64> {
        let wide = ty(rep) >= INT64; // int64, uint64
        let values = decode_ints(&self.heap, (rep & PAYLOAD) + 8, count as usize, wide)?;
        let offset = self.heap.len() as u64;
        if offset > PAYLOAD {
            return Err("crate too large for the repair".to_owned());
        }
        self.heap.extend_from_slice(&count.to_le_bytes());
        for v in values {
            // Two's complement bits: the same for the signed and unsigned types.
            if wide {
                self.heap.extend_from_slice(&v.to_le_bytes());
            } else {
                self.heap.extend_from_slice(&(v as i32).to_le_bytes());
            }
        }
        Ok((rep & !(COMPRESSED_BIT | PAYLOAD)) | offset)
    }
}

/// Decode `count` integer-compressed ints (Pixar's `Usd_IntegerCompression`, as openusd's writer encodes them)
/// from the block at `pos`: `[u64 size][0][LZ4 block]` decompressing to `[common delta][2-bit codes][deltas]`.
/// openusd 0.6.0's own reader sizes the buffer for 32-bit ints and fails on some 64-bit arrays, so this is
/// decoded here.
fn decode_ints(b: &[u8], pos: u64, count: usize, wide: bool) -> R<Vec<i64>> {
    let size = le_u64(b, pos)? as usize;
    let start = pos as usize + 8;
    let block = b.get(start..start.saturating_add(size)).ok_or("a compressed int array is truncated")?;
    let Some((0, lz4)) = block.split_first() else {
        return Err("a compressed int array is not a single LZ4 chunk".to_owned());
    };
    let w = if wide { 8 } else { 4 };
    let codes_len = (count * 2).div_ceil(8);
    let raw = lz4_flex::block::decompress(lz4, w + codes_len + w * count)
        .map_err(|e| format!("a compressed int array does not decompress: {e}"))?;
    let read = |at: usize, n: usize| -> R<i64> {
        let s = raw.get(at..at + n).ok_or("a compressed int array is short")?;
        Ok(match n {
            1 => s[0] as i8 as i64,
            2 => i16::from_le_bytes([s[0], s[1]]) as i64,
            4 => i32::from_le_bytes(s.try_into().unwrap_or_default()) as i64,
            _ => i64::from_le_bytes(s.try_into().unwrap_or_default()),
        })
    };
    let common = read(0, w)?;
    // Delta widths of codes 1, 2, 3.
    let widths = if wide { [2, 4, 8] } else { [1, 2, 4] };
    let mut at = w + codes_len;
    let mut prev = 0i64;
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let code = (raw.get(w + i / 4).ok_or("a compressed int array is short")? >> (2 * (i % 4))) & 3;
        let delta = match code {
            0 => common,
            c => {
                let n = widths[c as usize - 1];
                at += n;
                read(at - n, n)?
            }
        };
        prev = prev.wrapping_add(delta);
        out.push(prev);
    }
    Ok(out)
}

/// Repair both defects in the crate file `src` written by openusd 0.6.0 (see the module documentation), reusing
/// its buffer: the structural sections after the value heap are copied out (they are small), the heap is
/// repaired in place, and the sections are written after it again.
pub fn repair(mut src: Vec<u8>) -> R<Vec<u8>> {
    let file = open(&src)?;
    let mut sections: Vec<(String, u64, u64)> =
        file.sections.iter().map(|s| (s.name().to_owned(), s.start, s.size)).collect();
    sections.sort_by_key(|s| s.1);
    let heap_end = sections.first().map_or(src.len() as u64, |s| s.1) as usize;
    if heap_end < BOOTSTRAP_LEN || heap_end > src.len() {
        return Err("the written crate has no value heap".to_owned());
    }
    let fields: Vec<(String, u64)> =
        file.fields.iter().map(|f| (file.tokens[f.token_index].clone(), f.value_rep.0)).collect();
    drop(file);
    let section_bytes = sections
        .iter()
        .map(|(_, start, size)| src.get(*start as usize..(*start + *size) as usize).map(<[u8]>::to_vec))
        .collect::<Option<Vec<_>>>()
        .ok_or("a section lies outside the crate")?;
    src.truncate(heap_end);
    let mut fix = Repair { heap: src, done: HashMap::new() };

    let mut reps = Vec::with_capacity(fields.len());
    for (name, rep) in &fields {
        // Defect (a): the vector type on the children / ordering / sublayer fields.
        let array = rep & ARRAY_BIT != 0;
        let rep = if array && ty(*rep) == TOKEN && TOKEN_VECTOR_FIELDS.contains(&name.as_str()) {
            with_type(rep & !ARRAY_BIT, TOKEN_VECTOR)
        } else if array && ty(*rep) == STRING && STRING_VECTOR_FIELDS.contains(&name.as_str()) {
            with_type(rep & !ARRAY_BIT, STRING_VECTOR)
        } else {
            *rep
        };
        // Defect (b): short compressed int arrays, here or nested.
        reps.push(fix.value(rep, 0)?);
    }

    let mut out = fix.heap;
    let mut toc = Vec::with_capacity(sections.len());
    for ((name, _, _), bytes) in sections.iter().zip(&section_bytes) {
        let at = out.len() as u64;
        if name == "FIELDS" {
            // [u64 count][u64 size][token indices, compressed][u64 size][value reps, compressed]: the indices
            // block is kept, the reps block re-encoded.
            let count = le_u64(bytes, 0)?;
            if count != reps.len() as u64 {
                return Err("the FIELDS section does not match the fields read".to_owned());
            }
            let indices_len = le_u64(bytes, 8)? as usize;
            let indices = bytes.get(..16 + indices_len).ok_or("the FIELDS section is truncated")?;
            out.extend_from_slice(indices);
            let raw: Vec<u8> = reps.iter().flat_map(|r| r.to_le_bytes()).collect();
            // TfFastCompression: a leading 0 (one chunk), then one LZ4 block.
            let mut block = vec![0u8];
            block.extend_from_slice(&lz4_flex::block::compress(&raw));
            out.extend_from_slice(&(block.len() as u64).to_le_bytes());
            out.extend_from_slice(&block);
        } else {
            out.extend_from_slice(bytes);
        }
        toc.push((name.clone(), at, out.len() as u64 - at));
    }
    let toc_at = out.len() as u64;
    out.extend_from_slice(&(toc.len() as u64).to_le_bytes());
    for (name, start, size) in &toc {
        let mut raw = [0u8; 16];
        let n = name.len().min(15);
        raw[..n].copy_from_slice(&name.as_bytes()[..n]);
        out.extend_from_slice(&raw);
        out.extend_from_slice(&start.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
    }
    out[TOC_OFFSET_AT..TOC_OFFSET_AT + 8].copy_from_slice(&toc_at.to_le_bytes());
    Ok(out)
}

/// Check a repaired crate: sizes sound, Pixar's rules for both defects hold on every reachable value rep, and
/// openusd reads back exactly `expected` (same specs, spec types, fields and values).
pub fn verify(bytes: &[u8], expected: &dyn AbstractData) -> R {
    super::guard::check_usdc(bytes)?;
    check_pixar_rules(bytes)?;
    let read = caught(|| CrateData::open(Cursor::new(bytes), true))
        .map_err(|e| format!("cannot read the written crate back: {e}"))?
        .map_err(|e| format!("cannot read the written crate back: {e:#}"))?;
    let mut samples = UsdcSamples::in_memory(bytes).map_err(|e| format!("cannot read the written crate back: {e}"))?;
    caught(|| compare(&read, &mut samples, expected)).map_err(|e| format!("reading the crate back failed: {e}"))?
}

/// Defect (a): the vector fields have the vector types. Defect (b): no int array of fewer than 16 elements is
/// compressed, in the fields table, time samples or dictionaries.
fn check_pixar_rules(bytes: &[u8]) -> R {
    let file = open(bytes)?;
    let mut seen = HashSet::new();
    let mut todo: Vec<(u64, usize)> = Vec::new();
    for f in &file.fields {
        let name = file.tokens.get(f.token_index).map(String::as_str).unwrap_or_default();
        let rep = f.value_rep.0;
        let want = if TOKEN_VECTOR_FIELDS.contains(&name) {
            Some(TOKEN_VECTOR)
        } else if STRING_VECTOR_FIELDS.contains(&name) {
            Some(STRING_VECTOR)
        } else {
            None
        };
        if let Some(want) = want
            && (ty(rep) != want || rep & ARRAY_BIT != 0)
        {
            return Err(format!("field {name} is not stored as the vector type Pixar expects"));
        }
        todo.push((rep, 0));
    }
    while let Some((rep, depth)) = todo.pop() {
        if depth > super::guard::MAX_DEPTH || !seen.insert(rep) {
            continue;
        }
        if is_int_array(rep) && rep & COMPRESSED_BIT != 0 && rep & INLINED_BIT == 0 {
            let count = le_u64(bytes, rep & PAYLOAD)?;
            if count < PIXAR_MIN_COMPRESSED {
                return Err(format!(
                    "an int array of {count} elements is stored compressed, which Pixar's USD would misread"
                ));
            }
        }
        for slot in nested_slots(bytes, rep)? {
            todo.push((le_u64(bytes, slot)?, depth + 1));
        }
    }
    Ok(())
}

/// `read` (with `samples`, the same bytes read a value at a time) holds exactly what `expected` does. A
/// `timeSamples` field is compared one sample at a time: openusd decodes such a field whole, which for a long shot
/// written unchunked would be another copy of every frame.
fn compare(read: &dyn AbstractData, samples: &mut UsdcSamples<'_, Cursor<&[u8]>>, expected: &dyn AbstractData) -> R {
    let mut want = expected.spec_paths();
    let mut got = read.spec_paths();
    want.sort();
    got.sort();
    if want != got {
        return Err(format!("it holds {} specs instead of {}", got.len(), want.len()));
    }
    for path in &want {
        if read.spec_type(path) != expected.spec_type(path) {
            return Err(format!("the spec type of {path} differs"));
        }
        let mut fields = expected.list_fields(path).unwrap_or_default();
        let mut found = read.list_fields(path).unwrap_or_default();
        fields.sort();
        found.sort();
        if fields != found {
            return Err(format!("{path} has fields {found:?} instead of {fields:?}"));
        }
        for name in &fields {
            let a = expected.get_field(path, name).map_err(|e| format!("{path}.{name}: {e}"))?;
            if name == sdf::FieldKey::TimeSamples.as_str()
                && let sdf::Value::TimeSamples(want) = &*a
            {
                let table =
                    samples.table(path.as_str()).map_err(|e| format!("{path}.{name} does not read back: {e}"))?;
                if table.times.iter().map(|t| t.to_bits()).ne(want.iter().map(|(t, _)| t.to_bits())) {
                    return Err(format!("{path} field {name} reads back different times"));
                }
                for ((t, value), rep) in want.iter().zip(&table.reps) {
                    let got =
                        samples.value(*rep).map_err(|e| format!("{path}.{name} at {t} does not read back: {e}"))?;
                    if !same(&got, value) {
                        return Err(format!("{path} field {name} reads back different at time {t}"));
                    }
                }
                continue;
            }
            let b = read.get_field(path, name).map_err(|e| format!("{path}.{name} does not read back: {e}"))?;
            if !same(&a, &b) {
                return Err(format!("{path} field {name} reads back different"));
            }
        }
    }
    Ok(())
}

/// Values equal, a NaN equal to a NaN (`PartialEq` says it differs from itself, so a NaN anywhere in, say, the
/// input's `customLayerData` copied to the output failed every read-back): floats and doubles, their arrays and
/// dictionaries holding them compare NaN as equal; everything else as `==` does.
fn same(a: &sdf::Value, b: &sdf::Value) -> bool {
    use sdf::Value as V;
    let double = |x: f64, y: f64| x == y || (x.is_nan() && y.is_nan());
    match (a, b) {
        (V::Double(x), V::Double(y)) => double(*x, *y),
        (V::Float(x), V::Float(y)) => double(*x as f64, *y as f64),
        (V::DoubleVec(x), V::DoubleVec(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| double(*x, *y)),
        (V::FloatVec(x), V::FloatVec(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| double(*x as f64, *y as f64))
        }
        (V::Dictionary(x), V::Dictionary(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use openusd::sdf::Value;

    fn layer(text: &str) -> sdf::Data {
        let dir = std::env::temp_dir().join(format!("patchrelax-crate-repair-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let file = dir.join(format!("l{}.usda", N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
        std::fs::write(&file, text).unwrap();
        let mut data = openusd::usda::read_file(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        // The usda parser has no unsigned arrays: author them directly.
        let over = sdf::Path::new("/Over").unwrap();
        if data.has_spec(&over) {
            for (name, ty, value) in [
                ("u", "uint[]", Value::UintVec(vec![4_000_000_000, 1, 2, 3])),
                ("v", "uint64[]", Value::Uint64Vec(vec![18_000_000_000_000_000_000, 1, 2, 3, 4, 5])),
            ] {
                let path = over.append_property(name).unwrap();
                sdf::AttributeSpec::new(&mut data, path.clone(), ty, sdf::Variability::Varying, false).unwrap();
                data.set_field(&path, "default", value);
            }
        }
        data
    }

    const QUAD: &str = r#"#usda 1.0
(
    customLayerData = {
        dictionary patchRelax = {
            int[] ids = [5, 6, 7, 8, 9]
            dictionary nested = {
                int64[] big = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]
            }
        }
    }
)
def Xform "World"
{
    def Mesh "quad"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        int[] primvars:ids.timeSamples = {
            1: [3, 1, 4, 1, 5, 9, 2, 6],
            2: [2, 7, 1, 8, 2, 8, 1, 8, 2, 8, 4, 5, 9, 0, 4],
        }
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    }
}
over "Over"
{
    int64[] l = [-9000000000, 1, 2, 3, 4]
}
"#;

    fn raw(data: &sdf::Data) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        CrateWriter::write(data, &mut out).unwrap();
        out.into_inner()
    }

    /// Every int array rep reachable in `bytes` with its element count and compressed bit.
    fn int_arrays(bytes: &[u8]) -> Vec<(u64, bool)> {
        let file = open(bytes).unwrap();
        let mut todo: Vec<u64> = file.fields.iter().map(|f| f.value_rep.0).collect();
        let mut out = Vec::new();
        while let Some(rep) = todo.pop() {
            if is_int_array(rep) {
                out.push((le_u64(bytes, rep & PAYLOAD).unwrap(), rep & COMPRESSED_BIT != 0));
            }
            todo.extend(nested_slots(bytes, rep).unwrap().into_iter().map(|s| le_u64(bytes, s).unwrap()));
        }
        out
    }

    #[test]
    fn openusd_writer_output_fails_verification() {
        let data = layer(QUAD);
        let err = verify(&raw(&data), &data).unwrap_err();
        assert!(err.contains("primChildren") || err.contains("properties"), "{err}");
    }

    #[test]
    fn repaired_one_quad_layer_follows_pixar_rules_and_reads_back() {
        let data = layer(QUAD);
        let before = int_arrays(&raw(&data));
        assert!(before.iter().any(|&(n, c)| n == 4 && c), "defect (b) not reproduced: {before:?}");
        let bytes = write(&data).unwrap();
        let after = int_arrays(&bytes);
        assert_eq!(before.len(), after.len());
        assert!(after.iter().all(|&(n, c)| c == (n >= PIXAR_MIN_COMPRESSED)), "{after:?}");
        let read = CrateData::open(Cursor::new(&bytes[..]), true).unwrap();
        let path = sdf::Path::new("/World/quad.faceVertexIndices").unwrap();
        assert_eq!(read.get_field(&path, "default").unwrap().into_owned(), Value::IntVec(vec![0, 1, 2, 3]));
    }

    #[test]
    fn int_arrays_of_every_length_round_trip() {
        let mut text = String::from("#usda 1.0\ndef \"D\"\n{\n");
        for n in 0..=40i64 {
            let v: Vec<String> = (0..n).map(|i| ((i * 7919) % 2001 - 1000 + (i % 3) * 100_000).to_string()).collect();
            let l: Vec<String> = (0..n).map(|i| (i * 3_000_000_007 - 5).to_string()).collect();
            text += &format!("    int[] i{n} = [{}]\n    int64[] l{n} = [{}]\n", v.join(", "), l.join(", "));
            text += &format!("    int[] t{n}.timeSamples = {{ 1: [{}], 2: [] }}\n", v.join(", "));
        }
        text += "}\n";
        let data = layer(&text);
        let bytes = write(&data).unwrap();
        assert!(int_arrays(&bytes).iter().all(|&(n, c)| c == (n >= PIXAR_MIN_COMPRESSED)));
    }

    #[test]
    fn a_different_layer_is_refused() {
        let data = layer(QUAD);
        let bytes = write(&data).unwrap();
        let other = layer(&QUAD.replace("[0, 1, 2, 3]", "[0, 1, 3, 2]"));
        let err = verify(&bytes, &other).unwrap_err();
        assert!(err.contains("faceVertexIndices"), "{err}");
        // Time samples are compared one at a time: a different value, a different time.
        let other = layer(&QUAD.replace("2: [2, 7, 1, 8", "2: [2, 7, 1, 9"));
        let err = verify(&bytes, &other).unwrap_err();
        assert!(err.contains("primvars:ids") && err.contains("different at time 2"), "{err}");
        let other = layer(&QUAD.replace("1: [3, 1, 4", "1.5: [3, 1, 4"));
        let err = verify(&bytes, &other).unwrap_err();
        assert!(err.contains("primvars:ids") && err.contains("different times"), "{err}");
    }

    #[test]
    fn an_unwritable_layer_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("patchrelax-crate-refuse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut data = layer(QUAD);
        data.set_field(&sdf::Path::abs_root(), "customLayerData", Value::ValueVec(vec![Value::Int(1)]));
        let err = crate::output::write::stage_layer(&data, &dir.join("o.usdc")).unwrap_err().to_string();
        assert!(err.contains("o.usdc") && !err.contains('\n'), "{err}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
