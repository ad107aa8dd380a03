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
//! | `patchRelax:maxFaceTurn` | double, degrees in (0, 180] | 0 (off: no fold-free limit; the report records 0) |
//! | `patchRelax:passBand` | double in [0, 0.1] | 0 (off: plain smoothing) |
//! | `patchRelax:layoutPrefilter` | int | 0 (off) |
//! | `patchRelax:boundaryWeights` | token `curled`/`mirrored`/`halfdisk` | `curled` |
//! | `patchRelax:rotationSmoothing` | bool | true |
//! | `patchRelax:weldSeams` | bool | true |
//! | `patchRelax:divergenceGuard` | bool | true |
//! | `patchRelax:transfer` | token `spokes`/`offset` | `spokes` |
//! | `patchRelax:holdRigid` | bool | true |
//! | `patchRelax:anchor` | token `tangential`/`first` | `tangential` |
//! | `patchRelax:surfaceMode` | token `tangent`/`lift` | `tangent` |
//! | `patchRelax:literal` | bool | false (true: the talk's method, `patchrelax::Settings::literal()`) |
//!
//! Each is a row of the core's settings table (`patchrelax::settings::table`), which a test checks this file's
//! reader and `schemas/schema.usda` against.
//!
//! The eight from `boundaryWeights` to `surfaceMode` are fixes the talk does not have: with `--literal` (the talk's
//! method) they are not read, and take the literal values (`halfdisk`, false, false, false, `offset`, false, `first`,
//! `lift`) unless a command-line flag (`--boundary-weights`, ..., `--surface-mode`) names them. An authored `literal` is the talk's method too, under the fixes authored with it.
//! The enum tokens are the core's names (`patchrelax::Named`), the ones the CLI, recipes, C++ and Python use; a
//! value outside an attribute's range is refused naming the prim and the attribute, with the core's reason.

use crate::error::{Error, Result};
use crate::input::read::{Input, default_or_earliest, type_of};
use openusd::sdf::Value;
use openusd::usd;
use patchrelax::settings::table::{self, Field, MODE_DEFAULTS, Setting, Value as Given};
use patchrelax::{Acceleration, Anchor, BoundaryWeights, MaskMode, Named, RotationMode, SurfaceMode, Transfer};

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

impl Named for Layout {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("current", Layout::Current),
        ("restPrim", Layout::RestPrim),
        ("restTime", Layout::RestTime),
        ("restAttr", Layout::RestAttr),
    ];
}

impl Layout {
    /// The schema token.
    pub fn token(self) -> &'static str {
        self.name()
    }
}

/// The settings a prim holds by the core table's names, one line each: the fields of [`PrimSettings`] and
/// [`Overrides`], their fallbacks, their reading, overriding and resolving into the core's settings are generated
/// from this list (`plain` rows hold their value; `mode` rows hold `None` for the mode's default, see
/// [`table::MODE_DEFAULTS`]). A test checks the list against the table.
macro_rules! prim_settings {
    (
        plain { $( $(#[$pm:meta])* $p:ident = $pn:literal : $pt:ty, )* }
        mode { $( $(#[$mm:meta])* $m:ident = $mn:literal : $mt:ty, )* }
    ) => {
        /// The settings of one prim after fallbacks and overrides, as recorded in the output layer and the report.
        #[derive(Debug, Clone, PartialEq, serde::Serialize)]
        #[serde(rename_all = "camelCase")]
        pub struct PrimSettings {
            $( $(#[$pm])* pub $p: $pt, )*
            pub layout: Layout,
            /// Target of `patchRelax:restPrim` (or `--rest-prim`).
            pub rest_prim: Option<String>,
            /// `patchRelax:restTime` (or `--rest-time`).
            pub rest_time: Option<f64>,
            pub rest_attr: String,
            $( $(#[$mm])* pub $m: Option<$mt>, )*
            /// Which of the mode-dependent settings were neither authored nor overridden (see [`MODELING`]).
            #[serde(skip)]
            pub unset: Unset,
        }

        /// Command-line (or recipe) settings; `None` keeps the authored value (or the fallback).
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct Overrides {
            $( pub $p: Option<$pt>, )*
            $( pub $m: Option<$mt>, )*
            /// The rest source (the four are mutually exclusive).
            pub rest: Option<RestOverride>,
        }

        /// The table rows a prim holds by name ([`PrimSettings::put`], [`Overrides::put`]), in the schema's order.
        pub const HELD: &[&str] = &[$($pn,)* $($mn,)*];

        impl Default for PrimSettings {
            /// The schema fallbacks (the table's, which are the core's defaults).
            fn default() -> Self {
                let fallback = |name| table::row(name).and_then(Setting::fallback_value).expect("a table fallback");
                PrimSettings {
                    $( $p: Field::from_value(&fallback($pn)).expect("a fallback of the field's type"), )*
                    layout: Layout::RestPrim,
                    rest_prim: None,
                    rest_time: None,
                    rest_attr: "primvars:rest".to_owned(),
                    $( $m: None, )*
                    unset: Unset::default(),
                }
            }
        }

        impl PrimSettings {
            /// The held settings by name (the `mode` ones only where given), for [`table::resolve`].
            pub fn values(&self) -> Vec<(&'static str, Given)> {
                #[allow(unused_mut)]
                let mut out = vec![$( ($pn, Field::to_value(&self.$p)), )*];
                $( if let Some(v) = &self.$m { out.push(($mn, Field::to_value(v))); } )*
                out
            }

            /// Set the held setting `name`; `Err`: `v` is not of its type.
            pub fn put(&mut self, name: &str, v: &Given) -> std::result::Result<(), String> {
                match name {
                    $( $pn => self.$p = Field::from_value(v)?, )*
                    $( $mn => self.$m = Some(Field::from_value(v)?), )*
                    _ => return Err(format!("{name} is not a setting of a prim")),
                }
                self.unset.given(name);
                Ok(())
            }
        }

        impl Overrides {
            /// The given settings by name.
            pub fn values(&self) -> Vec<(&'static str, Given)> {
                let mut out = Vec::new();
                $( if let Some(v) = &self.$p { out.push(($pn, Field::to_value(v))); } )*
                $( if let Some(v) = &self.$m { out.push(($mn, Field::to_value(v))); } )*
                out
            }

            /// Give the setting `name`; `Err`: not a held setting, or `v` is not of its type.
            pub fn put(&mut self, name: &str, v: &Given) -> std::result::Result<(), String> {
                match name {
                    $( $pn => self.$p = Some(Field::from_value(v)?), )*
                    $( $mn => self.$m = Some(Field::from_value(v)?), )*
                    _ => return Err(format!("{name} is not a setting of a prim")),
                }
                Ok(())
            }

            /// True when the setting `name` is given.
            pub fn has(&self, name: &str) -> bool {
                match name {
                    $( $pn => self.$p.is_some(), )*
                    $( $mn => self.$m.is_some(), )*
                    _ => false,
                }
            }
        }
    };
}

prim_settings! {
    plain {
        iterations = "iterations": u32,
        alpha = "alpha": f64,
        surface_blend = "surfaceBlend": f64,
        step = "step": f64,
        pin_boundary = "pinBoundary": bool,
        rotation_mode = "rotationMode": RotationMode,
        /// Empty: no mask.
        mask_primvar = "maskPrimvar": String,
        /// What the mask means (the core's `Settings::mask_mode`, default blend).
        mask_mode = "maskMode": MaskMode,
        /// Name of a `GeomSubset` child of the mesh whose vertices (a `point` subset) or whose faces' vertices (a
        /// `face` subset) never move; empty: none.
        pin_subset = "pinSubset": String,
        /// Output = input + envelope · (relaxed − input), at its default (else earliest sample). A time-sampled
        /// envelope is read per frame (see the report's frames); an override is one envelope for every frame.
        envelope = "envelope": f64,
        /// Stop a frame early once the longest step of an iteration is at most this many mean rest edge lengths
        /// (`iterations` stays the cap; default 0.001); 0: off.
        tolerance = "tolerance": f64,
        /// The method exactly as the talk describes it (`patchrelax::Settings::literal()`), for reference; false:
        /// the stabilised production defaults.
        literal = "literal": bool,
        /// The core's `Settings::acceleration` (default auto: plain iterations with `literal`).
        acceleration = "acceleration": Acceleration,
        /// Fold-free steps in degrees (the core's `Settings::max_face_turn`); 0: off.
        max_face_turn = "maxFaceTurn": f64,
        /// Span-aware λ|μ smoothing with Taubin's pass-band `k_PB` (`patchrelax::Settings::pass_band`); 0: off.
        pass_band = "passBand": f64,
        /// Taubin λ|μ pairs applied to the rest before its precompute (`RestSettings::layout_prefilter`); 0: off.
        layout_prefilter = "layoutPrefilter": u32,
    }
    // The stabilisation fixes beyond the talk and the rigging mode's transfer and hold: `None` is the mode's
    // default (the stabilised one; the talk's with `literal`, and `--literal` does not read their attributes).
    mode {
        /// The boundary star weights (`RestSettings::boundary_weights`); `None`: curled (half-disk with literal).
        boundary_weights = "boundaryWeights": BoundaryWeights,
        /// `Settings::rotation_smoothing`; `None`: on (off with literal).
        rotation_smoothing = "rotationSmoothing": bool,
        /// `Settings::weld_seams`; `None`: on (off with literal).
        weld_seams = "weldSeams": bool,
        /// `Settings::divergence_guard`; `None`: on (off with literal).
        divergence_guard = "divergenceGuard": bool,
        /// `Settings::transfer`; `None`: spokes (offset with literal).
        transfer = "transfer": Transfer,
        /// `Settings::hold_rigid`; `None`: on (off with literal).
        hold_rigid = "holdRigid": bool,
        /// The frames' anchor spoke (`RestSettings::anchor`); `None`: tangential (first with literal).
        anchor = "anchor": Anchor,
        /// The surface-constrained target (`Settings::surface_mode`); `None`: tangent (lift with literal).
        surface_mode = "surfaceMode": SurfaceMode,
    }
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

impl Unset {
    /// The setting `name` was authored or overridden.
    fn given(&mut self, name: &str) {
        match name {
            "iterations" => self.iterations = false,
            "tolerance" => self.tolerance = false,
            "passBand" => self.pass_band = false,
            "layoutPrefilter" => self.layout_prefilter = false,
            _ => {}
        }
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

/// The settings read with the core's range check, so that their error names the attribute (the others are
/// checked by the core when the prim is relaxed).
const CHECKED_WHEN_READ: [&str; 2] = ["maxFaceTurn", "passBand"];

impl PrimSettings {
    /// Read the authored settings of `prim` (fallbacks for what is not authored). Works on any prim: a mesh
    /// passed with `--prim` need not apply the schema.
    pub fn read(input: &Input, prim: &usd::Prim) -> Result<Self> {
        let mut s = Self::read_except(input, prim, &Overrides::default())?;
        s.settle_mode_fallbacks();
        Ok(s)
    }

    /// Give the settings that were neither authored nor overridden the fallback of the mode the layout selects:
    /// [`MODELING`] for layout `current`, the schema's otherwise; with `literal` the talk's iteration rule, 20
    /// iterations (§1's K), every one run.
    pub fn settle_mode_fallbacks(&mut self) {
        let modeling = self.layout == Layout::Current;
        let smoothing = modeling && self.alpha == 0.0;
        let u = self.unset;
        let (iterations, tolerance) = if self.literal {
            (patchrelax::Settings::literal().iterations, 0.0)
        } else if modeling {
            (MODELING.iterations, MODELING.tolerance)
        } else {
            (patchrelax::settings::DEFAULT_ITERATIONS, patchrelax::settings::DEFAULT_TOLERANCE)
        };
        if u.iterations {
            self.iterations = iterations;
        }
        if u.tolerance {
            self.tolerance = tolerance;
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
        // The talk's method has none of the stabilisation fixes: --literal does not read their attributes.
        let literal = o.literal == Some(true);
        for &name in HELD.iter().filter(|n| !(o.has(n) || literal && MODE_DEFAULTS.contains(n))) {
            let row = table::row(name).expect("a held setting is a table row");
            let value = if name == "envelope" { reader.envelope()? } else { table::read(&reader, row)? };
            let Some(v) = value else { continue };
            if CHECKED_WHEN_READ.contains(&name) {
                reader
                    .in_range(name, &table::resolve(false, [(name, v.clone())]).map_err(|r| reader.bad(name, r))?.1)?;
            }
            s.put(name, &v).map_err(|reason| reader.bad(name, reason))?;
        }
        if o.rest.is_none()
            && let Some(v) = reader.token("layout")?
        {
            s.layout = Layout::parse(&v).ok_or_else(|| {
                reader.bad("layout", format!("unknown layout \"{v}\" (allowed: {})", Layout::choices()))
            })?;
        }
        // An authored restTime still picks the sample of an overriding rest prim or rest attribute.
        if !matches!(o.rest, Some(RestOverride::Time(_))) {
            s.rest_time = reader.double("restTime")?;
        }
        if o.rest.is_some() {
            return Ok(s);
        }
        if let Some(v) = reader.token("restAttr")? {
            s.rest_attr = v;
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

    /// Apply command-line overrides. A rest override also selects the matching layout.
    pub fn apply(&mut self, o: &Overrides) {
        for (name, v) in o.values() {
            self.put(name, &v).expect("an override holds a value of its setting's type");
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

    /// The core's rest and per-run settings (without the mask, which the processor reads from the mesh), resolved
    /// as every front end resolves them ([`table::resolve`]).
    fn resolved(&self) -> (patchrelax::RestSettings, patchrelax::Settings) {
        table::resolve(self.literal, self.values()).expect("held values are of their settings' types")
    }

    /// The core settings (without the mask, which the processor reads from the mesh).
    pub fn core(&self) -> patchrelax::Settings {
        self.resolved().1
    }

    /// The core rest settings (what `patchrelax::Rest` is built with).
    pub fn rest(&self) -> patchrelax::RestSettings {
        self.resolved().0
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

/// A prim's `patchRelax:` attributes as the table's values.
impl table::Source for Reader<'_> {
    type Error = Error;
    fn count(&self, row: &Setting) -> Result<Option<u32>> {
        let what = match row.name {
            "iterations" => "iteration count".to_owned(),
            "layoutPrefilter" => "number of smoothing pairs".to_owned(),
            _ => row.words(),
        };
        self.int(row.name, &what)
    }
    fn number(&self, row: &Setting) -> Result<Option<f64>> {
        self.double(row.name)
    }
    fn bool(&self, row: &Setting) -> Result<Option<bool>> {
        Reader::bool(self, row.name)
    }
    fn text(&self, row: &Setting) -> Result<Option<String>> {
        self.token(row.name)
    }
    fn refuse(&self, row: &Setting, reason: String) -> Error {
        self.bad(row.name, reason)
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

    /// `patchRelax:envelope` at its default, else its earliest sample; a value outside [0, 1] taken from the
    /// earliest sample (no default) is named with its time.
    fn envelope(&self) -> Result<Option<Given>> {
        let name = "envelope";
        let Some(v) = self.value(name)?.map(|v| self.as_number(name, v)).transpose()? else { return Ok(None) };
        if let Err(reason) = check_envelope(v) {
            let attr = self.prim.attribute("patchRelax:envelope");
            let from_default = attr.get::<Value>().ok().flatten().is_some_and(|d| !d.is_value_block());
            let first = attr.time_sample_times().ok().and_then(|t| t.first().copied());
            if let (false, Some(t)) = (from_default, first) {
                return Err(self.bad(name, format!("{reason} at time {t} (its earliest sample)")));
            }
        }
        Ok(Some(Given::Number(v)))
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
    use patchrelax::settings::table::Kind;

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
        let input = crate::input::read::open(&file).unwrap();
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
            (Acceleration::Off, 30.0, 0.05, 2)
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

    /// The `patchRelax:` properties of schemas/schema.usda: name, USD type, fallback (empty: none) and allowed
    /// tokens, parsed from the file.
    fn schema_properties() -> Vec<(String, String, String, Vec<String>)> {
        let text = include_str!("../../../schemas/schema.usda");
        let mut out: Vec<(String, String, String, Vec<String>)> = Vec::new();
        for line in text.lines().map(str::trim) {
            if let Some(tokens) = line.strip_prefix("allowedTokens = [") {
                let tokens = tokens.trim_end_matches(']').split(',').map(|t| t.trim().trim_matches('"').to_owned());
                out.last_mut().expect("allowedTokens follows its attribute").3 = tokens.collect();
                continue;
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            let types = ["int", "double", "bool", "token", "rel"];
            let Some(at) = words.iter().position(|w| w.starts_with("patchRelax:")) else { continue };
            if at == 0 || !types.contains(&words[at - 1]) {
                continue; // a doc line naming an attribute
            }
            let name = words[at].trim_start_matches("patchRelax:").to_owned();
            let fallback = match words.get(at + 1) {
                Some(&"=") => words[at + 2].to_owned(),
                _ => String::new(),
            };
            out.push((name, words[at - 1].to_owned(), fallback, Vec::new()));
        }
        out
    }

    #[test]
    fn schema_usda_has_every_setting_of_the_table_with_its_fallback() {
        use patchrelax::settings::table::{TABLE, front};
        let props = schema_properties();
        let rows: Vec<_> = TABLE.iter().filter(|r| r.in_front(front::SCHEMA)).collect();
        for row in &rows {
            let (_, ty, fallback, tokens) = props
                .iter()
                .find(|(n, ..)| n == row.name)
                .unwrap_or_else(|| panic!("schemas/schema.usda lacks {}", row.attribute()));
            let want_ty = match row.kind {
                Kind::Count => "int",
                Kind::Number => "double",
                Kind::Bool => "bool",
                Kind::Name(_) | Kind::Text => "token",
                Kind::Path => "rel",
            };
            assert_eq!(ty, want_ty, "{}", row.name);
            assert_eq!(fallback, row.fallback, "the fallback of {}", row.attribute());
            if let Kind::Name(names) = row.kind {
                assert_eq!(tokens, &names.iter().collect::<Vec<_>>(), "allowedTokens of {}", row.name);
            }
        }
        let layout = props.iter().find(|(n, ..)| n == "layout").unwrap();
        assert_eq!(layout.3, Layout::NAMES.iter().map(|(n, _)| *n).collect::<Vec<_>>());
        assert_eq!(props.len(), rows.len(), "schema.usda has properties the table lacks");
        // The prim settings hold every schema row but the rest source's four (read by hand).
        let by_hand = ["layout", "restPrim", "restTime", "restAttr"];
        let mut held: Vec<&str> = rows.iter().map(|r| r.name).filter(|n| !by_hand.contains(n)).collect();
        let mut got = HELD.to_vec();
        held.sort();
        got.sort();
        assert_eq!(held, got, "the rows PrimSettings holds");
        // Unauthored, a prim has the schema's fallbacks, which are the core's defaults.
        let d = PrimSettings::default();
        assert_eq!((d.core(), d.rest()), (patchrelax::Settings::default(), patchrelax::RestSettings::default()));
    }

    #[test]
    fn an_authored_literal_is_the_talks_method_under_the_authored_fixes() {
        let lit = read_authored("lit", "uniform bool patchRelax:literal = 1", &Overrides::default()).unwrap();
        let mut lit = lit;
        lit.settle_mode_fallbacks();
        assert_eq!((lit.core(), lit.rest()), (patchrelax::Settings::literal(), patchrelax::RestSettings::literal()));
        let attrs = "uniform bool patchRelax:literal = 1\nuniform bool patchRelax:weldSeams = 1";
        let fixed = read_authored("litfix", attrs, &Overrides::default()).unwrap();
        assert!(fixed.core().weld_seams && !fixed.core().divergence_guard);
        // --literal does not read the fixes; a flag switches an authored literal off.
        let flag = Overrides { literal: Some(true), ..Overrides::default() };
        assert!(!read_authored("litflag", attrs, &flag).unwrap().core().weld_seams);
        let off = Overrides { literal: Some(false), ..Overrides::default() };
        assert_eq!(read_authored("litoff", attrs, &off).unwrap().core().surface_mode, patchrelax::SurfaceMode::Tangent);
    }

    #[test]
    fn anchor_and_surface_mode_are_attributes_like_the_other_fixes() {
        let attrs = "uniform token patchRelax:anchor = \"first\"\nuniform token patchRelax:surfaceMode = \"lift\"";
        let s = read_authored("anchor", attrs, &Overrides::default()).unwrap();
        assert_eq!(
            (s.rest().anchor, s.core().surface_mode),
            (patchrelax::Anchor::First, patchrelax::SurfaceMode::Lift)
        );
        let none = read_authored("anchor0", "", &Overrides::default()).unwrap();
        assert_eq!(none.rest().anchor, patchrelax::Anchor::Tangential);
        let bad = read_authored("anchor1", "uniform token patchRelax:anchor = \"last\"", &Overrides::default());
        let msg = bad.unwrap_err().to_string();
        assert!(
            msg.contains("/m.patchRelax:anchor: unknown anchor \"last\" (allowed: \"tangential\", \"first\")"),
            "{msg}"
        );
        // --literal does not read them; a flag names one on top of it.
        let lit = Overrides {
            literal: Some(true),
            surface_mode: Some(patchrelax::SurfaceMode::Tangent),
            ..Overrides::default()
        };
        let s = read_authored("anchor2", "uniform token patchRelax:anchor = \"tangential\"", &lit).unwrap();
        assert_eq!(
            (s.rest().anchor, s.core().surface_mode),
            (patchrelax::Anchor::First, patchrelax::SurfaceMode::Tangent)
        );
    }

    #[test]
    fn tokens_parse() {
        assert_eq!(Layout::parse("restAttr"), Some(Layout::RestAttr));
        assert_eq!(Layout::parse("rest"), None);
        assert_eq!(Layout::RestPrim.token(), "restPrim");
    }
}
