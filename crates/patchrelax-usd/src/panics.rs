//! Panics of the USD reader turned into errors: openusd reads values lazily and may panic on inconsistent data
//! (an index out of range) anywhere a job touches the stage, so reads run inside [`contain`] / [`caught`], and a
//! program that reports them as one-line errors installs [`quiet_panics`].

use std::panic::{self, AssertUnwindSafe};
use std::sync::Mutex;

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
            ("/home/ci/checkout/crates/patchrelax-usd/src/input/read.rs", "patchrelax-usd/src/input/read.rs"),
            ("crates/patchrelax-usd/src/read.rs", "crates/patchrelax-usd/src/read.rs"),
        ];
        for (file, shown) in cases {
            assert_eq!(source_name(file), shown, "{file}");
        }
    }
}
