//! `patchrelax bench` (placeholder).
use crate::CliResult;
use clap::Args;

/// Benchmark.
#[derive(Args, Debug)]
pub struct BenchArgs {}

pub fn run(_args: BenchArgs) -> CliResult {
    Err("not yet".into())
}
