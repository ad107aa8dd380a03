//! Reference relaxation for the bridge tests: `reference IN.json -o OUT.json`, the same contract as
//! `patchrelax core` (float32 points; settings in the core's camelCase names) but calling the core directly,
//! so the C++ and Python bridge tests have a Rust-side answer even where the CLI is not built.

use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, input, flag, output] = &args[..] else {
        return Err("usage: reference IN.json -o OUT.json".into());
    };
    if flag != "-o" {
        return Err("usage: reference IN.json -o OUT.json".into());
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(input)?)?;
    let field = |name: &str| doc.get(name).cloned().ok_or_else(|| format!("{input}: missing field {name:?}"));
    let counts: Vec<i32> = serde_json::from_value(field("faceVertexCounts")?)?;
    let indices: Vec<i32> = serde_json::from_value(field("faceVertexIndices")?)?;
    let rest: Vec<[f32; 3]> = serde_json::from_value(field("rest")?)?;
    let mut pose: Vec<[f32; 3]> = serde_json::from_value(field("pose")?)?;
    let (rest_settings, settings): (RestSettings, Settings) = match doc.get("settings") {
        None | Some(serde_json::Value::Null) => Default::default(),
        Some(s) => (serde_json::from_value(s.clone())?, serde_json::from_value(s.clone())?),
    };
    let stencils = Stencils::from_polygons(&counts, &indices, pose.len())?;
    let prepared = Rest::new(&stencils, &rest, &rest_settings)?;
    relax(&stencils, &prepared, &mut pose, &settings)?;
    std::fs::write(output, serde_json::to_vec(&serde_json::json!({ "points": pose }))?)?;
    Ok(())
}
