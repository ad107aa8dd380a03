//! What the output records about the run: its `customLayerData` provenance (tool, version, input, command line
//! quoted for a shell, frames, UTC time, each mesh's settings) and the preview's time range.

use crate::error::Result;
use crate::input::read::{Input, LayerMetadata};
use crate::output::report::PrimReport;
use crate::output::write;
use openusd::sdf::Value;
use std::path::Path;

use super::Job;

/// The preview's layer metadata: the input root layer's, and, when it authors no time range (a small layer that
/// sublayers the shot and applies the schema), the range of the relaxed and copied samples, so usdview plays them.
pub(super) fn preview_metadata(meta: &LayerMetadata, prims: &[PrimReport]) -> LayerMetadata {
    let mut out = meta.clone();
    if meta.start_time_code.is_none() && meta.end_time_code.is_none() {
        let times = prims.iter().flat_map(|p| p.frames.iter().flatten().chain(&p.copied_frames)).copied();
        let (lo, hi) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)));
        if lo <= hi {
            (out.start_time_code, out.end_time_code) = (Some(lo), Some(hi));
        }
    }
    out
}

pub(super) fn frames_label(job: &Job) -> String {
    match (job.frames, job.chunk_frames) {
        (Some((a, b)), _) => format!("{a}:{b}"),
        (None, Some(n)) => format!("all (value clips of {n} samples)"),
        (None, None) => "all".to_owned(),
    }
}

/// The output's `customLayerData`: the input root layer's own entries, and
/// `patchRelax = { tool, version, input, inputLayer, commandLine, frames, time, prims = { "/path" = { settings…,
/// rest } } }` — the provenance of the run (the input layer as given, the command line, the frame range, the UTC
/// time) and each mesh's settings.
pub(super) fn custom_layer_data(input: &Input, prims: &[PrimReport], job: &Job, frames: &str) -> Result<Value> {
    let per_prim = prims.iter().map(|p| {
        let mut settings = serde_json::to_value(&p.settings).unwrap_or_default();
        if let Some(obj) = settings.as_object_mut() {
            obj.insert("rest".into(), serde_json::Value::String(p.rest.clone()));
        }
        (p.path.clone(), write::from_json(&settings).unwrap_or_else(|| write::dictionary([])))
    });
    let frames = frames.to_owned();
    let mut ours = vec![
        ("tool".to_owned(), Value::String("patchrelax".into())),
        ("version".to_owned(), Value::String(env!("CARGO_PKG_VERSION").into())),
        ("input".to_owned(), Value::String(input_name(&input.path))),
        ("inputLayer".to_owned(), Value::String(job.input.display().to_string())),
        ("frames".to_owned(), Value::String(frames)),
        ("time".to_owned(), Value::String(utc_now())),
        ("prims".to_owned(), write::dictionary(per_prim)),
    ];
    if !job.command_line.is_empty() {
        ours.push(("commandLine".to_owned(), Value::String(shell_words(&job.command_line))));
    }
    let mut all = match input.custom_layer_data()? {
        Some(Value::Dictionary(d)) => d,
        _ => Default::default(),
    };
    all.insert("patchRelax".to_owned(), write::dictionary(ours));
    Ok(Value::Dictionary(all))
}

/// Words joined with spaces, each quoted when it needs to be for a POSIX shell.
pub fn shell_words(words: &[String]) -> String {
    let quote = |w: &String| {
        let plain = !w.is_empty() && w.chars().all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
        if plain { w.clone() } else { format!("'{}'", w.replace('\'', "'\\''")) }
    };
    words.iter().map(quote).collect::<Vec<_>>().join(" ")
}

/// The current UTC time as ISO 8601 (`2026-12-15T14:30:00Z`), from the system clock (days to a civil date by
/// Hinnant's algorithm; no time-zone data needed).
pub(super) fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    iso8601(secs)
}

pub(super) fn iso8601(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

pub(super) fn input_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_times_are_iso_8601() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso8601(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(iso8601(1_797_345_000), "2026-12-15T14:30:00Z");
        assert_eq!(iso8601(-86_400), "1969-12-31T00:00:00Z");
    }

    #[test]
    fn command_lines_are_quoted_for_a_shell() {
        let words = ["patchrelax", "relax", "my shot.usda", "-o", "it's.usdc", "--frames", "1:5"].map(String::from);
        assert_eq!(shell_words(&words), "patchrelax relax 'my shot.usda' -o 'it'\\''s.usdc' --frames 1:5");
    }
}
