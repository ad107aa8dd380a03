//! Convert one USD layer (no composition) between formats with the writers `patchrelax relax` uses, so tests can
//! check them against Pixar's USD on any content: `.usda`/`.usdc` in, `.usdc`/`.usd` (openusd's crate writer
//! plus the verified repair, see `crate_repair.rs`) or `.usda` out.
//!
//! `cargo run --release -p patchrelax-usd --example usd_convert -- in.usda out.usdc`

use patchrelax_usd::openusd::sdf::{self, AbstractData};
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: usd_convert IN.(usda|usdc) OUT.(usdc|usd|usda)");
        return ExitCode::from(2);
    };
    match convert(input, Path::new(output)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("usd_convert: {e}");
            ExitCode::FAILURE
        }
    }
}

fn convert(input: &str, output: &Path) -> Result<(), String> {
    let data = if input.to_ascii_lowercase().ends_with(".usda") {
        patchrelax_usd::openusd::usda::read_file(input).map_err(|e| format!("{input}: {e:#}"))?
    } else {
        let read = patchrelax_usd::openusd::usdc::read_file(input).map_err(|e| format!("{input}: {e:#}"))?;
        copy(read.as_ref()).map_err(|e| format!("{input}: {e}"))?
    };
    patchrelax_usd::output::write::stage_layer(&data, output).and_then(|s| s.commit()).map_err(|e| e.to_string())
}

fn copy(from: &dyn AbstractData) -> Result<sdf::Data, String> {
    let mut data = sdf::Data::new();
    for path in from.spec_paths() {
        let ty = from.spec_type(&path).ok_or_else(|| format!("{path} has no spec type"))?;
        data.create_spec(path.clone(), ty);
        for name in from.list_fields(&path).unwrap_or_default() {
            let value = from.get_field(&path, &name).map_err(|e| format!("{path}.{name}: {e}"))?.into_owned();
            data.set_field(&path, &name, value);
        }
    }
    Ok(data)
}
