//! Errors of the USD processor: every variant names the file, prim, attribute or time code at fault, so the
//! command line can print one line that tells the user what to fix.

use std::fmt;

/// A time code in messages: `12` rather than `12.0`, `12.5` when fractional, `default` for the default value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Time(pub Option<f64>);

impl fmt::Display for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            None => f.write_str("the default time"),
            Some(t) => write!(f, "time {t}"),
        }
    }
}

/// Why the processor refused its input or could not write its output.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input file is missing, unreadable or not a USD layer USD can parse.
    #[error("{file}: {reason}")]
    Open { file: String, reason: String },
    /// The stage opened but its composition failed (missing sublayer, reference or payload, cycles, …).
    #[error("{file}: composition error: {reason}")]
    Composition { file: String, reason: String },
    /// A prim-level problem: unknown prim, not a Mesh, under an instance, missing data, bad schema setting.
    #[error("{file}: {prim}: {reason}")]
    Prim { file: String, prim: String, reason: String },
    /// An attribute has a value of the wrong type or shape.
    #[error("{file}: {prim}.{attr}: {reason}")]
    Attribute { file: String, prim: String, attr: String, reason: String },
    /// The core relaxation refused the data of one prim; `at` says where (` at time 12`, ` (rest …)`, or empty).
    #[error("{file}: {prim}{at}: {source}")]
    Core {
        file: String,
        prim: String,
        at: String,
        #[source]
        source: Box<patchrelax::Error>,
    },
    /// No prim to relax: none named and no Mesh applies `PatchRelaxAPI` (advice: [`Advice::NameMeshes`]).
    #[error("{file}: no Mesh applies PatchRelaxAPI and no prim was named; meshes found: {found}")]
    NothingToRelax { file: String, found: String },
    /// The output, preview or report file cannot be written where asked.
    #[error("{path}: {reason}")]
    Output { path: String, reason: String },
    /// Contradictory or invalid options.
    #[error("{0}")]
    Usage(String),
    /// An error with advice for the front end to spell ([`Advice`]); shown as the error alone.
    #[error("{error}")]
    Advised { error: Box<Error>, advice: Advice },
}

/// What the user can change to get past an error, for a front end to spell in its own terms: the command line
/// names its flags, the USD plugin (usdview) shows the message alone. Library messages name no flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advice {
    /// Replace the existing destination ([`crate::Job::force`]).
    Replace,
    /// Name the meshes to relax ([`crate::Job::prims`]).
    NameMeshes,
    /// Give the mesh a rest prim, or another rest: a rest time, a rest attribute, the current frame.
    GiveRest,
    /// Name the rest attribute.
    NameRestAttr,
    /// Give one rest prim per mesh, in order ([`crate::Job::rest_prims`]).
    RestPerMesh,
    /// A chunked output's chunks hold at least one sample ([`crate::Job::chunk_frames`]).
    ChunkSize,
    /// Write the output unchunked.
    Unchunked,
    /// A single value clip ([`crate::Job::clip`]) needs a frame range ([`crate::Job::frames`]).
    ClipFrames,
    /// A chunked output stands alone: no frame range, single clip or keep-going.
    ChunkedAlone,
}

/// Result type of the USD processor.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// A prim-level error.
    pub fn prim(file: &str, prim: &str, reason: impl Into<String>) -> Self {
        Error::Prim { file: file.to_owned(), prim: prim.to_owned(), reason: reason.into() }
    }

    /// An attribute-level error.
    pub fn attribute(file: &str, prim: &str, attr: &str, reason: impl Into<String>) -> Self {
        Error::Attribute { file: file.to_owned(), prim: prim.to_owned(), attr: attr.to_owned(), reason: reason.into() }
    }

    /// A core error with its context.
    pub fn core(file: &str, prim: &str, at: impl Into<String>, source: patchrelax::Error) -> Self {
        Error::Core { file: file.to_owned(), prim: prim.to_owned(), at: at.into(), source: Box::new(source) }
    }

    /// This error with `advice` for the front end.
    pub fn advised(self, advice: Advice) -> Self {
        Error::Advised { error: Box::new(self), advice }
    }

    /// The advice the error carries, if any.
    pub fn advice(&self) -> Option<Advice> {
        match self {
            Error::Advised { advice, .. } => Some(*advice),
            Error::NothingToRelax { .. } => Some(Advice::NameMeshes),
            _ => None,
        }
    }

    /// The error without its advice.
    pub fn unadvised(&self) -> &Error {
        match self {
            Error::Advised { error, .. } => error.unadvised(),
            other => other,
        }
    }

    /// An output-side error.
    pub fn output(path: &std::path::Path, reason: impl Into<String>) -> Self {
        Error::Output { path: path.display().to_string(), reason: reason.into() }
    }
}

/// One line from an openusd error (an `anyhow` chain, printed `a: b: c` by the alternate format).
pub(crate) fn chain(err: &impl fmt::Display) -> String {
    format!("{err:#}").replace('\n', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advice_leaves_the_message_as_it_is_and_is_found_under_it() {
        let plain = Error::prim("in.usda", "/m", "layout \"restPrim\" but no rest prim");
        let advised = Error::prim("in.usda", "/m", "layout \"restPrim\" but no rest prim").advised(Advice::GiveRest);
        assert_eq!(advised.to_string(), plain.to_string());
        assert_eq!((advised.advice(), plain.advice()), (Some(Advice::GiveRest), None));
        assert!(matches!(advised.unadvised(), Error::Prim { .. }), "keep-going still sees a prim error");
        let nothing = Error::NothingToRelax { file: "in.usda".into(), found: "none".into() };
        assert_eq!(nothing.advice(), Some(Advice::NameMeshes));
        assert!(!nothing.to_string().contains("--"), "{nothing}");
    }
}
