//! Positioned reads of a crate (`.usdc`) file's little-endian integers and recursive offsets, over a buffer or an
//! open file (read at positions, never whole): what the guard's structural check ([`super::guard`]), the
//! single-value reader ([`super::samples`]) and the writer's repair ([`super::repair`]) walk.

use super::R;
use std::borrow::Cow;
use std::os::unix::fs::FileExt;

/// The bytes of a crate file: a buffer, or a file of the given length read at positions.
#[derive(Clone, Copy)]
pub(crate) enum Source<'a> {
    Bytes(&'a [u8]),
    File(&'a std::fs::File, u64),
}

impl<'a> Source<'a> {
    /// The file's length in bytes.
    pub(crate) fn len(&self) -> u64 {
        match *self {
            Source::Bytes(b) => b.len() as u64,
            Source::File(_, len) => len,
        }
    }

    /// `n` bytes at `pos`, which must lie in the file.
    pub(crate) fn bytes(&self, pos: u64, n: u64) -> R<Cow<'a, [u8]>> {
        let end = pos.checked_add(n).filter(|&e| e <= self.len()).ok_or_else(|| format!("truncated at byte {pos}"))?;
        match *self {
            Source::Bytes(b) => Ok(Cow::Borrowed(&b[pos as usize..end as usize])),
            Source::File(f, _) => {
                let mut buf = vec![0u8; n as usize];
                f.read_exact_at(&mut buf, pos).map_err(|e| format!("cannot read bytes {pos}..{end}: {e}"))?;
                Ok(Cow::Owned(buf))
            }
        }
    }

    pub(crate) fn u8(&self, pos: u64) -> R<u8> {
        Ok(self.bytes(pos, 1)?[0])
    }

    pub(crate) fn u32(&self, pos: u64) -> R<u64> {
        Ok(u32::from_le_bytes(self.bytes(pos, 4)?[..].try_into().unwrap_or_default()) as u64)
    }

    pub(crate) fn u64(&self, pos: u64) -> R<u64> {
        Ok(u64::from_le_bytes(self.bytes(pos, 8)?[..].try_into().unwrap_or_default()))
    }

    /// A recursive offset (an i64 relative to its own position) at `pos`: the position it points to, which must
    /// lie in the file.
    pub(crate) fn jump(&self, pos: u64) -> R<u64> {
        let off = self.u64(pos)? as i64;
        let to = (pos as i64).checked_add(off).filter(|&t| t >= 0 && (t as u64) < self.len());
        to.map(|t| t as u64).ok_or_else(|| format!("offset at byte {pos} points outside the file"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffer_and_file_read_the_same_and_refuse_the_same() {
        let mut bytes = vec![0u8; 32];
        bytes[8..16].copy_from_slice(&8i64.to_le_bytes()); // at 8: → 16
        bytes[16..24].copy_from_slice(&(-24i64).to_le_bytes()); // at 16: → -8
        bytes[24..32].copy_from_slice(&100i64.to_le_bytes()); // at 24: → 124 (past the end)
        let path = std::env::temp_dir().join(format!("patchrelax-crate-bytes-{}", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        for s in [Source::Bytes(&bytes), Source::File(&file, 32)] {
            assert_eq!(s.len(), 32);
            assert_eq!(s.jump(8), Ok(16));
            assert_eq!(s.u32(8), Ok(8));
            assert_eq!(s.jump(16).unwrap_err(), "offset at byte 16 points outside the file");
            assert_eq!(s.jump(24).unwrap_err(), "offset at byte 24 points outside the file");
            assert_eq!(s.u64(25).unwrap_err(), "truncated at byte 25");
            assert_eq!(s.u8(31), Ok(0));
        }
        std::fs::remove_file(&path).unwrap();
    }
}
