//! Recipes: a relax job as a small JSON file (`NAME.patchrelax`), so that USD itself can run it — the file-format
//! plugin in `usd_plugin/` opens a recipe as the layer [`crate::run`] would write for it (relaxed overs, in memory),
//! and `patchrelax relax --live` writes one instead of a baked layer.
//!
//! ```json
//! {
//!   "patchrelax": 1,
//!   "input": "shot.usda",
//!   "prims": ["/World/body"],
//!   "restPrims": ["/World/Rest"],
//!   "frames": [1001, 1010],
//!   "keepGoing": false,
//!   "settings": { "iterations": 40, "alpha": 0.5, "surfaceBlend": 0.8, "restTime": 1001 }
//! }
//! ```
//!
//! Only `input` is required (a path relative to the recipe's folder, or absolute): with nothing else the meshes
//! applying `PatchRelaxAPI` are relaxed with their schema settings, as by `patchrelax relax INPUT`. `settings` are
//! the command-line overrides, named like the schema's attributes (the settings table,
//! `patchrelax::settings::table`: `iterations`, `alpha`, ..., `holdRigid`, `literal`), and at most one rest source
//! of `restPrim`, `restTime`, `restAttr`, `restCurrent` (true). An unknown key, a value of the wrong type or a
//! second rest source is refused naming the recipe and the key; range checks are the processor's.

use crate::error::{Error, Result};
use crate::job::{Job, Progress, relax_for, relax_in_memory};
use crate::output::atomic::{self, Destinations, Staged};
use crate::output::report::Report;
use crate::schema::{HELD, Overrides, RestOverride};
use patchrelax::settings::table::{self, Setting, Value as Given};
use serde_json::{Map, Value as J, json};
use std::path::{Path, PathBuf};

/// The file extension USD knows recipes by (the plugin's `plugInfo.json`).
pub const EXTENSION: &str = "patchrelax";

/// The recipe format version written and accepted (`"patchrelax": 1`).
pub const VERSION: i64 = 1;

/// A recipe file read into the job it describes; relative inputs resolve against the recipe's folder.
pub fn read(recipe: &Path) -> Result<Job> {
    let text = std::fs::read_to_string(recipe).map_err(|e| bad(recipe, format!("cannot read the recipe: {e}")))?;
    parse(recipe, &text)
}

/// A recipe's text (read from `recipe`) into its job.
pub fn parse(recipe: &Path, text: &str) -> Result<Job> {
    let root: J = serde_json::from_str(text).map_err(|e| bad(recipe, format!("not a JSON recipe: {e}")))?;
    let J::Object(root) = root else { return Err(bad(recipe, "not a JSON object")) };
    let fields = Fields { recipe, prefix: "", map: &root };
    fields.only(&["patchrelax", "input", "prims", "restPrims", "frames", "keepGoing", "settings"])?;
    match root.get("patchrelax") {
        Some(v) if v.as_i64() == Some(VERSION) => {}
        Some(v) => {
            return Err(bad(recipe, format!("\"patchrelax\" is {v}; this version reads recipe version {VERSION}")));
        }
        None => return Err(bad(recipe, format!("missing \"patchrelax\": {VERSION} (the recipe format version)"))),
    }
    let input = fields.string("input")?.ok_or_else(|| bad(recipe, "missing \"input\" (the stage to relax)"))?;
    if input.is_empty() {
        return Err(bad(recipe, "\"input\" is empty"));
    }
    let input = Path::new(&input);
    let input = if input.is_absolute() { input.to_path_buf() } else { folder(recipe).join(input) };
    let frames = match root.get("frames") {
        None => None,
        Some(J::Array(a)) if a.len() == 2 && a.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)) => {
            let (s, e) = (a[0].as_f64().unwrap_or_default(), a[1].as_f64().unwrap_or_default());
            if s > e {
                return Err(bad(recipe, format!("\"frames\" [{s}, {e}]: START must not exceed END")));
            }
            Some((s, e))
        }
        Some(v) => return Err(bad(recipe, format!("\"frames\" must be [START, END] (finite numbers), got {v}"))),
    };
    let overrides = match root.get("settings") {
        None => Overrides::default(),
        Some(J::Object(map)) => overrides(&Fields { recipe, prefix: "settings.", map })?,
        Some(v) => return Err(bad(recipe, format!("\"settings\" must be an object, got {v}"))),
    };
    let rest_prims = fields.strings("restPrims")?;
    // As on the command line (--rest-prim per --prim excludes --rest-time, ...): one rest source only, never dropped.
    if !rest_prims.is_empty() && overrides.rest.is_some() {
        return Err(bad(
            recipe,
            "\"restPrims\" gives each mesh's rest: it cannot be combined with settings.restPrim, restTime, restAttr \
             or restCurrent",
        ));
    }
    Ok(Job {
        input,
        output: recipe.to_path_buf(),
        prims: fields.strings("prims")?,
        rest_prims,
        overrides,
        frames,
        keep_going: fields.bool("keepGoing")?.unwrap_or(false),
        ..Job::default()
    })
}

/// Run a recipe in memory: the layer `patchrelax relax` writes for its job, as usda text.
pub fn relax(recipe: &Path) -> Result<String> {
    let job = read(recipe)?;
    crate::output::write::to_usda(&relax_in_memory(&job, &|_| {})?.data)
}

/// `patchrelax relax --live`: write `job` as a recipe to `job.output` (a `.patchrelax` file) instead of a baked
/// layer, with `job.preview` (if any) sublayering the recipe over the input, so a USD host with the plugin
/// composes relaxed points when it opens the preview. The job is run once in memory first, so a recipe that would
/// fail is refused here, with the same one-line error, and nothing is written; `job.report` reports that run.
pub fn write_live(job: &Job, progress: &(dyn Fn(Progress) + Sync)) -> Result<Report> {
    let mut dests = Destinations::new(&[&job.input]);
    dests.add(&job.output, "recipe", &[EXTENSION])?;
    if let Some(p) = &job.preview {
        dests.add(p, "preview", &["usda"])?;
    }
    if let Some(p) = &job.report {
        dests.add(p, "report", &["json"])?;
    }
    let text = text(job, &job.output)?;
    let relaxed = relax_for(job, &dests, progress)?;
    let mut staged = vec![Staged::write(&job.output, |w| w.write_all(text.as_bytes()))?];
    if let Some(preview) = &job.preview {
        staged.push(crate::output::preview::stage_preview(&relaxed.meta, preview, &job.output, &job.input)?);
    }
    if let Some(path) = &job.report {
        staged.push(relaxed.report.stage(path)?);
    }
    atomic::commit_all(staged)?;
    Ok(relaxed.report)
}

/// The recipe text of `job` (`patchrelax relax --live`), written to `recipe`: the input relative to the recipe's
/// folder when it can be, the overrides that are set, nothing else (output, preview and report are not part of it).
pub fn text(job: &Job, recipe: &Path) -> Result<String> {
    let absolute = |p: &Path| {
        let p = crate::output::atomic::absolute(p);
        std::path::absolute(&p).unwrap_or(p)
    };
    let (base, abs) = (absolute(&folder(recipe)), absolute(&job.input));
    let input = crate::output::preview::relative(&base, &abs).unwrap_or(abs);
    let input = input.to_str().ok_or_else(|| Error::output(recipe, "the input path is not valid UTF-8"))?;
    let mut root = Map::new();
    root.insert("patchrelax".into(), json!(VERSION));
    root.insert("input".into(), json!(input.replace('\\', "/")));
    if !job.prims.is_empty() {
        root.insert("prims".into(), json!(job.prims));
    }
    if !job.rest_prims.is_empty() {
        root.insert("restPrims".into(), json!(job.rest_prims));
    }
    if let Some((s, e)) = job.frames {
        root.insert("frames".into(), json!([s, e]));
    }
    if job.keep_going {
        root.insert("keepGoing".into(), json!(true));
    }
    let o = &job.overrides;
    let mut s = Map::new();
    let mut put = |k: &str, v: Option<J>| {
        if let Some(v) = v {
            s.insert(k.into(), v);
        }
    };
    for (name, v) in o.values() {
        put(name, Some(json!(v)));
    }
    match &o.rest {
        Some(RestOverride::Prim(p)) => put("restPrim", Some(json!(p))),
        Some(RestOverride::Time(t)) => put("restTime", Some(json!(t))),
        Some(RestOverride::Attr(a)) => put("restAttr", Some(json!(a))),
        Some(RestOverride::Current) => put("restCurrent", Some(json!(true))),
        None => {}
    }
    if !s.is_empty() {
        root.insert("settings".into(), J::Object(s));
    }
    let mut out = serde_json::to_string_pretty(&J::Object(root))
        .map_err(|e| Error::output(recipe, format!("cannot write the recipe: {e}")))?;
    out.push('\n');
    Ok(out)
}

/// The recipe keys of a rest source, at most one of which a recipe's `settings` gives.
const REST_KEYS: [&str; 4] = ["restPrim", "restTime", "restAttr", "restCurrent"];

/// The command-line overrides a recipe's `settings` object names: the settings a prim holds (the table's names),
/// and a rest source.
fn overrides(f: &Fields) -> Result<Overrides> {
    let keys: Vec<&str> = HELD.iter().copied().chain(REST_KEYS).collect();
    f.only(&keys)?;
    let mut rests = Vec::new();
    if let Some(p) = f.string("restPrim")? {
        rests.push(RestOverride::Prim(p));
    }
    if let Some(t) = f.number("restTime")? {
        rests.push(RestOverride::Time(t));
    }
    if let Some(a) = f.string("restAttr")? {
        rests.push(RestOverride::Attr(a));
    }
    if f.bool("restCurrent")? == Some(true) {
        rests.push(RestOverride::Current);
    }
    if rests.len() > 1 {
        return Err(bad(
            f.recipe,
            "settings: give at most one rest source of restPrim, restTime, restAttr and restCurrent",
        ));
    }
    let mut o = Overrides { rest: rests.pop(), ..Overrides::default() };
    for &name in HELD {
        let row = table::row(name).expect("a held setting is a table row");
        if let Some(v) = table::read(f, row)? {
            if let Given::Number(e) = v
                && name == "envelope"
            {
                crate::schema::check_envelope(e).map_err(|r| f.bad(name, r))?;
            }
            o.put(name, &v).map_err(|r| f.bad(name, r))?;
        }
    }
    Ok(o)
}

/// A recipe's `settings` as the table's values.
impl table::Source for Fields<'_> {
    type Error = Error;
    fn count(&self, row: &Setting) -> Result<Option<u32>> {
        let whole = format!("a whole number from 0 to {}", u32::MAX);
        self.typed(row.name, &whole, |v| v.as_u64().and_then(|n| u32::try_from(n).ok()))
    }
    fn number(&self, row: &Setting) -> Result<Option<f64>> {
        Fields::number(self, row.name)
    }
    fn bool(&self, row: &Setting) -> Result<Option<bool>> {
        Fields::bool(self, row.name)
    }
    fn text(&self, row: &Setting) -> Result<Option<String>> {
        self.string(row.name)
    }
    fn refuse(&self, row: &Setting, reason: String) -> Error {
        self.bad(row.name, reason)
    }
}

/// One JSON object of a recipe, for typed look-ups whose errors name the recipe and the key.
struct Fields<'a> {
    recipe: &'a Path,
    prefix: &'static str,
    map: &'a Map<String, J>,
}

impl Fields<'_> {
    fn bad(&self, key: &str, reason: impl std::fmt::Display) -> Error {
        bad(self.recipe, format!("\"{}{key}\" {reason}", self.prefix))
    }

    fn only(&self, keys: &[&str]) -> Result<()> {
        match self.map.keys().find(|k| !keys.contains(&k.as_str())) {
            Some(k) => Err(self.bad(k, format!("is not a recipe key (known: {})", keys.join(", ")))),
            None => Ok(()),
        }
    }

    /// The value at `key` as `as_t` reads it (`None`: absent); `Err` says what it `must` be.
    fn typed<T>(&self, key: &str, must: &str, as_t: impl Fn(&J) -> Option<T>) -> Result<Option<T>> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => as_t(v).map(Some).ok_or_else(|| self.bad(key, format!("must be {must}, got {v}"))),
        }
    }

    fn string(&self, key: &str) -> Result<Option<String>> {
        self.typed(key, "a string", |v| v.as_str().map(str::to_owned))
    }

    fn number(&self, key: &str) -> Result<Option<f64>> {
        self.typed(key, "a number", J::as_f64)
    }

    fn bool(&self, key: &str) -> Result<Option<bool>> {
        self.typed(key, "true or false", J::as_bool)
    }

    fn strings(&self, key: &str) -> Result<Vec<String>> {
        match self.map.get(key) {
            None => Ok(Vec::new()),
            Some(J::Array(a)) => a
                .iter()
                .map(|x| x.as_str().map(str::to_owned))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| self.bad(key, "must be a list of prim paths (strings)")),
            Some(v) => Err(self.bad(key, format!("must be a list of prim paths, got {v}"))),
        }
    }
}

fn bad(recipe: &Path, reason: impl Into<String>) -> Error {
    Error::Open { file: recipe.display().to_string(), reason: reason.into() }
}

fn folder(recipe: &Path) -> PathBuf {
    match recipe.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use patchrelax::{Acceleration, BoundaryWeights, RotationMode};

    fn parse_str(text: &str) -> Result<Job> {
        parse(Path::new("shots/r.patchrelax"), text)
    }

    #[test]
    fn a_bare_recipe_is_the_schema_driven_job() {
        let job = parse_str(r#"{"patchrelax": 1, "input": "shot.usda"}"#).unwrap();
        assert_eq!(job.input, Path::new("shots/shot.usda"));
        assert!(job.prims.is_empty() && job.rest_prims.is_empty() && job.frames.is_none());
        assert_eq!(job.overrides, Overrides::default());
        let abs = parse_str(r#"{"patchrelax": 1, "input": "/abs/shot.usda"}"#).unwrap();
        assert_eq!(abs.input, Path::new("/abs/shot.usda"));
    }

    #[test]
    fn settings_become_overrides_and_round_trip() {
        let text = r#"{"patchrelax": 1, "input": "../in/shot.usdc", "prims": ["/A", "/B"],
            "restPrims": ["/RA", "/RB"], "frames": [1001, 1010.5],
            "settings": {"iterations": 40, "alpha": 0.5, "surfaceBlend": 0.8, "step": 0.25, "pinBoundary": true,
                         "rotationMode": "fit", "maskPrimvar": "primvars:m", "maskMode": "step", "pinSubset": "lips",
                         "envelope": 0.5,
                         "tolerance": 1e-4, "literal": false, "acceleration": "nesterov",
                         "maxFaceTurn": 45, "passBand": 0.05, "layoutPrefilter": 3, "boundaryWeights": "mirrored",
                         "rotationSmoothing": false, "weldSeams": true, "divergenceGuard": false}}"#;
        let job = parse_str(text).unwrap();
        let o = &job.overrides;
        assert_eq!((o.iterations, o.alpha, o.surface_blend, o.step), (Some(40), Some(0.5), Some(0.8), Some(0.25)));
        assert_eq!((o.pin_boundary, o.rotation_mode, o.literal), (Some(true), Some(RotationMode::Fit), Some(false)));
        assert_eq!(
            (o.envelope, o.tolerance, o.rest.clone()),
            (Some(0.5), Some(1e-4), None) // restPrims is the rest: no other source with it
        );
        assert_eq!(
            (o.acceleration, o.max_face_turn, o.pass_band),
            (Some(Acceleration::Nesterov), Some(45.0), Some(0.05))
        );
        assert_eq!((o.layout_prefilter, o.boundary_weights), (Some(3), Some(BoundaryWeights::Mirrored)));
        assert_eq!(o.mask_mode, Some(patchrelax::MaskMode::Step));
        assert_eq!((o.rotation_smoothing, o.weld_seams, o.divergence_guard), (Some(false), Some(true), Some(false)));
        assert_eq!((job.prims.len(), job.rest_prims.len(), job.frames), (2, 2, Some((1001.0, 1010.5))));
        let again = parse(Path::new("shots/r.patchrelax"), &text_of(&job)).unwrap();
        assert_eq!(
            (again.input, again.overrides, again.prims, again.frames),
            (job.input, job.overrides, job.prims, job.frames)
        );
    }

    fn text_of(job: &Job) -> String {
        text(job, Path::new("shots/r.patchrelax")).unwrap()
    }

    #[test]
    fn bad_recipes_name_the_recipe_and_the_key() {
        let cases = [
            ("{", "not a JSON recipe"),
            ("[]", "not a JSON object"),
            (r#"{"input": "a.usda"}"#, "missing \"patchrelax\""),
            (r#"{"patchrelax": 2, "input": "a.usda"}"#, "recipe version 1"),
            (r#"{"patchrelax": 1}"#, "missing \"input\""),
            (r#"{"patchrelax": 1, "input": "a.usda", "inptu": 1}"#, "\"inptu\" is not a recipe key"),
            (
                r#"{"patchrelax": 1, "input": "a.usda", "settings": {"alpha": "x"}}"#,
                "\"settings.alpha\" must be a number",
            ),
            (r#"{"patchrelax": 1, "input": "a.usda", "settings": {"iterations": -1}}"#, "\"settings.iterations\""),
            (r#"{"patchrelax": 1, "input": "a.usda", "settings": {"rotationMode": "x"}}"#, "unknown rotation mode"),
            (r#"{"patchrelax": 1, "input": "a.usda", "settings": {"envelope": 2}}"#, "\"settings.envelope\""),
            (
                r#"{"patchrelax": 1, "input": "a.usda", "settings": {"weldSeams": 0}}"#,
                "\"settings.weldSeams\" must be true",
            ),
            (r#"{"patchrelax": 1, "input": "a.usda", "settings": {"acceleration": "x"}}"#, "unknown acceleration"),
            (
                r#"{"patchrelax": 1, "input": "a.usda", "settings": {"boundaryWeights": "halfDisk"}}"#,
                r#""settings.boundaryWeights" unknown boundary weights "halfDisk" (allowed: "curled", "mirrored", "#,
            ),
            (
                r#"{"patchrelax": 1, "input": "a.usda", "settings": {"layoutPrefilter": 2.5}}"#,
                "\"settings.layoutPrefilter\" must be a whole number from 0 to 4294967295, got 2.5",
            ),
            (r#"{"patchrelax": 1, "input": "a.usda", "settings": {"restTime": 1, "restAttr": "r"}}"#, "at most one"),
            (r#"{"patchrelax": 1, "input": "a.usda", "frames": [3, 1]}"#, "START must not exceed END"),
            (
                r#"{"patchrelax": 1, "input": "a.usda", "prims": ["/A", "/B"], "restPrims": ["/RA", "/RB"],
                    "settings": {"restTime": 1}}"#,
                "cannot be combined with settings.restPrim, restTime",
            ),
            (r#"{"patchrelax": 1, "input": "a.usda", "prims": "/A"}"#, "\"prims\" must be a list"),
        ];
        for (text, want) in cases {
            let msg = parse_str(text).unwrap_err().to_string();
            assert!(msg.starts_with("shots/r.patchrelax: ") && msg.contains(want), "{text}: {msg}");
        }
    }
}
