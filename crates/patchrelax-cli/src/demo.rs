//! `patchrelax demo` (placeholder).
use crate::CliResult;
use clap::Args;
use std::path::PathBuf;

/// Build and relax a demo scene.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(default_value = "demo-out")]
    pub dir: PathBuf,
}

pub fn run(_args: DemoArgs) -> CliResult {
    Err("not yet".into())
}
