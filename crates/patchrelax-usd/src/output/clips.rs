//! Chunked output as USD **value clips**: the shot's frames are cut into chunks of N stage time samples, each
//! chunk's relaxed samples go into their own clip layer, and a small top layer names the clips so that USD
//! composes them back into one animation.
//!
//! Frames relax independently (each from its own input pose), so a clip holds exactly the samples a single run
//! would write for its chunk, and the composed value equals the single run's at *every* stage time: between two
//! samples in different clips USD interpolates across the seam (a clip set's bracketing samples are taken over
//! all its clips; `tests/python/test_clips.py` checks this bit for bit, between samples too). The top layer's
//! `clips` metadata on each relaxed prim gives
//!
//! - `assetPaths`: the clips holding that prim, relative to the top layer (`./STEM.clips/STEM.FIRST-LAST.usdc`),
//! - `active`: `(t, i)` with t the prim's first sample in clip i, so a clip is active from its own first sample to
//!   the next clip's (the first clip also before, the last also after, as USD extends them),
//! - `times`: `(t, t)` for every sample of the prim (clip times are stage times),
//! - `primPath` (the prim's own path) and `manifestAssetPath` (a layer declaring the clip-valued attributes).
//!
//! The top layer also carries what is not sampled: the attributes' declarations (type, `interpolation`), blocked
//! normals and indices, the layer metadata and `customLayerData`. [`assemble`] writes it after checking every clip
//! exists, opens and holds every expected time sample; a missing or bad chunk is named and nothing is written.
//! [`ClipPlan`] is the plan a chunked run or a farm job follows (`plan.json` of `patchrelax farm plan`).

use crate::error::{Advice, Error, Result};
use crate::input::read::{self, LayerMetadata};
use crate::output::atomic::{self, Staged};
use crate::output::write::{self, new_layer};
use openusd::gf;
use openusd::sdf::{self, AbstractData, FieldKey, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What a chunked output is made of: which prims, their sample times, the chunks and where everything goes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ClipPlan {
    /// The input stage.
    pub input: PathBuf,
    /// The top layer (`.usda`).
    pub output: PathBuf,
    /// Stage time samples per chunk.
    pub chunk_frames: usize,
    /// The relaxed prims and their `points` sample times.
    pub prims: Vec<PlanPrim>,
    /// The chunks in time order.
    pub chunks: Vec<Chunk>,
    /// The command that made the plan (recorded in the top layer's `customLayerData`).
    #[serde(default)]
    pub command_line: Vec<String>,
    /// A preview root layer to write with the top layer (`farm plan --preview`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preview: Option<PathBuf>,
}

/// One relaxed prim of a plan.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanPrim {
    pub path: String,
    /// Stage times of its `points` samples, ascending.
    pub times: Vec<f64>,
}

/// One chunk: the closed range of stage times it relaxes and its clip file's name (in the clip folder).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Chunk {
    pub first: f64,
    pub last: f64,
    pub file: String,
}

/// The clip folder of a top layer: `DIR/STEM.clips` for `DIR/STEM.usda`.
pub fn clip_folder(output: &Path) -> PathBuf {
    atomic::folder(output).join(format!("{}.clips", stem(output)))
}

fn stem(output: &Path) -> String {
    output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into())
}

/// The manifest's file name in the clip folder.
pub fn manifest_name(output: &Path) -> String {
    format!("{}.manifest.usda", stem(output))
}

/// Check a chunk size and a top layer path for a chunked output.
pub fn check_request(output: &Path, chunk_frames: usize) -> Result<()> {
    if chunk_frames == 0 {
        return Err(Error::Usage("a chunked output needs at least 1 stage time sample per chunk".into())
            .advised(Advice::ChunkSize));
    }
    atomic::check_extension(output, "top layer of a chunked output", &["usda"])
}

impl ClipPlan {
    /// Cut the union of the prims' sample times into chunks of `chunk_frames` samples.
    pub fn new(input: &Path, output: &Path, chunk_frames: usize, prims: Vec<PlanPrim>) -> Result<ClipPlan> {
        check_request(output, chunk_frames)?;
        if let Some(p) = prims.iter().find(|p| p.times.is_empty()) {
            return Err(Error::prim(
                &input.display().to_string(),
                &p.path,
                "points has no time samples: a chunked output cuts samples into clips; write it unchunked",
            )
            .advised(Advice::Unchunked));
        }
        let mut all: Vec<f64> = prims.iter().flat_map(|p| p.times.iter().copied()).collect();
        all.sort_by(f64::total_cmp);
        all.dedup();
        let stem = stem(output);
        let chunks = all
            .chunks(chunk_frames)
            .map(|c| {
                let (first, last) = (c[0], c[c.len() - 1]);
                Chunk { first, last, file: format!("{stem}.{first}-{last}.usdc") }
            })
            .collect();
        Ok(ClipPlan {
            input: input.to_owned(),
            output: output.to_owned(),
            chunk_frames,
            prims,
            chunks,
            command_line: Vec::new(),
            preview: None,
        })
    }

    /// The clip folder ([`clip_folder`] of the output).
    pub fn folder(&self) -> PathBuf {
        clip_folder(&self.output)
    }
}

/// The samples of `times` a clip of the closed range `first..=last` holds (empty when none lies in it).
pub fn clip_times(times: &[f64], first: f64, last: f64) -> Vec<f64> {
    times.iter().copied().filter(|t| (first..=last).contains(t)).collect()
}

/// An attribute of a relaxed prim as the clips hold it.
#[derive(Debug, Clone)]
struct AttrDecl {
    name: String,
    type_name: String,
    interpolation: Option<String>,
    /// Not sampled in the clips: blocked (normals of unknown interpolation, their indices).
    blocked: bool,
}

/// Check every clip of `plan` in `folder` and stage the top layer at `plan.output` and the manifest in `folder`.
/// `custom` replaces the first clip's `customLayerData` when given. Fails naming the first missing or bad chunk.
pub fn assemble(plan: &ClipPlan, folder: &Path, custom: Option<Value>) -> Result<Vec<Staged>> {
    let rel = format!("./{}", folder_name(plan));
    let mut decls: Vec<Option<Vec<AttrDecl>>> = vec![None; plan.prims.len()];
    // Skinned meshes: their clips block `skel:skeleton`, which clips cannot carry (only attribute values), so the
    // top layer authors the block.
    let mut unbind = vec![false; plan.prims.len()];
    let mut first_meta = None;
    let mut seen = HashMap::new();
    for (k, chunk) in plan.chunks.iter().enumerate() {
        let path = folder.join(&chunk.file);
        let name = format!("{rel}/{}", chunk.file);
        let bad = |reason: String| {
            Error::output(
                &plan.output,
                format!("chunk {k} (frames {}:{}) {name}: {reason}; nothing written", chunk.first, chunk.last),
            )
        };
        if !path.is_file() {
            return Err(bad("is missing (rerun its task)".into()));
        }
        let clip = read::open(&path).map_err(|e| bad(format!("cannot be read ({e})")))?;
        let clip_check = crate::panics::contain(&name, || -> Result<()> {
            for (i, prim) in plan.prims.iter().enumerate() {
                let expected = clip_times(&prim.times, chunk.first, chunk.last);
                if expected.is_empty() {
                    continue;
                }
                let p = clip.prim(&prim.path).map_err(|e| Error::Usage(format!("{e}")))?;
                let found = prim_decls(&clip, &p)?;
                let rel = p.relationship(crate::input::skel::SKELETON_REL);
                unbind[i] |= rel.has_authored_targets().map_err(|e| clip.attr_err(&prim.path, "skel:skeleton", &e))?;
                for d in found.iter().filter(|d| !d.blocked) {
                    let got = clip.sample_times(&p, &d.name)?;
                    if got != expected {
                        let missing = expected.iter().find(|t| !got.contains(t));
                        return Err(Error::Usage(match missing {
                            Some(t) => format!("{}.{} has no sample at time {t}", prim.path, d.name),
                            None => format!("{}.{} has samples outside the chunk", prim.path, d.name),
                        }));
                    }
                }
                match &decls[i] {
                    None => decls[i] = Some(found),
                    Some(d) => {
                        let names = |v: &[AttrDecl]| v.iter().map(|d| d.name.clone()).collect::<Vec<_>>();
                        if names(d) != names(&found) {
                            return Err(Error::Usage(format!(
                                "{} has other attributes than in the first chunk (another run?)",
                                prim.path
                            )));
                        }
                    }
                }
            }
            Ok(())
        });
        clip_check.map_err(|e| bad(e.to_string()))?;
        let custom = clip.custom_layer_data()?;
        if let Some(why) = settings_differ(&mut seen, k, custom.as_ref()) {
            return Err(bad(format!("was relaxed with other settings ({why}; rerun its task)")));
        }
        if first_meta.is_none() {
            first_meta = Some((clip.layer_metadata()?, custom));
        }
    }
    let (meta, first_custom) = first_meta.ok_or_else(|| Error::output(&plan.output, "the plan has no chunks"))?;
    let custom = custom.unwrap_or_else(|| with_provenance(first_custom, plan));
    let mut top = new_layer(&meta);
    top.set_field(&sdf::Path::abs_root(), FieldKey::CustomLayerData.as_str(), custom);
    let mut manifest = new_layer(&LayerMetadata::default());
    let manifest_path = format!("{rel}/{}", manifest_name(&plan.output));
    for ((prim, decls), &unbind) in plan.prims.iter().zip(&decls).zip(&unbind) {
        let decls = decls.as_deref().unwrap_or_default();
        let mut assets = Vec::new();
        let mut active = Vec::new();
        for chunk in &plan.chunks {
            if let Some(&t) = clip_times(&prim.times, chunk.first, chunk.last).first() {
                active.push(gf::vec2d(t, assets.len() as f64));
                assets.push(sdf::AssetPath::new(format!("{rel}/{}", chunk.file)));
            }
        }
        let clip_set = write::dictionary([
            ("assetPaths".to_owned(), Value::AssetPathVec(assets)),
            ("active".to_owned(), Value::Vec2dVec(active)),
            ("times".to_owned(), Value::Vec2dVec(prim.times.iter().map(|&t| gf::vec2d(t, t)).collect())),
            ("primPath".to_owned(), Value::String(prim.path.clone())),
            ("manifestAssetPath".to_owned(), Value::AssetPath(sdf::AssetPath::new(manifest_path.clone()))),
        ]);
        let spec = over(&mut top, &prim.path)?;
        if unbind {
            write::unbind_skeleton(&mut top, &spec)?;
        }
        top.set_field(&spec, FieldKey::Clips.as_str(), write::dictionary([("default".to_owned(), clip_set)]));
        over(&mut manifest, &prim.path)?;
        for d in decls {
            declare(&mut top, &spec, d, d.blocked)?;
            if !d.blocked {
                declare(&mut manifest, &spec, d, false)?;
            }
        }
    }
    let staged = write::stage_layer(&top, &plan.output)?;
    let staged_manifest = write::stage_layer(&manifest, &folder.join(manifest_name(&plan.output)))?;
    Ok(vec![staged_manifest, staged])
}

/// Check the clips of a farm plan (its tasks have run) and write the top layer and the manifest; a missing or
/// bad chunk is named and nothing is written (`patchrelax farm assemble`).
pub fn assemble_plan(plan: &ClipPlan) -> Result<()> {
    let mut dests = atomic::Destinations::new(&[&plan.input]);
    dests.add(&plan.output, "top layer", &["usda"])?;
    if let Some(p) = &plan.preview {
        dests.add(p, "preview", &["usda"])?;
    }
    let folder = plan.folder();
    if !folder.is_dir() {
        return Err(Error::output(&folder, "the clip folder is missing: run the plan's tasks first"));
    }
    let mut staged = crate::panics::contain(&plan.output.display().to_string(), || assemble(plan, &folder, None))?;
    if let (Some(preview), Some(chunk)) = (&plan.preview, plan.chunks.first()) {
        // The clips carry the input's layer metadata: the preview gets it without opening the input.
        let meta = read::open(&folder.join(&chunk.file))?.layer_metadata()?;
        staged.push(crate::output::preview::stage_preview(&meta, preview, &plan.output, &plan.input)?);
    }
    atomic::commit_all(staged)
}

/// Check the per-prim settings clip `k` records (`customLayerData["patchRelax"]["prims"]`) against those an
/// earlier clip recorded for the same prim (`seen`: path → first chunk and settings). The reason when they
/// differ, e.g. `/World/a: iterations Int(7), not Int(3) in chunk 0`.
fn settings_differ(seen: &mut HashMap<String, (usize, Value)>, k: usize, custom: Option<&Value>) -> Option<String> {
    let prims = match custom {
        Some(Value::Dictionary(d)) => match d.get("patchRelax") {
            Some(Value::Dictionary(ours)) => ours.get("prims"),
            _ => None,
        },
        _ => None,
    };
    let Some(Value::Dictionary(prims)) = prims else { return Some("its settings are not recorded".into()) };
    let mut paths: Vec<&String> = prims.keys().collect();
    paths.sort();
    for path in paths {
        let settings = &prims[path];
        let Some((j, first)) = seen.get(path) else {
            seen.insert(path.clone(), (k, settings.clone()));
            continue;
        };
        if first == settings {
            continue;
        }
        let (Value::Dictionary(x), Value::Dictionary(y)) = (first, settings) else {
            return Some(format!("{path}: settings unlike chunk {j}'s"));
        };
        let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
        keys.sort();
        keys.dedup();
        let key = keys.into_iter().find(|key| x.get(*key) != y.get(*key))?;
        let show = |v: Option<&Value>| v.map_or("unset".to_owned(), |v| format!("{v:?}"));
        return Some(format!("{path}: {key} {}, not {} as in chunk {j}", show(y.get(key)), show(x.get(key))));
    }
    None
}

/// A clip's `customLayerData` with the provenance of the whole plan: every frame, the plan's command line.
fn with_provenance(custom: Option<Value>, plan: &ClipPlan) -> Value {
    let mut all = match custom {
        Some(Value::Dictionary(d)) => d,
        _ => Default::default(),
    };
    if let Some(Value::Dictionary(ours)) = all.get_mut("patchRelax") {
        ours.insert("frames".into(), Value::String(format!("all (value clips of {} samples)", plan.chunk_frames)));
        if plan.command_line.is_empty() {
            ours.remove("commandLine");
        } else {
            ours.insert("commandLine".into(), Value::String(crate::job::shell_words(&plan.command_line)));
        }
    }
    Value::Dictionary(all)
}

/// The clip folder's name as written in the top layer's asset paths.
fn folder_name(plan: &ClipPlan) -> String {
    format!("{}.clips", stem(&plan.output))
}

fn over(data: &mut sdf::Data, path: &str) -> Result<sdf::Path> {
    let fail = |e: &dyn std::fmt::Display| Error::Usage(format!("internal error authoring {path}: {e}"));
    let p = sdf::Path::new(path).map_err(|e| fail(&e))?;
    sdf::PrimSpec::over(data, p.clone()).map_err(|e| fail(&e))?;
    Ok(p)
}

/// Declare an attribute (type, interpolation) with no value, or with a blocked default.
fn declare(data: &mut sdf::Data, prim: &sdf::Path, d: &AttrDecl, block: bool) -> Result<()> {
    let fail = |e: &dyn std::fmt::Display| Error::Usage(format!("internal error authoring {}: {e}", prim.as_str()));
    let path = prim.append_property(&d.name).map_err(|e| fail(&e))?;
    sdf::AttributeSpec::new(data, path.clone(), &d.type_name, sdf::Variability::Varying, false)
        .map_err(|e| fail(&e))?;
    if let Some(i) = &d.interpolation {
        data.set_field(&path, "interpolation", Value::token(i.as_str()));
    }
    if block {
        data.set_field(&path, FieldKey::Default.as_str(), Value::ValueBlock);
    }
    Ok(())
}

/// The attributes a clip holds for a prim (written by `relax --clip`: points, extent, normals and blocks).
fn prim_decls(clip: &read::Input, prim: &openusd::usd::Prim) -> Result<Vec<AttrDecl>> {
    let path = prim.path().as_str();
    let mut out = Vec::new();
    let names = ["points", "extent", "normals", "normals:indices", "primvars:normals", "primvars:normals:indices"];
    for name in names.into_iter().chain(crate::job::MOTION) {
        let attr = prim.attribute(name);
        let Some(type_name) = attr.type_name().map_err(|e| clip.attr_err(path, name, &e))? else { continue };
        let interpolation = attr
            .get_metadata::<Value>("interpolation")
            .map_err(|e| clip.attr_err(path, name, &e))?
            .and_then(|v| v.as_str().map(str::to_owned));
        let sampled = attr.num_time_samples().map_err(|e| clip.attr_err(path, name, &e))? > 0;
        out.push(AttrDecl {
            name: name.to_owned(),
            type_name: type_name.as_str().to_owned(),
            interpolation,
            blocked: !sampled,
        });
    }
    if !out.iter().any(|d| d.name == "points" && !d.blocked) {
        return Err(Error::prim(&clip.file, path, "has no points samples"));
    }
    Ok(out)
}

/// Write the plan as JSON (staged).
pub fn stage_plan(plan: &ClipPlan, dest: &Path) -> Result<Staged> {
    let text = serde_json::to_string_pretty(plan).map_err(|e| Error::output(dest, e.to_string()))?;
    Staged::write(dest, |w| w.write_all(text.as_bytes()))
}

/// Read a plan written by [`stage_plan`].
pub fn read_plan(path: &Path) -> Result<ClipPlan> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::output(path, format!("cannot read the plan: {e}")))?;
    serde_json::from_str(&text).map_err(|e| Error::output(path, format!("not a patchrelax farm plan: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_hold_their_range() {
        let ts = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(clip_times(&ts, 1.0, 2.0), vec![1.0, 2.0]);
        assert_eq!(clip_times(&ts, 5.0, 5.0), vec![5.0]);
        assert_eq!(clip_times(&ts, 2.5, 2.7), Vec::<f64>::new());
    }

    #[test]
    fn plans_cut_the_union_of_sample_times() {
        let prims = vec![
            PlanPrim { path: "/a".into(), times: vec![1.0, 2.0, 3.0] },
            PlanPrim { path: "/b".into(), times: vec![2.5, 3.0] },
        ];
        let plan = ClipPlan::new(Path::new("in.usda"), Path::new("d/out.usda"), 2, prims).unwrap();
        let ranges: Vec<(f64, f64)> = plan.chunks.iter().map(|c| (c.first, c.last)).collect();
        assert_eq!(ranges, vec![(1.0, 2.0), (2.5, 3.0)]);
        assert_eq!(plan.chunks[1].file, "out.2.5-3.usdc");
        assert_eq!(plan.folder(), PathBuf::from("d/out.clips"));
        assert!(ClipPlan::new(Path::new("i"), Path::new("o.usda"), 0, vec![]).is_err());
        assert!(ClipPlan::new(Path::new("i"), Path::new("o.usdc"), 2, vec![]).is_err());
    }
}
