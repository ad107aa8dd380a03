//! `patchrelax core`: one relaxation without USD, for independent checks. Input JSON:
//! `{"faceVertexCounts": [..], "faceVertexIndices": [..], "rest": [[x,y,z], ..], "pose": [[x,y,z], ..],
//! "settings": {..}}` (float32 points; `settings` uses the core's camelCase names, missing fields take the core
//! defaults, unknown ones are refused); output `{"points": [[x,y,z], ..]}` with the float32 results.

use crate::CliResult;
use clap::Args;
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
use patchrelax_usd::output::atomic::{Destinations, Staged};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  patchrelax core case.json -o result.json

case.json:
  {\"faceVertexCounts\": [4, 4, 4, 4], \"faceVertexIndices\": [0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7],
   \"rest\": [[0,0,0], [1,0,0], ...], \"pose\": [[0,0,0.1], ...],
   \"settings\": {\"iterations\": 20, \"alpha\": 1.0, \"surfaceBlend\": 0.0, \"step\": 0.5,
                \"pinBoundary\": false, \"rotationMode\": \"frames\", \"mask\": null}}";

/// Run the core relaxation on JSON input (no USD), writing the relaxed points as JSON.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct CoreArgs {
    /// Input JSON (topology, rest, pose, settings).
    pub input: PathBuf,
    /// Output JSON (`{"points": [[x, y, z], ...]}`).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Deserialize field `$name` of `$doc` (a macro so the CLI needs no direct serde dependency).
macro_rules! field {
    ($doc:expr, $name:literal, $file:expr) => {{
        let v = $doc.get($name).ok_or_else(|| format!("{}: missing field \"{}\"", $file, $name))?;
        serde_json::from_value(v.clone()).map_err(|e| format!("{}: field \"{}\": {e}", $file, $name))?
    }};
}

/// Refuse a key of the top level or of `settings` that nothing reads (a misspelt setting would silently take its
/// default): the known settings are the fields of the core's `RestSettings` and `Settings`, as serde names them.
fn check_keys(settings: &serde_json::Value, file: &str) -> CliResult {
    let known = |v: serde_json::Value| v.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>()).unwrap_or_default();
    let mut names = known(serde_json::to_value(RestSettings::default()).map_err(|e| e.to_string())?);
    names.extend(known(serde_json::to_value(Settings::default()).map_err(|e| e.to_string())?));
    let given = settings.as_object().ok_or_else(|| format!("{file}: field \"settings\": expected an object"))?;
    match given.keys().find(|k| !names.contains(k)) {
        Some(key) => Err(format!("{file}: unknown setting \"settings.{key}\" (known: {})", names.join(", "))),
        None => Ok(()),
    }
}

/// The top-level fields of the input.
const FIELDS: [&str; 5] = ["faceVertexCounts", "faceVertexIndices", "rest", "pose", "settings"];

pub fn run(args: CoreArgs) -> CliResult {
    let file = args.input.display().to_string();
    Destinations::new(&[&args.input]).add(&args.output, "output", &["json"]).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(&args.input).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{file}: not JSON: {e}"))?;
    if let Some(key) = doc.as_object().and_then(|o| o.keys().find(|k| !FIELDS.contains(&k.as_str()))) {
        return Err(format!("{file}: unknown field \"{key}\" (known: {})", FIELDS.join(", ")));
    }
    let counts: Vec<i32> = field!(doc, "faceVertexCounts", file);
    let indices: Vec<i32> = field!(doc, "faceVertexIndices", file);
    let rest: Vec<[f32; 3]> = field!(doc, "rest", file);
    let mut pose: Vec<[f32; 3]> = field!(doc, "pose", file);
    // One "settings" object: the rest settings (rotationMode, anchor, boundaryWeights) and the per-run ones.
    let (rest_settings, settings): (RestSettings, Settings) = match doc.get("settings") {
        None | Some(serde_json::Value::Null) => Default::default(),
        Some(given) => {
            check_keys(given, &file)?;
            (field!(doc, "settings", file), field!(doc, "settings", file))
        }
    };
    let stencils = Stencils::from_polygons(&counts, &indices, pose.len()).map_err(|e| format!("{file}: {e}"))?;
    let prepared = Rest::new(&stencils, &rest, &rest_settings).map_err(|e| format!("{file}: {e}"))?;
    relax(&stencils, &prepared, &mut pose, &settings).map_err(|e| format!("{file}: {e}"))?;
    let out = serde_json::to_vec(&serde_json::json!({ "points": pose })).map_err(|e| e.to_string())?;
    Staged::write(&args.output, |w| w.write_all(&out)).and_then(Staged::commit).map_err(|e| e.to_string())
}
