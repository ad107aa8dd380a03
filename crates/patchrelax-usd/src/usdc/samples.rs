//! Single-value reads of a crate file: openusd's own crate decoder over the file (or a buffer), seeking to one
//! value at a time, and an attribute's `timeSamples` table (times and value reps) read without any value. What the
//! input's sample routing ([`crate::input::samples`]) and the repair's read back ([`super::repair::verify`]) use.

use super::R;
use super::bytes::Source;
use super::types;
use crate::error::chain;
use crate::panics::caught;
use openusd::sdf::Value;
use std::collections::HashMap;
use std::path::Path;

/// One crate file opened for single-value reads: openusd's structural read (tokens, paths, specs, fields) over the
/// file (or a buffer holding one), which then seeks to the values asked for.
pub struct UsdcSamples<'a, Rd = std::io::BufReader<std::fs::File>> {
    crate_file: openusd::usdc::CrateFile<Rd>,
    bytes: Backing<'a>,
    /// Spec path (layer namespace) → its fieldset index, so each [`UsdcSamples::table`] is one look-up.
    fieldsets: HashMap<String, usize>,
}

/// Where a [`UsdcSamples`] reads its bytes at positions.
enum Backing<'a> {
    File(std::fs::File, u64),
    Buffer(&'a [u8]),
}

/// An attribute's samples in a crate file: layer times and the value reps of each sample.
#[derive(Debug, Clone)]
pub struct SampleTable {
    /// Layer times, ascending.
    pub times: Vec<f64>,
    /// The value rep of each sample.
    pub reps: Vec<u64>,
}

impl UsdcSamples<'static> {
    /// Open `file` (already checked by the guard). Reads its structural sections only.
    pub fn open(file: &Path) -> R<Self> {
        let raw = std::fs::File::open(file).map_err(|e| e.to_string())?;
        let len = raw.metadata().map_err(|e| e.to_string())?.len();
        let reader = std::io::BufReader::new(raw.try_clone().map_err(|e| e.to_string())?);
        let crate_file = caught(|| openusd::usdc::CrateFile::open(reader))?.map_err(|e| chain(&e))?;
        Ok(UsdcSamples::new(crate_file, Backing::File(raw, len)))
    }
}

impl<'a> UsdcSamples<'a, std::io::Cursor<&'a [u8]>> {
    /// A crate file held in `bytes` (one just written, read back a value at a time by its check).
    pub fn in_memory(bytes: &'a [u8]) -> R<Self> {
        let reader = std::io::Cursor::new(bytes);
        let crate_file = caught(|| openusd::usdc::CrateFile::open(reader))?.map_err(|e| chain(&e))?;
        Ok(UsdcSamples::new(crate_file, Backing::Buffer(bytes)))
    }
}

impl<'a, Rd: std::io::Read + std::io::Seek> UsdcSamples<'a, Rd> {
    fn new(crate_file: openusd::usdc::CrateFile<Rd>, bytes: Backing<'a>) -> Self {
        let mut fieldsets = HashMap::with_capacity(crate_file.specs.len());
        for s in &crate_file.specs {
            if let Some(p) = crate_file.paths.get(s.path_index) {
                // The first spec of a path wins, as a scan would find it.
                fieldsets.entry(p.as_str().to_owned()).or_insert(s.fieldset_index);
            }
        }
        UsdcSamples { crate_file, bytes, fieldsets }
    }

    /// The file's bytes, read at positions.
    fn source(&self) -> Source<'_> {
        match &self.bytes {
            Backing::File(f, len) => Source::File(f, *len),
            Backing::Buffer(b) => Source::Bytes(b),
        }
    }

    /// The `timeSamples` of attribute spec `spec` (layer namespace): times and value reps, without any value.
    pub fn table(&mut self, spec: &str) -> R<SampleTable> {
        let f = &self.crate_file;
        let mut i = *self.fieldsets.get(spec).ok_or_else(|| format!("no spec {spec}"))?;
        let mut rep = None;
        while let Some(Some(field)) = f.fieldsets.get(i) {
            let field = &f.fields[*field];
            if f.tokens.get(field.token_index).map(String::as_str) == Some("timeSamples") {
                rep = Some(field.value_rep.0);
            }
            i += 1;
        }
        let rep = rep.ok_or_else(|| format!("{spec} has no timeSamples"))?;
        let times_at = self.source().jump(types::payload(rep))?;
        let times = match self.value(self.source().u64(times_at)?)? {
            Value::DoubleVec(t) => t,
            other => return Err(format!("time samples times are {}", crate::input::read::type_of(&other))),
        };
        let values_at = self.source().jump(times_at + 8)?;
        let n = self.source().u64(values_at)?;
        if n != times.len() as u64 {
            return Err(format!("{} times but {n} values", times.len()));
        }
        let reps = (0..n).map(|k| self.source().u64(values_at + 8 + 8 * k)).collect::<Result<Vec<_>, _>>()?;
        Ok(SampleTable { times, reps })
    }

    /// Decode the value `rep` (a rep of this file, checked by the guard). A 3-vector array's count is checked
    /// against the file again first, in case the file changed since it was checked.
    pub fn value(&mut self, rep: u64) -> R<Value> {
        let (ty, p) = (types::ty(rep), types::payload(rep));
        if types::is_array(rep) && !types::is_inlined(rep) && types::VEC3_ARRAYS.contains(&ty) && p != 0 {
            let v = self.crate_file.version();
            let (pos, count) = match (v.major, v.minor) {
                (0, 7..) => (p + 8, self.source().u64(p)?),
                (0, 5..=6) => (p + 4, self.source().u64(p)? & 0xFFFF_FFFF),
                _ => (p + 8, self.source().u64(p + 4)? & 0xFFFF_FFFF),
            };
            let size = types::element(ty).map_or(1, |(size, _)| size);
            if count.checked_mul(size).is_none_or(|n| n > self.source().len().saturating_sub(pos)) {
                return Err(format!("the array at byte {p} claims {count} elements, more than the file holds"));
            }
        }
        // openusd's value-rep type is not nameable outside it: copy one and set its bits.
        let mut value_rep = self.crate_file.fields.first().ok_or("the file has no fields")?.value_rep;
        value_rep.0 = rep;
        caught(|| self.crate_file.value(value_rep))?.map_err(|e| chain(&e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::authoring::Scene;

    #[test]
    fn a_sample_table_reads_times_and_values_one_at_a_time_and_names_what_is_missing() {
        let mut scene = Scene::new();
        let tri = |z: f32| vec![[0.0, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z]];
        scene.mesh("/M", &[3], &[0, 1, 2], None, &[(2.0, tri(1.0)), (5.0, tri(3.0))]).unwrap();
        let bytes = crate::usdc::repair::write(scene.data()).unwrap();
        let mut file = UsdcSamples::in_memory(&bytes).unwrap();
        let table = file.table("/M.points").unwrap();
        assert_eq!(table.times, [2.0, 5.0]);
        let Value::Vec3fVec(last) = file.value(table.reps[1]).unwrap() else { panic!("a point3f[] sample") };
        assert_eq!(last[2].z, 3.0);
        assert_eq!(file.table("/M.faceVertexCounts").unwrap_err(), "/M.faceVertexCounts has no timeSamples");
        assert_eq!(file.table("/N.points").unwrap_err(), "no spec /N.points");
    }
}
