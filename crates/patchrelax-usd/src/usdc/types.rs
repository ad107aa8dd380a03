//! The crate format's value types and value-rep bits, as Pixar's `Usd_CrateFile` defines them
//! (`crateDataTypes.h`, `crateFile.h`): the one table the guard, the per-sample reader and the repair share.
//!
//! A value rep is a u64: bit 63 array, bit 62 inlined (the value is in the low 48 bits), bit 61 compressed,
//! bits 48..56 the type, bits 0..48 the payload (an offset into the file, or the inlined value).

/// First bytes of a crate file.
pub const MAGIC: &[u8] = b"PXR-USDC";

// Value types (Pixar's `Usd_CrateFile::TypeEnum`), those this crate names.
pub const BOOL: u64 = 1;
pub const UCHAR: u64 = 2;
pub const INT: u64 = 3;
pub const UINT: u64 = 4;
pub const INT64: u64 = 5;
pub const UINT64: u64 = 6;
pub const HALF: u64 = 7;
pub const FLOAT: u64 = 8;
pub const DOUBLE: u64 = 9;
pub const STRING: u64 = 10;
pub const TOKEN: u64 = 11;
pub const ASSET_PATH: u64 = 12;
pub const MATRIX2D: u64 = 13;
pub const MATRIX3D: u64 = 14;
pub const MATRIX4D: u64 = 15;
pub const QUATD: u64 = 16;
pub const QUATF: u64 = 17;
pub const QUATH: u64 = 18;
pub const VEC2D: u64 = 19;
pub const VEC2F: u64 = 20;
pub const VEC2H: u64 = 21;
pub const VEC2I: u64 = 22;
pub const VEC3D: u64 = 23;
pub const VEC3F: u64 = 24;
pub const VEC3H: u64 = 25;
pub const VEC3I: u64 = 26;
pub const VEC4D: u64 = 27;
pub const VEC4F: u64 = 28;
pub const VEC4H: u64 = 29;
pub const VEC4I: u64 = 30;
pub const DICTIONARY: u64 = 31;
pub const TOKEN_LIST_OP: u64 = 32;
pub const STRING_LIST_OP: u64 = 33;
pub const PATH_LIST_OP: u64 = 34;
pub const REFERENCE_LIST_OP: u64 = 35;
pub const INT_LIST_OP: u64 = 36;
pub const INT64_LIST_OP: u64 = 37;
pub const UINT_LIST_OP: u64 = 38;
pub const UINT64_LIST_OP: u64 = 39;
pub const PATH_VECTOR: u64 = 40;
pub const TOKEN_VECTOR: u64 = 41;
pub const VARIANT_SELECTION_MAP: u64 = 45;
pub const TIME_SAMPLES: u64 = 46;
pub const DOUBLE_VECTOR: u64 = 48;
pub const LAYER_OFFSET_VECTOR: u64 = 49;
pub const STRING_VECTOR: u64 = 50;
pub const UNREGISTERED_VALUE_LIST_OP: u64 = 54;
pub const PAYLOAD_LIST_OP: u64 = 55;
pub const TIME_CODE: u64 = 56;
pub const PATH_EXPRESSION: u64 = 57;
pub const RELOCATES: u64 = 58;

/// The 3-vector array types (`Vec3d`, `Vec3f`, `Vec3h`): `points` samples, what a hollow read leaves out.
pub const VEC3_ARRAYS: [u64; 3] = [VEC3D, VEC3F, VEC3H];

// Value rep bits.
pub const ARRAY_BIT: u64 = 1 << 63;
pub const INLINED_BIT: u64 = 1 << 62;
pub const COMPRESSED_BIT: u64 = 1 << 61;
pub const PAYLOAD: u64 = (1 << 48) - 1;
pub const TYPE_MASK: u64 = 0xFF << 48;

/// The type of a value rep.
pub fn ty(rep: u64) -> u64 {
    (rep >> 48) & 0xFF
}

/// `rep` with its type replaced by `t`.
pub fn with_type(rep: u64, t: u64) -> u64 {
    (rep & !TYPE_MASK) | (t << 48)
}

/// The payload of a value rep: a file offset, or an inlined value.
pub fn payload(rep: u64) -> u64 {
    rep & PAYLOAD
}

pub fn is_array(rep: u64) -> bool {
    rep & ARRAY_BIT != 0
}

pub fn is_inlined(rep: u64) -> bool {
    rep & INLINED_BIT != 0
}

pub fn is_compressed(rep: u64) -> bool {
    rep & COMPRESSED_BIT != 0
}

/// Whether `rep` is an array of ints (int, uint, int64, uint64).
pub fn is_int_array(rep: u64) -> bool {
    is_array(rep) && (INT..=UINT64).contains(&ty(rep))
}

/// Element sizes of the array types the reader allocates `count × size` bytes for, and whether it may store them
/// integer-compressed (`Some(true)` ints, `Some(false)` floats, `None` never).
pub fn element(ty: u64) -> Option<(u64, Option<bool>)> {
    Some(match ty {
        BOOL | UCHAR => (1, None),
        INT | UINT => (4, Some(true)),
        INT64 | UINT64 => (8, Some(true)),
        HALF => (2, Some(false)),
        FLOAT => (4, Some(false)),
        DOUBLE | DOUBLE_VECTOR | TIME_CODE => (8, Some(false)),
        TOKEN => (4, None),
        MATRIX2D => (32, None),
        MATRIX3D => (72, None),
        MATRIX4D => (128, None),
        QUATD => (32, None),
        QUATF => (16, None),
        QUATH => (8, None),
        VEC2D => (16, None),
        VEC2F => (8, None),
        VEC2H => (4, None),
        VEC2I => (8, None),
        VEC3D => (24, None),
        VEC3F => (12, None),
        VEC3H => (6, None),
        VEC3I => (12, None),
        VEC4D => (32, None),
        VEC4F => (16, None),
        VEC4H => (8, None),
        VEC4I => (16, None),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_sizes_are_the_types_byte_sizes() {
        // A matrix or vector of n doubles is 8n bytes, of floats 4n, of halves 2n.
        for (t, n, bytes) in [(MATRIX4D, 16, 8), (MATRIX3D, 9, 8), (VEC3D, 3, 8), (VEC3F, 3, 4), (VEC3H, 3, 2)] {
            assert_eq!(element(t).map(|e| e.0), Some(n * bytes), "type {t}");
        }
        assert_eq!(element(STRING), None, "strings are stored as indices, not as array elements");
    }

    #[test]
    fn rep_bits_round_trip() {
        let rep = ARRAY_BIT | COMPRESSED_BIT | (INT64 << 48) | 1234;
        assert!(is_array(rep) && is_compressed(rep) && !is_inlined(rep) && is_int_array(rep));
        assert_eq!((ty(rep), payload(rep)), (INT64, 1234));
        assert_eq!(ty(with_type(rep, TOKEN_VECTOR)), TOKEN_VECTOR);
        assert_eq!(payload(with_type(rep, TOKEN_VECTOR)), 1234);
    }
}
