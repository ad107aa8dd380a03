//! Records the git commit the binary is built from as `PATCHRELAX_GIT_COMMIT` (empty when unknown: no git, not a
//! checkout, e.g. a source tarball), for `patchrelax --version`. Never fails the build.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    (out.status.success() && !text.trim().is_empty()).then(|| text.trim().to_owned())
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let commit = git(&["rev-parse", "--short", "HEAD"]).unwrap_or_default();
    println!("cargo:rustc-env=PATCHRELAX_GIT_COMMIT={commit}");
    // Rebuild when HEAD moves: HEAD itself (a branch switch), the branch's ref file (a commit) and packed-refs.
    // `--git-path` resolves them in worktrees too. Only existing files: cargo reruns on a missing one every time.
    let mut watch = vec!["HEAD".to_owned(), "packed-refs".to_owned()];
    watch.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for name in watch {
        if let Some(path) = git(&["rev-parse", "--path-format=absolute", "--git-path", &name]).map(PathBuf::from)
            && path.is_file()
        {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
}
