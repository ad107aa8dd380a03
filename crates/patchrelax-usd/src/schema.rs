//! The `PatchRelaxAPI` schema (schemas/schema.usda): which meshes are relaxed and with which settings.
//!
//! openusd does not load schema plugins, so the schema's fallbacks are applied here: an attribute that no layer
//! authors takes the value below. Settings are read at their default value (like `UsdAttribute::Get()`), else
//! at their earliest time sample. Command-line [`Overrides`] then win over both.
//!
//! Settings are **uniform** (one value for all frames), except two that are read per frame when time-sampled:
//! `patchRelax:envelope` (the blend of each frame's result with its input) and the mask primvar named by
//! `patchRelax:maskPrimvar` (read at each frame's time, interpolated between samples as USD does).
//!
//! | attribute | type | fallback |
//! |---|---|---|
//! | `patchRelax:iterations` | int | 200 (the cap: the tolerance stops a frame at its limit; 20 in modeling) |
//! | `patchRelax:alpha` | double | 1 |
//! | `patchRelax:surfaceBlend` | double | 0 |
//! | `patchRelax:step` | double | 0.5 |
//! | `patchRelax:pinBoundary` | bool | false |
//! | `patchRelax:rotationMode` | token `frames`/`fit` | `frames` |
//! | `patchRelax:layout` | token `current`/`restPrim`/`restTime`/`restAttr` | `restPrim` |
//! | `rel patchRelax:restPrim` | relationship | none |
//! | `patchRelax:restTime` | double | none (the earliest sample of `points`) |
//! | `patchRelax:restAttr` | token | `primvars:rest` |
//! | `patchRelax:maskPrimvar` | token | `""` (no mask) |
//! | `patchRelax:pinSubset` | token | `""` (no pinned subset) |
//! | `patchRelax:maskMode` | token `blend`/`step` | `blend` (output = input + mask · (relaxed − input)) |
//! | `patchRelax:tolerance` | double | 0.001 (0 = off: always run `iterations`) |
//! | `patchRelax:envelope` | double, time-sampled | 1 (output = input + envelope · (relaxed − input)) |
//! | `patchRelax:acceleration` | token `auto`/`off`/`nesterov` | `auto` (Nesterov when alpha > 0) |
//! | `patchRelax:maxFaceTurn` | double, degrees in (0, 180] | 0 (off: no fold-free limit) |
//! | `patchRelax:passBand` | double in [0, 0.1] | 0 (off: plain smoothing) |
//! | `patchRelax:layoutPrefilter` | int | 0 (off) |
//! | `patchRelax:boundaryWeights` | token `curled`/`mirrored`/`halfdisk` | `curled` |
//! | `patchRelax:rotationSmoothing` | bool | true |
//! | `patchRelax:weldSeams` | bool | true |
//! | `patchRelax:divergenceGuard` | bool | true |
//! | `patchRelax:transfer` | token `spokes`/`offset` | `spokes` |
//! | `patchRelax:holdRigid` | bool | true |
//!
//! The last six are fixes the talk does not have: with `--literal` (the talk's method) they are not read, and take
//! the literal values (`halfdisk`, false, false, false, `offset`, false) unless a command-line flag
//! (`--boundary-weights`, `--rotation-smoothing`, `--weld-seams`, `--divergence-guard`, `--transfer`,
//! `--hold-rigid`) names them.
//! The enum tokens are the core's names (`patchrelax::Named`), the ones the CLI, recipes, C++ and Python use; a
//! value outside an attribute's range is refused naming the prim and the attribute, with the core's reason.

use crate::error::{Error, Result};
use crate::read::{Input, default_or_earliest, type_of};
use openusd::sdf::Value;
use openusd::usd;
use patchrelax::{Acceleration, BoundaryWeights, MaskMode, Named, RotationMode, Transfer};

/// Why layout `current` with α = 1 is refused (a library message: no command-line flags, see the CLI for those).
pub const IDENTITY_LAYOUT: &str = "layout \"current\" with alpha 1 is the identity (each frame is its own rest, so \
     restoring the rest layout leaves it unchanged); use alpha below 1 (0 for span-aware smoothing), or a rest from \
     another prim, a time sample or an attribute (layout restPrim, restTime or restAttr)";

/// The API schema name a mesh applies to be relaxed.
pub const API_NAME: &str = "PatchRelaxAPI";

/// Where the rest (baseline patch layout) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Layout {
    /// The pose itself (modeling mode): every frame is its own rest.
    Current,
    /// The points of another prim (`rel patchRelax:restPrim`).
    RestPrim,
    /// The mesh's own points at `patchRelax:restTime`.
    RestTime,
    /// A point-like attribute on the mesh (`patchRelax:restAttr`, e.g. `primvars:rest`).
    RestAttr,
}

impl Layout {
    /// The schema token.
    pub fn token(self) -> &'static str {
        match self {
            Layout::Current => "current",
            Layout::RestPrim => "restPrim",
            Layout::RestTime => "restTime",
            Layout::RestAttr => "restAttr",
        }
    }
}

/// The settings of one prim after fallbacks and overrides, as recorded in the output layer and the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PrimSettings {
    pub iterations: u32,
    pub alpha: f64,
    pub surface_blend: f64,
    pub step: f64,
    pub pin_boundary: bool,
    pub rotation_mode: RotationMode,
    pub layout: Layout,
    /// Target of `patchRelax:restPrim` (or `--rest-prim`).
    pub rest_prim: Option<String>,
    /// `patchRelax:restTime` (or `--rest-time`).
    pub rest_time: Option<f64>,
    pub rest_attr: String,
    /// Empty: no mask.
    pub mask_primvar: String,
    /// `patchRelax:maskMode` / `--mask-mode`: what the mask means (the core's `Settings::mask_mode`, default blend).
    pub mask_mode: MaskMode,
    /// `patchRelax:pinSubset` / `--pin-subset`: name of a `GeomSubset` child of the mesh whose vertices (a `point`
    /// subset) or whose faces' vertices (a `face` subset) never move; empty: none.
    pub pin_subset: String,
    /// `patchRelax:envelope` at its default (else earliest sample), or `--envelope`: output = input + envelope ·
    /// (relaxed − input). A time-sampled envelope is read per frame (see the report's frames).
    pub envelope: f64,
    /// `patchRelax:tolerance` / `--tolerance`: stop a frame early once the longest step of an iteration is at most
    /// this many mean rest edge lengths (`iterations` stays the cap; default 0.001); 0: off.
    pub tolerance: f64,
    /// `--literal`: the method exactly as the talk describes it (`patchrelax::Settings::literal()`), for reference;
    /// false: the stabilised production defaults.
    pub literal: bool,
    // Faster convergence and fold-free steps.
    /// `patchRelax:acceleration` / `--acceleration`: the core's `Settings::acceleration` (default auto).
    pub acceleration: Acceleration,
    /// `patchRelax:maxFaceTurn` / `--max-face-turn DEG`: the core's `Settings::max_face_turn`; `None` (the
    /// schema's 0): off.
    pub max_face_turn: Option<f64>,
    // --- shape-preserving modeling mode ---
    /// `patchRelax:passBand` / `--pass-band K`: span-aware λ|μ smoothing with Taubin's pass-band `k_PB`
    /// (`patchrelax::Settings::pass_band`); 0: off.
    pub pass_band: f64,
    /// `patchRelax:layoutPrefilter` / `--layout-prefilter N`: Taubin λ|μ pairs applied to the rest before its
    /// precompute (`patchrelax::RestSettings::layout_prefilter`); 0: off.
    pub layout_prefilter: u32,
    // --- stabilisation fixes beyond the talk: `None` is the mode's default (the stabilised one; the talk's with
    // `--literal`, which does not read their attributes) ---
    /// `patchRelax:boundaryWeights` / `--boundary-weights`: the boundary star weights
    /// (`patchrelax::RestSettings::boundary_weights`); `None`: curled (half-disk with `--literal`).
    pub boundary_weights: Option<BoundaryWeights>,
    /// `patchRelax:rotationSmoothing` (`patchrelax::Settings::rotation_smoothing`); `None`: on (off with `--literal`).
    pub rotation_smoothing: Option<bool>,
    /// `patchRelax:weldSeams` (`patchrelax::Settings::weld_seams`); `None`: on (off with `--literal`).
    pub weld_seams: Option<bool>,
    /// `patchRelax:divergenceGuard` (`patchrelax::Settings::divergence_guard`); `None`: on (off with `--literal`).
    pub divergence_guard: Option<bool>,
    // --- rigging mode: a limit that keeps the pose (`None` is the mode's default, as above) ---
    /// `patchRelax:transfer` / `--transfer` (`patchrelax::Settings::transfer`); `None`: spokes (offset with
    /// `--literal`).
    pub transfer: Option<Transfer>,
    /// `patchRelax:holdRigid` / `--hold-rigid` (`patchrelax::Settings::hold_rigid`); `None`: on (off with
    /// `--literal`).
    pub hold_rigid: Option<bool>,
    /// Which of the mode-dependent settings were neither authored nor overridden (see [`MODELING`]).
    #[serde(skip)]
    pub unset: Unset,
}

/// Settings whose fallback depends on the mode: still at their schema fallback, neither authored nor overridden.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unset {
    pub iterations: bool,
    pub tolerance: bool,
    pub pass_band: bool,
    pub layout_prefilter: bool,
}

impl Default for Unset {
    fn default() -> Self {
        Unset { iterations: true, tolerance: true, pass_band: true, layout_prefilter: true }
    }
}

/// The fallbacks of modeling mode (layout `current`, each frame its own rest), where the schema's (rigging: run each
/// frame to its limit) do not apply: the iteration count is the amount of smoothing, so `iterations` 20 and no
/// tolerance stop; at alpha 0 the shape-preserving pass band 0.05 and a layout prefilter of 20 Taubin pairs, which
/// keep the volume within 1 % and tie Taubin on distance (noisy Suzanne: 0.070 vs 0.068; docs/modeling.md).
/// Authored or overridden values win; `passBand 0` and `layoutPrefilter 0` switch them off.
pub const MODELING: ModelingFallbacks =
    ModelingFallbacks { iterations: 20, tolerance: 0.0, pass_band: 0.05, layout_prefilter: 20 };

/// See [`MODELING`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelingFallbacks {
    pub iterations: u32,
    pub tolerance: f64,
    pub pass_band: f64,
    pub layout_prefilter: u32,
}

impl Default for PrimSettings {
    /// The schema fallbacks.
    fn default() -> Self {
        PrimSettings {
            iterations: patchrelax::settings::DEFAULT_ITERATIONS,
            alpha: 1.0,
            surface_blend: 0.0,
            step: 0.5,
            pin_boundary: false,
            rotation_mode: RotationMode::Frames,
            layout: Layout::RestPrim,
            rest_prim: None,
            rest_time: None,
            rest_attr: "primvars:rest".to_owned(),
            mask_primvar: String::new(),
            mask_mode: MaskMode::Blend,
            pin_subset: String::new(),
            envelope: 1.0,
            tolerance: patchrelax::settings::DEFAULT_TOLERANCE,
            literal: false,
            acceleration: Acceleration::Auto,
            max_face_turn: None,
            pass_band: 0.0,
            layout_prefilter: 0,
            boundary_weights: None,
            rotation_smoothing: None,
            weld_seams: None,
            divergence_guard: None,
            transfer: None,
            hold_rigid: None,
            unset: Unset::default(),
        }
    }
}

/// A rest source chosen on the command line (the four are mutually exclusive).
#[derive(Debug, Clone, PartialEq)]
pub enum RestOverride {
    /// `--rest-prim PATH`.
    Prim(String),
    /// `--rest-time T`.
    Time(f64),
    /// `--rest-attr NAME`.
    Attr(String),
    /// `--rest-current`.
    Current,
}

/// Command-line settings; `None` keeps the authored value (or the fallback).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub iterations: Option<u32>,
    pub alpha: Option<f64>,
    pub surface_blend: Option<f64>,
    pub step: Option<f64>,
    pub pin_boundary: Option<bool>,
    pub rotation_mode: Option<RotationMode>,
    pub mask_primvar: Option<String>,
    pub mask_mode: Option<MaskMode>,
    pub pin_subset: Option<String>,
    /// `--envelope E`: one envelope for every frame (the authored one, even time-sampled, is not read).
    pub envelope: Option<f64>,
    pub tolerance: Option<f64>,
    pub rest: Option<RestOverride>,
    pub literal: Option<bool>,
    // Faster convergence and fold-free steps.
    pub acceleration: Option<Acceleration>,
    pub max_face_turn: Option<f64>,
    // --- shape-preserving modeling mode ---
    pub pass_band: Option<f64>,
    pub layout_prefilter: Option<u32>,
    pub boundary_weights: Option<BoundaryWeights>,
    // --- stabilisation switches (each wins over --literal's value) ---
    pub rotation_smoothing: Option<bool>,
    pub weld_seams: Option<bool>,
    pub divergence_guard: Option<bool>,
    pub transfer: Option<Transfer>,
    pub hold_rigid: Option<bool>,
}

impl PrimSettings {
    /// Read the authored settings of `prim` (fallbacks for what is not authored). Works on any prim: a mesh
    /// passed with `--prim` need not apply the schema.
    pub fn read(input: &Input, prim: &usd::Prim) -> Result<Self> {
        let mut s = Self::read_except(input, prim, &Overrides::default())?;
        s.settle_mode_fallbacks();
        Ok(s)
    }

    /// Give the settings that were neither authored nor overridden the fallback of the mode the layout selects:
    /// [`MODELING`] for layout `current`, the schema's otherwise.
    pub fn settle_mode_fallbacks(&mut self) {
        // The talk's method (`--literal`) has no stopping rule: 20 iterations (§1's K), every one run.
        if self.literal {
            if self.unset.iterations {
                self.iterations = patchrelax::Settings::literal().iterations;
            }
            if self.unset.tolerance {
                self.tolerance = 0.0;
            }
        }
        let modeling = self.layout == Layout::Current;
        let smoothing = modeling && self.alpha == 0.0;
        let u = self.unset;
        if u.iterations && !self.literal {
            self.iterations = if modeling { MODELING.iterations } else { patchrelax::settings::DEFAULT_ITERATIONS };
        }
        if u.tolerance && !self.literal {
            self.tolerance = if modeling { MODELING.tolerance } else { patchrelax::settings::DEFAULT_TOLERANCE };
        }
        if u.pass_band {
            self.pass_band = if smoothing { MODELING.pass_band } else { 0.0 };
        }
        if u.layout_prefilter {
            self.layout_prefilter = if smoothing { MODELING.layout_prefilter } else { 0 };
        }
    }

    /// Like [`PrimSettings::read`], but the settings `overrides` replace are not read at all, so a bad authored
    /// value under an override is not an error (then [`PrimSettings::apply`] the same overrides).
    pub fn read_except(input: &Input, prim: &usd::Prim, overrides: &Overrides) -> Result<Self> {
        let path = prim.path().as_str();
        let reader = Reader { input, prim, path };
        let o = overrides;
        let mut s = PrimSettings::default();
        if o.iterations.is_none()
            && let Some(v) = reader.int("iterations", "iteration count")?
        {
            s.iterations = v;
            s.unset.iterations = false;
        }
        if o.alpha.is_none()
            && let Some(v) = reader.double("alpha")?
        {
            s.alpha = v;
        }
        if o.surface_blend.is_none()
            && let Some(v) = reader.double("surfaceBlend")?
        {
            s.surface_blend = v;
        }
        if o.step.is_none()
            && let Some(v) = reader.double("step")?
        {
            s.step = v;
        }
        if o.pin_boundary.is_none()
            && let Some(v) = reader.bool("pinBoundary")?
        {
            s.pin_boundary = v;
        }
        if o.rotation_mode.is_none()
            && let Some(v) = reader.token("rotationMode")?
        {
            s.rotation_mode = reader.named("rotationMode", "rotation mode", &v)?;
        }
        if o.rest.is_none()
            && let Some(v) = reader.token("layout")?
        {
            s.layout = parse_layout(&v).ok_or_else(|| {
                reader.bad("layout", format!("unknown layout \"{v}\" (allowed: current, restPrim, restTime, restAttr)"))
            })?;
        }
        // An authored restTime still picks the sample of an overriding rest prim or rest attribute.
        if !matches!(o.rest, Some(RestOverride::Time(_))) {
            s.rest_time = reader.double("restTime")?;
        }
        if o.rest.is_none()
            && let Some(v) = reader.token("restAttr")?
        {
            s.rest_attr = v;
        }
        if o.mask_primvar.is_none()
            && let Some(v) = reader.token("maskPrimvar")?
        {
            s.mask_primvar = v;
        }
        if o.mask_mode.is_none()
            && let Some(v) = reader.token("maskMode")?
        {
            s.mask_mode = reader.named("maskMode", "mask mode", &v)?;
        }
        if o.pin_subset.is_none()
            && let Some(v) = reader.token("pinSubset")?
        {
            s.pin_subset = v;
        }
        if o.envelope.is_none()
            && let Some(v) = reader.value("envelope")?.map(|v| reader.as_number("envelope", v)).transpose()?
        {
            // A value outside [0, 1] taken from the earliest sample (no default) is named with its time.
            if let Err(reason) = check_envelope(v) {
                let attr = prim.attribute("patchRelax:envelope");
                let from_default = attr.get::<Value>().ok().flatten().is_some_and(|d| !d.is_value_block());
                let first = attr.time_sample_times().ok().and_then(|t| t.first().copied());
                if let (false, Some(t)) = (from_default, first) {
                    return Err(reader.bad("envelope", format!("{reason} at time {t} (its earliest sample)")));
                }
            }
            s.envelope = v;
        }
        if o.tolerance.is_none()
            && let Some(v) = reader.double("tolerance")?
        {
            s.tolerance = v;
            s.unset.tolerance = false;
        }
        s.read_beyond_talk(&reader, o)?;
        if o.rest.is_some() {
            return Ok(s);
        }
        let rel = "patchRelax:restPrim";
        let targets = prim.relationship(rel).targets().map_err(|e| input.attr_err(path, rel, &e))?;
        match targets.as_slice() {
            [] => {}
            [one] => s.rest_prim = Some(one.as_str().to_owned()),
            many => {
                return Err(Error::attribute(
                    &input.file,
                    path,
                    rel,
                    format!("has {} targets; exactly one rest prim is expected", many.len()),
                ));
            }
        }
        Ok(s)
    }

    /// The options beyond the talk (acceleration, fold-free steps, shape-preserving smoothing, the stabilisation
    /// switches), each range-checked here with the core's rule so the error names the attribute.
    fn read_beyond_talk(&mut self, reader: &Reader, o: &Overrides) -> Result<()> {
        if o.acceleration.is_none()
            && let Some(v) = reader.token("acceleration")?
        {
            self.acceleration = reader.named("acceleration", "acceleration", &v)?;
        }
        if o.max_face_turn.is_none()
            && let Some(v) = reader.double("maxFaceTurn")?
        {
            // 0 is the schema's "off"; anything else must be a turn the core accepts.
            self.max_face_turn = (v != 0.0).then_some(v);
            let s = patchrelax::Settings { max_face_turn: self.max_face_turn, ..patchrelax::Settings::default() };
            reader.in_range("maxFaceTurn", &s)?;
        }
        if o.pass_band.is_none()
            && let Some(v) = reader.double("passBand")?
        {
            self.pass_band = v;
            self.unset.pass_band = false;
            reader.in_range("passBand", &patchrelax::Settings { pass_band: v, ..patchrelax::Settings::default() })?;
        }
        if o.layout_prefilter.is_none()
            && let Some(v) = reader.int("layoutPrefilter", "number of smoothing pairs")?
        {
            self.layout_prefilter = v;
            self.unset.layout_prefilter = false;
        }
        // The talk's method has none of the stabilisation fixes: --literal does not read their attributes.
        if o.literal == Some(true) {
            return Ok(());
        }
        if o.boundary_weights.is_none()
            && let Some(v) = reader.token("boundaryWeights")?
        {
            self.boundary_weights = Some(reader.named("boundaryWeights", "boundary weights", &v)?);
        }
        if o.rotation_smoothing.is_none() {
            self.rotation_smoothing = reader.bool("rotationSmoothing")?;
        }
        if o.weld_seams.is_none() {
            self.weld_seams = reader.bool("weldSeams")?;
        }
        if o.divergence_guard.is_none() {
            self.divergence_guard = reader.bool("divergenceGuard")?;
        }
        if o.transfer.is_none()
            && let Some(v) = reader.token("transfer")?
        {
            self.transfer = Some(reader.named("transfer", "transfer", &v)?);
        }
        if o.hold_rigid.is_none() {
            self.hold_rigid = reader.bool("holdRigid")?;
        }
        Ok(())
    }

    /// Apply command-line overrides. A rest override also selects the matching layout.
    pub fn apply(&mut self, o: &Overrides) {
        if let Some(v) = o.iterations {
            self.iterations = v;
            self.unset.iterations = false;
        }
        if let Some(v) = o.alpha {
            self.alpha = v;
        }
        if let Some(v) = o.surface_blend {
            self.surface_blend = v;
        }
        if let Some(v) = o.step {
            self.step = v;
        }
        if let Some(v) = o.pin_boundary {
            self.pin_boundary = v;
        }
        if let Some(v) = o.rotation_mode {
            self.rotation_mode = v;
        }
        if let Some(v) = &o.mask_primvar {
            self.mask_primvar = v.clone();
        }
        if let Some(v) = o.mask_mode {
            self.mask_mode = v;
        }
        if let Some(v) = &o.pin_subset {
            self.pin_subset = v.clone();
        }
        if let Some(v) = o.envelope {
            self.envelope = v;
        }
        if let Some(v) = o.tolerance {
            self.tolerance = v;
            self.unset.tolerance = false;
        }
        if let Some(v) = o.literal {
            self.literal = v;
        }
        if let Some(v) = o.acceleration {
            self.acceleration = v;
        }
        if let Some(v) = o.max_face_turn {
            // 0 is "off", as in the schema, so a flag or recipe can switch an authored limit off.
            self.max_face_turn = (v != 0.0).then_some(v);
        }
        if let Some(v) = o.pass_band {
            self.pass_band = v;
            self.unset.pass_band = false;
        }
        if let Some(v) = o.layout_prefilter {
            self.layout_prefilter = v;
            self.unset.layout_prefilter = false;
        }
        if let Some(v) = o.boundary_weights {
            self.boundary_weights = Some(v);
        }
        if let Some(v) = o.rotation_smoothing {
            self.rotation_smoothing = Some(v);
        }
        if let Some(v) = o.weld_seams {
            self.weld_seams = Some(v);
        }
        if let Some(v) = o.divergence_guard {
            self.divergence_guard = Some(v);
        }
        if let Some(v) = o.transfer {
            self.transfer = Some(v);
        }
        if let Some(v) = o.hold_rigid {
            self.hold_rigid = Some(v);
        }
        match &o.rest {
            None => {}
            Some(RestOverride::Prim(p)) => {
                self.layout = Layout::RestPrim;
                self.rest_prim = Some(p.clone());
                // An authored restTime still chooses the rest prim's sample; --rest-prim alone reads its default.
            }
            Some(RestOverride::Time(t)) => {
                self.layout = Layout::RestTime;
                self.rest_time = Some(*t);
            }
            Some(RestOverride::Attr(a)) => {
                self.layout = Layout::RestAttr;
                self.rest_attr = a.clone();
            }
            Some(RestOverride::Current) => self.layout = Layout::Current,
        }
        self.settle_mode_fallbacks();
    }

    /// Refuse settings that would silently do nothing, before any work is done (the messages say what is wrong in
    /// the schema's words; callers such as the CLI add their own hints).
    pub fn check(&self, file: &str, prim: &str) -> Result<()> {
        if self.iterations == 0 {
            return Err(Error::prim(file, prim, "iterations is 0: nothing would be relaxed (use at least 1)"));
        }
        if let Some(t) = self.rest_time.filter(|t| !t.is_finite()) {
            return Err(Error::prim(file, prim, format!("rest time {t} is not a finite time code")));
        }
        check_envelope(self.envelope).map_err(|reason| Error::prim(file, prim, reason))?;
        if self.layout == Layout::Current && self.alpha == 1.0 {
            return Err(Error::prim(file, prim, IDENTITY_LAYOUT));
        }
        Ok(())
    }

    /// The core settings (without the mask, which the processor reads from the mesh).
    pub fn core(&self) -> patchrelax::Settings {
        let base = if self.literal { patchrelax::Settings::literal() } else { patchrelax::Settings::default() };
        patchrelax::Settings {
            iterations: self.iterations,
            alpha: self.alpha,
            surface_blend: self.surface_blend,
            step: self.step,
            pin_boundary: self.pin_boundary,
            // 0 is the schema's "off"; negative values reach the core's range check.
            tolerance: (self.tolerance != 0.0).then_some(self.tolerance),
            // `auto` is the mode's default: plain iterations for the talk's method.
            acceleration: match (self.acceleration, self.literal) {
                (Acceleration::Auto, true) => Acceleration::Off,
                (a, _) => a,
            },
            max_face_turn: self.max_face_turn,
            pass_band: self.pass_band,
            mask_mode: self.mask_mode,
            rotation_smoothing: self.rotation_smoothing.unwrap_or(base.rotation_smoothing),
            weld_seams: self.weld_seams.unwrap_or(base.weld_seams),
            divergence_guard: self.divergence_guard.unwrap_or(base.divergence_guard),
            transfer: self.transfer.unwrap_or(base.transfer),
            hold_rigid: self.hold_rigid.unwrap_or(base.hold_rigid),
            ..base
        }
    }

    /// The core rest settings (what `patchrelax::Rest` is built with).
    pub fn rest(&self) -> patchrelax::RestSettings {
        let base = if self.literal { patchrelax::RestSettings::literal() } else { patchrelax::RestSettings::default() };
        patchrelax::RestSettings {
            rotation_mode: self.rotation_mode,
            layout_prefilter: self.layout_prefilter,
            boundary_weights: self.boundary_weights.unwrap_or(base.boundary_weights),
            ..base
        }
    }
}

/// An envelope must lie in [0, 1] (NaN does not); `Err` is the reason.
pub fn check_envelope(e: f64) -> std::result::Result<(), String> {
    if (0.0..=1.0).contains(&e) { Ok(()) } else { Err(format!("envelope {e} is outside [0, 1]")) }
}

/// The envelope of each of `times` (`None`: the default time): `--envelope` when given, else
/// `patchRelax:envelope` read at each time when it is time-sampled, else `settings.envelope` for all. Each value is
/// checked; the error names the attribute and the time.
pub fn envelopes(
    input: &Input,
    prim: &usd::Prim,
    settings: &PrimSettings,
    overridden: bool,
    times: Option<&[f64]>,
) -> Result<Vec<f64>> {
    let path = prim.path().as_str();
    let name = "patchRelax:envelope";
    let attr = prim.attribute(name);
    let sampled = !overridden && attr.num_time_samples().map_err(|e| input.attr_err(path, name, &e))? > 0;
    let Some(times) = times.filter(|_| sampled) else {
        return Ok(vec![settings.envelope; times.map_or(1, <[f64]>::len)]);
    };
    let reader = Reader { input, prim, path };
    let query = attr.query();
    let sample_times = attr.time_sample_times().map_err(|e| input.attr_err(path, name, &e))?;
    // The sample at stage time `at` as a double (`None`: blocked).
    let sample = |at: f64| -> Result<Option<f64>> {
        let value = query.get_at::<Value>(usd::TimeCode::new(at)).map_err(|e| input.attr_err(path, name, &e))?;
        // NaN passes here, so the range check below names its time.
        value.filter(|v| !v.is_value_block()).map(|v| reader.as_number("envelope", v)).transpose()
    };
    times
        .iter()
        .map(|&t| {
            // Interpolated here, as pxr does for a double: openusd 0.6.0 holds samples its text parser kept as
            // ints (`{1: 0, 4: 1}`, pxr's usual spelling) instead of interpolating them.
            let value = match bracketing(&sample_times, t) {
                Some((lo, hi)) if lo < hi => match (sample(lo)?, sample(hi)?) {
                    (Some(a), Some(b)) => {
                        let alpha = (t - lo) / (hi - lo);
                        Some((1.0 - alpha) * a + alpha * b)
                    }
                    (a, _) => a, // a block on either side holds the lower sample (pxr)
                },
                _ => sample(t)?,
            };
            let e = value.unwrap_or(settings.envelope);
            check_envelope(e).map_err(|reason| reader.bad("envelope", format!("{reason} at time {t}")))?;
            Ok(e)
        })
        .collect()
}

/// The sample times bracketing `t` in sorted `times`: equal at or beyond an end or on a sample.
fn bracketing(times: &[f64], t: f64) -> Option<(f64, f64)> {
    let (first, last) = (*times.first()?, *times.last()?);
    if t <= first {
        return Some((first, first));
    }
    if t >= last {
        return Some((last, last));
    }
    let i = times.partition_point(|&s| s < t);
    Some(if times[i] == t { (t, t) } else { (times[i - 1], times[i]) })
}

/// Parse a `patchRelax:rotationMode` token (the core's name table).
pub fn parse_rotation_mode(s: &str) -> Option<RotationMode> {
    RotationMode::parse(s)
}

/// Parse a `patchRelax:layout` token.
pub fn parse_layout(s: &str) -> Option<Layout> {
    match s {
        "current" => Some(Layout::Current),
        "restPrim" => Some(Layout::RestPrim),
        "restTime" => Some(Layout::RestTime),
        "restAttr" => Some(Layout::RestAttr),
        _ => None,
    }
}

/// Reads `patchRelax:*` attributes of one prim with type checks.
struct Reader<'a> {
    input: &'a Input,
    prim: &'a usd::Prim,
    path: &'a str,
}

impl Reader<'_> {
    fn value(&self, name: &str) -> Result<Option<Value>> {
        let attr_name = format!("patchRelax:{name}");
        default_or_earliest(&self.prim.attribute(attr_name.as_str()))
            .map_err(|e| self.input.attr_err(self.path, &attr_name, &e))
    }

    fn bad(&self, name: &str, reason: impl Into<String>) -> Error {
        Error::attribute(&self.input.file, self.path, &format!("patchRelax:{name}"), reason)
    }

    /// A whole number from 0 to `u32::MAX`; `what` names it in the error (e.g. "iteration count").
    fn int(&self, name: &str, what: &str) -> Result<Option<u32>> {
        let Some(v) = self.value(name)? else { return Ok(None) };
        let i: i64 = match v {
            Value::Int(i) => i as i64,
            Value::Int64(i) => i,
            Value::Uint(i) => i as i64,
            Value::Uint64(i) => i.min(i64::MAX as u64) as i64,
            Value::Uchar(i) => i as i64,
            other => return Err(self.bad(name, format!("expected an int, found {}", type_of(&other)))),
        };
        u32::try_from(i).map(Some).map_err(|_| self.bad(name, format!("{i} is not a valid {what}")))
    }

    fn double(&self, name: &str) -> Result<Option<f64>> {
        let Some(v) = self.value(name)? else { return Ok(None) };
        self.as_double(name, v).map(Some)
    }

    fn as_double(&self, name: &str, v: Value) -> Result<f64> {
        let d = self.as_number(name, v)?;
        if !d.is_finite() {
            return Err(self.bad(name, format!("{d} is not finite")));
        }
        Ok(d)
    }

    /// A number of any numeric type, as a double (NaN and infinities included).
    fn as_number(&self, name: &str, v: Value) -> Result<f64> {
        let d = match v {
            Value::Double(d) => d,
            Value::Float(f) => f as f64,
            Value::Half(h) => h.to_f64(),
            Value::Int(i) => i as f64,
            Value::Int64(i) => i as f64,
            Value::TimeCode(t) => t.value(),
            other => return Err(self.bad(name, format!("expected a double, found {}", type_of(&other)))),
        };
        Ok(d)
    }

    fn bool(&self, name: &str) -> Result<Option<bool>> {
        match self.value(name)? {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(b)),
            Some(Value::Int(i)) if i == 0 || i == 1 => Ok(Some(i == 1)),
            Some(other) => Err(self.bad(name, format!("expected a bool, found {}", type_of(&other)))),
        }
    }

    /// The core's value named by token `v` (its `Named` table); `what` names the setting in the error.
    fn named<T: Named>(&self, name: &str, what: &str, v: &str) -> Result<T> {
        T::parse(v).ok_or_else(|| self.bad(name, format!("unknown {what} \"{v}\" (allowed: {})", T::choices())))
    }

    /// The core's range check of the one setting `s` holds away from its defaults, as an error naming the attribute.
    fn in_range(&self, name: &str, s: &patchrelax::Settings) -> Result<()> {
        s.validate(0).map_err(|e| match e {
            patchrelax::Error::BadSetting { value, reason, .. } => self.bad(name, format!("{value} {reason}")),
            other => self.bad(name, other.to_string()),
        })
    }

    fn token(&self, name: &str) -> Result<Option<String>> {
        match self.value(name)? {
            None => Ok(None),
            Some(v) => match v.as_str() {
                Some(s) => Ok(Some(s.to_owned())),
                None => Err(self.bad(name, format!("expected a token, found {}", type_of(&v)))),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_override_selects_layout() {
        let mut s = PrimSettings::default();
        s.apply(&Overrides { rest: Some(RestOverride::Time(3.0)), alpha: Some(0.5), ..Default::default() });
        assert_eq!((s.layout, s.rest_time, s.alpha), (Layout::RestTime, Some(3.0), 0.5));
        s.apply(&Overrides { rest: Some(RestOverride::Attr("primvars:pref".into())), ..Default::default() });
        assert_eq!((s.layout, s.rest_attr.as_str()), (Layout::RestAttr, "primvars:pref"));
    }

    #[test]
    fn identity_and_zero_iterations_are_refused() {
        let s = PrimSettings { layout: Layout::Current, ..PrimSettings::default() };
        let msg = s.check("f.usda", "/m").unwrap_err().to_string();
        assert!(msg.contains("identity") && msg.contains("alpha below 1") && !msg.contains("--"), "{msg}");
        assert!(PrimSettings { alpha: 0.0, ..s.clone() }.check("f", "/m").is_ok());
        assert!(PrimSettings { iterations: 0, ..PrimSettings::default() }.check("f", "/m").is_err());
    }

    /// The settings `patchrelax relax` would read from a one-mesh stage authoring `attrs` (usda lines), with
    /// `overrides`; the stage is written to a temporary folder and opened with openusd.
    fn read_authored(tag: &str, attrs: &str, overrides: &Overrides) -> Result<PrimSettings> {
        let dir = std::env::temp_dir().join(format!("patchrelax-schema-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("in.usda");
        let text = format!("#usda 1.0\ndef Mesh \"m\" (prepend apiSchemas = [\"PatchRelaxAPI\"])\n{{\n{attrs}\n}}\n");
        std::fs::write(&file, text).unwrap();
        let input = crate::read::open(&file).unwrap();
        let prim = input.prim("/m").unwrap();
        let out = PrimSettings::read_except(&input, &prim, overrides).map(|mut s| {
            s.apply(overrides);
            s
        });
        std::fs::remove_dir_all(&dir).unwrap();
        out
    }

    #[test]
    fn issue12_attributes_are_read_and_reach_the_core() {
        let attrs = r#"
            uniform token patchRelax:acceleration = "nesterov"
            uniform double patchRelax:maxFaceTurn = 45
            uniform double patchRelax:passBand = 0.1
            uniform int patchRelax:layoutPrefilter = 7
            uniform token patchRelax:boundaryWeights = "mirrored"
            uniform bool patchRelax:rotationSmoothing = 0
            uniform bool patchRelax:weldSeams = 0
            uniform bool patchRelax:divergenceGuard = 0"#;
        let s = read_authored("all", attrs, &Overrides::default()).unwrap();
        let (core, rest) = (s.core(), s.rest());
        assert_eq!((core.acceleration, core.max_face_turn, core.pass_band), (Acceleration::Nesterov, Some(45.0), 0.1));
        assert_eq!((rest.layout_prefilter, rest.boundary_weights), (7, BoundaryWeights::Mirrored));
        assert!(!core.rotation_smoothing && !core.weld_seams && !core.divergence_guard);
        // Everything else keeps the stabilised defaults.
        let d = patchrelax::Settings::default();
        assert_eq!((core.surface_mode, rest.anchor), (d.surface_mode, patchrelax::RestSettings::default().anchor));

        // Unauthored: the schema fallbacks, which are the core's defaults.
        let none = read_authored("none", "", &Overrides::default()).unwrap();
        assert_eq!(none, PrimSettings::default());
        assert_eq!((none.core(), none.rest()), (d, patchrelax::RestSettings::default()));
        // maxFaceTurn 0 is off.
        let off = read_authored("off", "uniform double patchRelax:maxFaceTurn = 0", &Overrides::default()).unwrap();
        assert_eq!(off.core().max_face_turn, None);
        // A flag of 0 switches an authored limit off.
        let o = Overrides { max_face_turn: Some(0.0), ..Overrides::default() };
        let flag_off = read_authored("flag", "uniform double patchRelax:maxFaceTurn = 45", &o).unwrap();
        assert_eq!(flag_off.core().max_face_turn, None);
    }

    #[test]
    fn flags_override_the_issue12_attributes_and_literal_skips_the_stabilisers() {
        let attrs = r#"
            uniform token patchRelax:acceleration = "nesterov"
            uniform double patchRelax:maxFaceTurn = -5
            uniform double patchRelax:passBand = 3
            uniform int patchRelax:layoutPrefilter = -1
            uniform token patchRelax:boundaryWeights = "mirrored"
            uniform bool patchRelax:weldSeams = 1"#;
        let o = Overrides {
            acceleration: Some(Acceleration::Off),
            max_face_turn: Some(30.0),
            pass_band: Some(0.05),
            layout_prefilter: Some(2),
            ..Overrides::default()
        };
        // A bad authored value under an override is not read, so not an error.
        let s = read_authored("over", attrs, &o).unwrap();
        assert_eq!(
            (s.acceleration, s.max_face_turn, s.pass_band, s.layout_prefilter),
            (Acceleration::Off, Some(30.0), 0.05, 2)
        );
        assert_eq!((s.boundary_weights, s.weld_seams), (Some(BoundaryWeights::Mirrored), Some(true)));
        // --literal: the stabilisation attributes are not read; the talk's values apply, unless a flag names one.
        let lit = Overrides { literal: Some(true), boundary_weights: Some(BoundaryWeights::Curled), ..o };
        let s = read_authored("literal", attrs, &lit).unwrap();
        assert_eq!((s.weld_seams, s.core().weld_seams, s.core().divergence_guard), (None, false, false));
        assert_eq!(s.rest().boundary_weights, BoundaryWeights::Curled);
        assert_eq!(s.rest().anchor, patchrelax::Anchor::First);
    }

    #[test]
    fn bad_issue12_values_name_the_prim_and_the_attribute() {
        let cases = [
            (
                r#"uniform token patchRelax:acceleration = "chebyshev""#,
                "patchRelax:acceleration",
                "unknown acceleration \"chebyshev\" (allowed: \"auto\", \"off\", \"nesterov\")",
            ),
            (
                "uniform double patchRelax:maxFaceTurn = -45",
                "patchRelax:maxFaceTurn",
                "-45 must lie in (0, 180] degrees",
            ),
            (
                "uniform double patchRelax:maxFaceTurn = 200",
                "patchRelax:maxFaceTurn",
                "200 must lie in (0, 180] degrees",
            ),
            ("uniform double patchRelax:passBand = 1", "patchRelax:passBand", "1 must lie in [0, 0.1]"),
            ("uniform double patchRelax:passBand = -0.1", "patchRelax:passBand", "-0.1 must lie in [0, 0.1]"),
            (
                "uniform int patchRelax:layoutPrefilter = -3",
                "patchRelax:layoutPrefilter",
                "-3 is not a valid number of smoothing pairs",
            ),
            (
                r#"uniform token patchRelax:boundaryWeights = "halfDisk""#,
                "patchRelax:boundaryWeights",
                "unknown boundary weights \"halfDisk\"",
            ),
            ("uniform int patchRelax:weldSeams = 2", "patchRelax:weldSeams", "expected a bool"),
            (r#"uniform string patchRelax:divergenceGuard = "yes""#, "patchRelax:divergenceGuard", "expected a bool"),
        ];
        for (k, (attr_line, attr, want)) in cases.into_iter().enumerate() {
            let msg = read_authored(&format!("bad{k}"), attr_line, &Overrides::default()).unwrap_err().to_string();
            assert!(msg.contains(&format!("/m.{attr}: ")) && msg.contains(want), "{attr_line}: {msg}");
        }
    }

    #[test]
    fn tokens_parse() {
        assert_eq!(parse_layout("restAttr"), Some(Layout::RestAttr));
        assert_eq!(parse_layout("rest"), None);
        assert_eq!(parse_rotation_mode("fit"), Some(RotationMode::Fit));
    }
}
