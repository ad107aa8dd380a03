//! `patchrelax info`: the meshes of a stage, their point counts and time samples, and the PatchRelaxAPI settings a
//! relax run would use.

use crate::CliResult;
use clap::Args;
use patchrelax_usd::info::{MeshInfo, StageInfo};
use patchrelax_usd::input::read::LayerMetadata;
use patchrelax_usd::{Layout, PrimSettings};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  patchrelax info shot.usda
  patchrelax info asset.usdz --json";

/// Show the meshes of a stage, their time samples and PatchRelaxAPI settings.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct InfoArgs {
    /// Input stage (.usda, .usdc, .usd, .usdz).
    pub input: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: InfoArgs) -> CliResult {
    let info = patchrelax_usd::info::info(&args.input).map_err(|e| e.to_string())?;
    if args.json {
        let text = serde_json::to_string_pretty(&to_json(&info)).map_err(|e| e.to_string())?;
        println!("{text}");
    } else {
        print!("{}", to_text(&info));
    }
    Ok(())
}

fn num(x: f64) -> String {
    format!("{x}")
}

fn times_text(times: &[f64]) -> String {
    match times.len() {
        0 => "no time samples (default value)".to_owned(),
        n if n <= 12 => format!(
            "{n} time sample{}: {}",
            if n == 1 { "" } else { "s" },
            times.iter().map(|t| num(*t)).collect::<Vec<_>>().join(", ")
        ),
        n => format!(
            "{n} time samples: {}, {}, … {}, {}",
            num(times[0]),
            num(times[1]),
            num(times[n - 2]),
            num(times[n - 1])
        ),
    }
}

fn metadata_text(m: &LayerMetadata) -> String {
    let mut parts = Vec::new();
    let mut add = |k: &str, v: Option<String>| {
        if let Some(v) = v {
            parts.push(format!("{k} {v}"));
        }
    };
    add("timeCodesPerSecond", m.time_codes_per_second.map(num));
    add("framesPerSecond", m.frames_per_second.map(num));
    add("startTimeCode", m.start_time_code.map(num));
    add("endTimeCode", m.end_time_code.map(num));
    add("upAxis", m.up_axis.clone());
    add("metersPerUnit", m.meters_per_unit.map(num));
    add("defaultPrim", m.default_prim.clone());
    if parts.is_empty() { "no layer metadata".to_owned() } else { parts.join(", ") }
}

fn mesh_text(m: &MeshInfo) -> String {
    let mut s = format!("  {}", m.path);
    if m.has_api {
        s.push_str("  [PatchRelaxAPI]");
    }
    s.push('\n');
    let points = match &m.points {
        Ok(n) => format!("{n} points"),
        Err(e) => format!("points unreadable ({e})"),
    };
    let faces = match &m.faces {
        Ok(n) => format!("{n} faces"),
        Err(e) => format!("topology unreadable ({e})"),
    };
    s.push_str(&format!("      {points}, {faces}, {}\n", times_text(&m.times)));
    match &m.skinned {
        None => {}
        Some(Err(e)) => s.push_str(&format!("      skinned, binding invalid: {e}\n")),
        Some(Ok(k)) => s.push_str(&format!(
            "      skinned by {} (SkelRoot {}), posed by {} at {}\n",
            k.skeleton,
            k.skel_root,
            k.animation.as_deref().unwrap_or("no animation"),
            times_text(&k.times)
        )),
    }
    if let Some(instance) = &m.instance {
        s.push_str(&format!("      under instance {instance}: cannot be relaxed in place\n"));
    }
    match &m.settings {
        None => {}
        Some(Err(e)) => s.push_str(&format!("      settings invalid: {e}\n")),
        Some(Ok(p)) => {
            s.push_str(&settings_text(p));
            if let Some(e) = &m.rest_error {
                let e = crate::advice::spelled(e.clone(), m.rest_advice);
                s.push_str(&format!("      rest refused (relax would fail): {e}\n"));
            }
        }
    }
    s
}

/// The rows of the settings table that name the rest source, shown together on the layout line.
const REST_ROWS: [&str; 4] = ["layout", "restPrim", "restTime", "restAttr"];

/// A prim's settings, every row of the settings table that `info` shows (the core's ones at their effective value,
/// the mode's defaults resolved): the layout line, then the others six to a line.
fn settings_text(p: &PrimSettings) -> String {
    use patchrelax::settings::table::{self, TABLE, Value, front};
    let rest = match p.layout {
        Layout::Current => "current frame".to_owned(),
        Layout::RestPrim => match &p.rest_prim {
            Some(r) => format!("prim {r}{}", p.rest_time.map(|t| format!(" at time {t}")).unwrap_or_default()),
            None => "prim (no patchRelax:restPrim target!)".to_owned(),
        },
        Layout::RestTime => match p.rest_time {
            Some(t) => format!("points at time {t}"),
            None => "points at the earliest sample".to_owned(),
        },
        Layout::RestAttr => format!("attribute {}", p.rest_attr),
    };
    let mut s = format!("      layout {} (rest: {rest})\n", p.layout.token());
    let (core, rest) = (p.core(), p.rest());
    let own = p.values();
    let shown: Vec<String> = TABLE
        .iter()
        .filter(|r| r.in_front(front::INFO) && !REST_ROWS.contains(&r.name))
        .map(|row| {
            let value = table::get(&rest, &core, row.name)
                .or_else(|| own.iter().find(|(n, _)| *n == row.name).map(|(_, v)| v.clone()));
            let off = row.range.contains("0 = off");
            let text = match value {
                None => "?".to_owned(),
                Some(Value::Count(0)) | Some(Value::Number(0.0)) if off => "off".to_owned(),
                Some(Value::Count(n)) => n.to_string(),
                Some(Value::Number(x)) => num(x),
                Some(Value::Bool(b)) => b.to_string(),
                Some(Value::Name(n)) => n.to_owned(),
                Some(Value::Text(t)) if t.is_empty() => "none".to_owned(),
                Some(Value::Text(t)) => t,
            };
            format!("{} {text}", row.name)
        })
        .collect();
    for line in shown.chunks(6) {
        s.push_str(&format!("      {}\n", line.join(", ")));
    }
    s
}

fn to_text(info: &StageInfo) -> String {
    let mut s = format!("{}\n  {}\n", info.file, metadata_text(&info.metadata));
    let with_api = info.meshes.iter().filter(|m| m.has_api).count();
    s.push_str(&format!("meshes: {} ({with_api} with PatchRelaxAPI)\n", info.meshes.len()));
    for m in &info.meshes {
        s.push_str(&mesh_text(m));
    }
    if !info.skeletons.is_empty() || !info.animations.is_empty() {
        s.push_str(&format!("skeletons: {}\n", info.skeletons.len()));
        for k in &info.skeletons {
            let anim = k.animation.as_deref().map_or("no animation source".to_owned(), |a| format!("animation {a}"));
            s.push_str(&format!("  {}  {} joints, {anim}\n", k.path, k.joints));
        }
        s.push_str(&format!("animations: {}\n", info.animations.len()));
        for a in &info.animations {
            s.push_str(&format!(
                "  {}  {} joints, {} blend shapes, {}\n",
                a.path,
                a.joints,
                a.blend_shapes,
                times_text(&a.times)
            ));
        }
    }
    s
}

fn to_json(info: &StageInfo) -> serde_json::Value {
    let m = &info.metadata;
    let meshes: Vec<serde_json::Value> = info
        .meshes
        .iter()
        .map(|x| {
            serde_json::json!({
                "path": x.path,
                "patchRelaxAPI": x.has_api,
                "instance": x.instance,
                "points": x.points.as_ref().ok(),
                "faces": x.faces.as_ref().ok(),
                "timeSamples": x.times,
                "settings": x.settings.as_ref().and_then(|s| s.as_ref().ok()),
                "settingsError": x.settings.as_ref().and_then(|s| s.as_ref().err()),
                "restError": x.rest_error,
                "skinned": x.skinned.as_ref().and_then(|s| s.as_ref().ok()).map(|k| serde_json::json!({
                    "skelRoot": k.skel_root,
                    "skeleton": k.skeleton,
                    "animation": k.animation,
                    "timeSamples": k.times,
                })),
                "skinnedError": x.skinned.as_ref().and_then(|s| s.as_ref().err()),
            })
        })
        .collect();
    serde_json::json!({
        "file": info.file,
        "metadata": {
            "timeCodesPerSecond": m.time_codes_per_second,
            "framesPerSecond": m.frames_per_second,
            "startTimeCode": m.start_time_code,
            "endTimeCode": m.end_time_code,
            "upAxis": m.up_axis,
            "metersPerUnit": m.meters_per_unit,
            "defaultPrim": m.default_prim,
        },
        "meshes": meshes,
        "skeletons": info.skeletons.iter().map(|k| serde_json::json!({
            "path": k.path, "joints": k.joints, "animation": k.animation,
        })).collect::<Vec<_>>(),
        "animations": info.animations.iter().map(|a| serde_json::json!({
            "path": a.path, "joints": a.joints, "blendShapes": a.blend_shapes, "timeSamples": a.times,
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use patchrelax::settings::table::{TABLE, front};

    #[test]
    fn info_shows_every_setting_of_the_table() {
        let text = settings_text(&PrimSettings::default());
        for row in TABLE.iter().filter(|r| r.in_front(front::INFO) && !REST_ROWS.contains(&r.name)) {
            assert!(text.contains(&format!("{} ", row.name)), "info lacks {}:\n{text}", row.name);
        }
        assert!(text.contains("layout restPrim (rest: prim (no patchRelax:restPrim target!))"), "{text}");
        assert!(text.contains("tolerance 0.001") && text.contains("maxFaceTurn off"), "{text}");
        assert!(text.contains("rotationSmoothing true") && text.contains("maskPrimvar none"), "{text}");
    }
}
