//! The crate (`.usdc`) file format, as far as the processor needs to know it beyond openusd's reader and writer:
//!
//! | file | concept |
//! |---|---|
//! | [`types`] | value types and value-rep bits (Pixar's `Usd_CrateFile::TypeEnum`) |
//! | [`bytes`] | positioned reads of the file's integers and recursive offsets |
//! | [`guard`] | checks of crafted or corrupt files before openusd decodes them; hollow reads |
//! | [`samples`] | single-value reads: one time sample at a time |
//! | [`repair`] | openusd 0.6.0's crate writer plus the repair of its two defects, verified |
//!
//! Errors inside the format code are one-line reasons ([`R`]); the callers put them in context (file, prim).

pub(crate) mod bytes;
pub mod guard;
pub mod repair;
pub mod samples;
pub mod types;

/// The result of the format code: a one-line reason on failure (naming the byte offset when there is one).
pub type R<T = ()> = Result<T, String>;
