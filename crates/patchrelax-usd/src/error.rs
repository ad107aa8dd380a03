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
    /// No prim to relax: no `--prim` given and no Mesh applies `PatchRelaxAPI`.
    #[error("{file}: no Mesh applies PatchRelaxAPI and no --prim was given; meshes found: {found}")]
    NothingToRelax { file: String, found: String },
    /// The output, preview or report file cannot be written where asked.
    #[error("{path}: {reason}")]
    Output { path: String, reason: String },
    /// Contradictory or invalid options.
    #[error("{0}")]
    Usage(String),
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

    /// An output-side error.
    pub fn output(path: &std::path::Path, reason: impl Into<String>) -> Self {
        Error::Output { path: path.display().to_string(), reason: reason.into() }
    }
}

/// One line from an openusd error (an `anyhow` chain, printed `a: b: c` by the alternate format).
pub(crate) fn chain(err: &impl fmt::Display) -> String {
    format!("{err:#}").replace('\n', " ")
}
