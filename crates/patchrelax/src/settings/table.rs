//! The one table of the settings every front end offers: the `PatchRelaxAPI` attributes (`schemas/schema.usda`),
//! the `patchrelax relax` flags, the recipe keys, `patchrelax info`, the Python keywords and the C++ `Settings`.
//!
//! A row names the setting in each front end, its type, fallback, range and a one-line doc. The core's own
//! settings are read and written by name here ([`set`], [`get`]), and [`resolve`] turns the values a front end was
//! given into the core's settings on the base of the mode (production or [`Settings::literal`]), so every front
//! end resolves them the same way. Each front end checks its settings against this table in a test, which fails
//! when one lacks a row.
//!
//! **Off.** A setting that can be switched off (`tolerance`, `maxFaceTurn`, `passBand`, `layoutPrefilter`) is off
//! at 0 in every front end (the core's `None` for the two optional ones); Python also takes `None`.
//!
//! **Mode defaults.** The stabilisation switches (`boundaryWeights`, `rotationSmoothing`, `weldSeams`,
//! `divergenceGuard`, `transfer`, `holdRigid`, `anchor`, `surfaceMode`) and `acceleration "auto"` take the value of the mode when they are
//! not given: the production defaults, or the talk's with `literal`.

use super::{
    Acceleration, Anchor, BoundaryWeights, MaskMode, Named, RestSettings, RotationMode, Settings, SurfaceMode, Transfer,
};

/// How a setting's value is written.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// A whole number from 0 to `u32::MAX` (USD `int`).
    Count,
    /// A finite number (USD `double`).
    Number,
    /// True or false (USD `bool`).
    Bool,
    /// One of the names of a core enum (its [`Named`] table; USD `token` with `allowedTokens`).
    Name(Names),
    /// Free text: an attribute, primvar or subset name (USD `token`).
    Text,
    /// A prim path (USD relationship).
    Path,
}

/// The names of a [`Named`] enum, in its table's order (`Kind::Name`).
#[derive(Clone, Copy)]
pub struct Names(fn(usize) -> Option<&'static str>);

impl Names {
    /// The names of `T`.
    pub const fn of<T: Named>() -> Self {
        Names(|i| T::NAMES.get(i).map(|(n, _)| *n))
    }

    pub fn iter(self) -> impl Iterator<Item = &'static str> {
        (0..).map_while(self.0)
    }
}

impl std::fmt::Debug for Names {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// A setting's value as the front ends exchange it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum Value {
    Count(u32),
    Number(f64),
    Bool(bool),
    /// A name of [`Kind::Name`].
    Name(&'static str),
    Text(String),
}

impl Value {
    /// The value as `schemas/schema.usda` writes a fallback (bools as 0/1, names and text quoted).
    pub fn usda(&self) -> String {
        match self {
            Value::Count(n) => n.to_string(),
            Value::Number(x) => format!("{x}"),
            Value::Bool(b) => u8::from(*b).to_string(),
            Value::Name(s) => format!("\"{s}\""),
            Value::Text(s) => format!("\"{s}\""),
        }
    }
}

/// The front ends a row is offered in (bits of [`Setting::fronts`]).
pub mod front {
    /// A `patchRelax:` attribute of `schemas/schema.usda`, read by the USD processor.
    pub const SCHEMA: u8 = 1;
    /// A `patchrelax relax` flag.
    pub const CLI: u8 = 2;
    /// A key of a recipe's `settings`.
    pub const RECIPE: u8 = 4;
    /// A keyword of the Python `Relaxer`.
    pub const PYTHON: u8 = 8;
    /// A member of the C++ `patchrelax::Settings` (patchrelax.h) and the bridge's `FfiSettings`.
    pub const CXX: u8 = 16;
    /// Shown by `patchrelax info`.
    pub const INFO: u8 = 32;
    /// Every front end.
    pub const ALL: u8 = SCHEMA | CLI | RECIPE | PYTHON | CXX | INFO;
    /// The USD front ends (settings of a prim: its rest, mask and envelope, which the core takes as data).
    pub const USD: u8 = SCHEMA | CLI | RECIPE | INFO;
}

/// One setting: its name in every front end, type, fallback, range and doc.
#[derive(Debug, Clone, Copy)]
pub struct Setting {
    /// The attribute `patchRelax:NAME`, the recipe key and the name in `info` and the report (camelCase).
    pub name: &'static str,
    /// The `patchrelax relax` flag without its dashes.
    pub flag: &'static str,
    /// The Python keyword and the C++ member (snake_case).
    pub snake: &'static str,
    /// The front ends that offer it ([`front`] bits).
    pub fronts: u8,
    pub kind: Kind,
    /// The fallback as `schema.usda` writes it (empty: none); the core's default for the core's settings.
    pub fallback: &'static str,
    /// The accepted values, in words.
    pub range: &'static str,
    pub doc: &'static str,
}

impl Setting {
    /// The USD attribute (`patchRelax:NAME`).
    pub fn attribute(&self) -> String {
        format!("patchRelax:{}", self.name)
    }

    /// True when the row is offered in front end `f` (a [`front`] bit).
    pub fn in_front(&self, f: u8) -> bool {
        self.fronts & f != 0
    }

    /// A value of this row's kind parsed from text (a flag's argument); `Err` is the reason.
    pub fn parse(&self, text: &str) -> Result<Value, String> {
        let t = text.trim();
        match self.kind {
            Kind::Count => t
                .parse::<u32>()
                .map(Value::Count)
                .map_err(|_| format!("must be a whole number from 0 to {}, got {text:?}", u32::MAX)),
            Kind::Number => match t.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(Value::Number(x)),
                _ => Err(format!("must be a finite number, got {text:?}")),
            },
            Kind::Bool => match t {
                "true" => Ok(Value::Bool(true)),
                "false" => Ok(Value::Bool(false)),
                _ => Err(format!("must be true or false, got {text:?}")),
            },
            Kind::Name(names) => names.iter().find(|n| *n == t).map(Value::Name).ok_or_else(|| {
                let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
                format!("unknown {} \"{t}\" (allowed: {})", self.words(), quoted.join(", "))
            }),
            Kind::Text | Kind::Path => Ok(Value::Text(text.to_owned())),
        }
    }

    /// The fallback as a value (`None`: the row has none, e.g. `restTime`).
    pub fn fallback_value(&self) -> Option<Value> {
        if self.fallback.is_empty() {
            return None;
        }
        let text = self.fallback.trim_matches('"');
        let value = match self.kind {
            Kind::Bool => Ok(Value::Bool(text == "1")),
            Kind::Text | Kind::Path => Ok(Value::Text(text.to_owned())),
            _ => self.parse(text),
        };
        Some(value.expect("the table's fallbacks parse"))
    }

    /// The name in words, for messages ("boundaryWeights" → "boundary weights").
    pub fn words(&self) -> String {
        let mut out = String::new();
        for c in self.name.chars() {
            if c.is_ascii_uppercase() {
                out.push(' ');
                out.push(c.to_ascii_lowercase());
            } else {
                out.push(c);
            }
        }
        out
    }
}

/// The row named `name` (camelCase), if any.
pub fn row(name: &str) -> Option<&'static Setting> {
    TABLE.iter().find(|s| s.name == name)
}

/// A core setting's value (`u32`, `f64`, `bool`, an `Option<f64>` that is off at 0, or an enum with [`Named`]).
pub trait Field: Sized {
    fn to_value(&self) -> Value;
    /// `Err`: why `v` is not a value of this field.
    fn from_value(v: &Value) -> Result<Self, String>;
}

/// `Field` for the types a value holds as it is.
macro_rules! plain_fields {
    ($($t:ty => $variant:ident, $what:literal;)*) => {$(
        #[allow(clippy::clone_on_copy)]
        impl Field for $t {
            fn to_value(&self) -> Value {
                Value::$variant(self.clone())
            }
            fn from_value(v: &Value) -> Result<Self, String> {
                match v {
                    Value::$variant(x) => Ok(x.clone()),
                    other => Err(format!("expected {}, got {other:?}", $what)),
                }
            }
        }
    )*};
}
plain_fields! {
    u32 => Count, "a whole number";
    f64 => Number, "a number";
    bool => Bool, "true or false";
    String => Text, "text";
}

/// A front end's typed values by a row's name (a prim's attributes, a recipe's JSON object), read by [`read`].
pub trait Source {
    type Error;
    fn count(&self, row: &Setting) -> Result<Option<u32>, Self::Error>;
    fn number(&self, row: &Setting) -> Result<Option<f64>, Self::Error>;
    fn bool(&self, row: &Setting) -> Result<Option<bool>, Self::Error>;
    fn text(&self, row: &Setting) -> Result<Option<String>, Self::Error>;
    /// The error for the row's value, which is not one of its kind (`reason` says why).
    fn refuse(&self, row: &Setting, reason: String) -> Self::Error;
}

/// The value `source` gives for `row` (`None`: not given), checked against the row's kind.
pub fn read<S: Source>(source: &S, row: &Setting) -> Result<Option<Value>, S::Error> {
    Ok(match row.kind {
        Kind::Count => source.count(row)?.map(Value::Count),
        Kind::Number => source.number(row)?.map(Value::Number),
        Kind::Bool => source.bool(row)?.map(Value::Bool),
        Kind::Name(_) => match source.text(row)? {
            Some(name) => Some(row.parse(&name).map_err(|reason| source.refuse(row, reason))?),
            None => None,
        },
        Kind::Text | Kind::Path => source.text(row)?.map(Value::Text),
    })
}

/// An optional number is off at 0, the spelling of "off" in every front end.
impl Field for Option<f64> {
    fn to_value(&self) -> Value {
        Value::Number(self.unwrap_or(0.0))
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        f64::from_value(v).map(off_at_zero)
    }
}

/// `None` ("off") for 0, else the number (which the core's range check then judges).
pub fn off_at_zero(x: f64) -> Option<f64> {
    (x != 0.0).then_some(x)
}

macro_rules! named_fields {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn to_value(&self) -> Value {
                Value::Name(self.name())
            }
            fn from_value(v: &Value) -> Result<Self, String> {
                let n = match v {
                    Value::Name(n) => *n,
                    Value::Text(n) => n.as_str(),
                    other => return Err(format!("expected a name, got {other:?}")),
                };
                <$t>::parse(n).ok_or_else(|| format!("unknown name \"{n}\" (allowed: {})", <$t>::choices()))
            }
        }
    )*};
}
named_fields!(RotationMode, Anchor, SurfaceMode, BoundaryWeights, Acceleration, Transfer, MaskMode);

/// Builds [`TABLE`], [`set`] and [`get`] from one list: the core's settings (`run.FIELD` of [`Settings`],
/// `rest.FIELD` of [`RestSettings`]), then those only the front ends hold.
macro_rules! table {
    (
        ($rest:ident, $run:ident)
        core { $( $name:literal $home:ident . $field:ident, $flag:literal, $snake:literal, $fronts:expr, $kind:expr,
                  $fallback:literal, $range:literal, $doc:literal; )* }
        fronts { $( $fname:literal, $fflag:literal, $fsnake:literal, $ffronts:expr, $fkind:expr, $ffallback:literal,
                    $frange:literal, $fdoc:literal; )* }
    ) => {
        /// Every setting, in the order of `schemas/schema.usda`'s core settings, then the front ends' own.
        pub const TABLE: &[Setting] = &[
            $( Setting { name: $name, flag: $flag, snake: $snake, fronts: $fronts, kind: $kind, fallback: $fallback,
                         range: $range, doc: $doc }, )*
            $( Setting { name: $fname, flag: $fflag, snake: $fsnake, fronts: $ffronts, kind: $fkind,
                         fallback: $ffallback, range: $frange, doc: $fdoc }, )*
        ];

        /// Set the core setting `name` (camelCase) to `v`; `Ok(false)`: not a core setting (a front end's own).
        pub fn set($rest: &mut RestSettings, $run: &mut Settings, name: &str, v: &Value) -> Result<bool, String> {
            match name {
                $( $name => $home.$field = Field::from_value(v)?, )*
                _ => return Ok(false),
            }
            Ok(true)
        }

        /// The core setting `name`'s value (`None`: not a core setting).
        pub fn get($rest: &RestSettings, $run: &Settings, name: &str) -> Option<Value> {
            match name {
                $( $name => Some($home.$field.to_value()), )*
                _ => None,
            }
        }
    };
}

use front::{ALL, USD};

table! {
    (rest, run)
    core {
        "iterations" run.iterations, "iterations", "iterations", ALL, Kind::Count, "200", "at least 1",
            "Jacobi iterations K per frame: the cap when a tolerance is set (20 in modeling and with literal)";
        "alpha" run.alpha, "alpha", "alpha", ALL, Kind::Number, "1", "[0, 1]",
            "Rest-layout blend: 0 = span-aware smoothing, 1 = restore the rest layout";
        "surfaceBlend" run.surface_blend, "surface-blend", "surface_blend", ALL, Kind::Number, "0", "[0, 1]",
            "Surface blend beta: 0 = the 3D update, 1 = slide along the surface";
        "step" run.step, "step", "step", ALL, Kind::Number, "0.5", "(0, 0.9]",
            "Step tau towards the target per iteration (at 1 the iteration diverges)";
        "pinBoundary" run.pin_boundary, "pin-boundary", "pin_boundary", ALL, Kind::Bool, "0", "",
            "Keep boundary vertices in place";
        "rotationMode" rest.rotation_mode, "rotation-mode", "rotation_mode", ALL, Kind::Name(Names::of::<RotationMode>()),
            "\"frames\"", "", "Rotation estimate: frames (orthonormal vertex frames) or fit (best-fit of the spokes)";
        "maskMode" run.mask_mode, "mask-mode", "mask_mode", ALL, Kind::Name(Names::of::<MaskMode>()), "\"blend\"", "",
            "What a mask value means: blend (that fraction of the effect) or step (it scales each step)";
        "tolerance" run.tolerance, "tolerance", "tolerance", ALL, Kind::Number, "0.001", ">= 0; 0 = off",
            "Stop a frame once its longest step is at most this many mean rest edge lengths";
        "acceleration" run.acceleration, "acceleration", "acceleration", ALL, Kind::Name(Names::of::<Acceleration>()),
            "\"auto\"", "", "Momentum: auto (Nesterov when alpha > 0; off with literal), off or nesterov";
        "maxFaceTurn" run.max_face_turn, "max-face-turn", "max_face_turn", ALL, Kind::Number, "0",
            "(0, 180] degrees; 0 = off", "Fold-free steps: no face turns more than this from its orientation in the input pose";
        "passBand" run.pass_band, "pass-band", "pass_band", ALL, Kind::Number, "0", "[0, 0.1]; 0 = off",
            "Shape-preserving smoothing (alpha 0): Taubin's pass-band (0.05 in modeling at alpha 0)";
        "layoutPrefilter" rest.layout_prefilter, "layout-prefilter", "layout_prefilter", ALL, Kind::Count, "0",
            "0 = off", "Taubin pairs applied to the rest before its weights (20 in modeling at alpha 0)";
        "boundaryWeights" rest.boundary_weights, "boundary-weights", "boundary_weights", ALL,
            Kind::Name(Names::of::<BoundaryWeights>()), "\"curled\"", "",
            "Boundary star weights: curled, mirrored or halfdisk (the talk's; with literal)";
        "rotationSmoothing" run.rotation_smoothing, "rotation-smoothing", "rotation_smoothing", ALL, Kind::Bool, "1",
            "", "Carry the rest offset with the neighbours' mean rotation (off with literal)";
        "weldSeams" run.weld_seams, "weld-seams", "weld_seams", ALL, Kind::Bool, "1", "",
            "Boundary vertices that coincide in the rest move as one (off with literal)";
        "divergenceGuard" run.divergence_guard, "divergence-guard", "divergence_guard", ALL, Kind::Bool, "1", "",
            "Stop a diverging run at its last good iterate (off with literal)";
        "transfer" run.transfer, "transfer", "transfer", ALL, Kind::Name(Names::of::<Transfer>()), "\"spokes\"", "",
            "How the rest layout is carried onto the pose: spokes or offset (the talk's; with literal)";
        "holdRigid" run.hold_rigid, "hold-rigid", "hold_rigid", ALL, Kind::Bool, "1", "",
            "Hold the parts of the pose that are a rigid motion of the rest (off with literal)";
        "anchor" rest.anchor, "anchor", "anchor", ALL, Kind::Name(Names::of::<Anchor>()), "\"tangential\"", "",
            "Anchor spoke of the frames: tangential or first (the talk's; with literal)";
        "surfaceMode" run.surface_mode, "surface-mode", "surface_mode", ALL, Kind::Name(Names::of::<SurfaceMode>()),
            "\"tangent\"", "", "Surface-constrained target: tangent or lift (the talk's; with literal)";
    }
    fronts {
        "literal", "literal", "literal", ALL, Kind::Bool, "0", "",
            "The method exactly as the talk describes it (Settings::literal), for reference";
        "layout", "rest-current", "", USD, Kind::Text, "\"restPrim\"", "current, restPrim, restTime or restAttr",
            "Where the rest comes from (the command line and recipes name the source instead)";
        "restPrim", "rest-prim", "", USD, Kind::Path, "", "", "The Mesh whose points are the rest (layout restPrim)";
        "restTime", "rest-time", "", USD, Kind::Number, "", "",
            "Time code of the rest sample (layout restTime; unauthored: the earliest sample)";
        "restAttr", "rest-attr", "", USD, Kind::Text, "\"primvars:rest\"", "",
            "Point attribute or vertex primvar holding the rest (layout restAttr)";
        "maskPrimvar", "mask-primvar", "", USD, Kind::Text, "\"\"", "",
            "Per-vertex float primvar in [0, 1]: the fraction of the effect (empty: no mask)";
        "pinSubset", "pin-subset", "", USD, Kind::Text, "\"\"", "", "GeomSubset whose vertices never move (empty: none)";
        "envelope", "envelope", "", USD, Kind::Number, "1", "[0, 1]",
            "Blend of each frame's result with its input (may be time-sampled)";
    }
}

/// The core's optional numbers, whose `None` is off: written 0 in every front end (Python also takes `None`).
pub const OPTIONAL: [&str; 2] = ["tolerance", "maxFaceTurn"];

/// The settings that take the mode's value unless given (the stabilisation switches; see the module doc).
pub const MODE_DEFAULTS: [&str; 8] = [
    "boundaryWeights",
    "rotationSmoothing",
    "weldSeams",
    "divergenceGuard",
    "transfer",
    "holdRigid",
    "anchor",
    "surfaceMode",
];

/// The core settings a front end was given as `values` (name, value; the front ends' own rows are skipped), on the
/// base of the mode: [`Settings::literal`] and [`RestSettings::literal`] with `literal`, else the defaults. The
/// one rule of "the mode's default" beyond leaving a value out: `acceleration "auto"` is plain iterations with
/// `literal` (the talk has no momentum). `Err` names the setting.
pub fn resolve<'a>(
    literal: bool,
    values: impl IntoIterator<Item = (&'a str, Value)>,
) -> Result<(RestSettings, Settings), String> {
    let (mut rest, mut run) = if literal { (RestSettings::literal(), Settings::literal()) } else { Default::default() };
    for (name, v) in values {
        if literal && name == "acceleration" && v == Value::Name(Acceleration::Auto.name()) {
            continue;
        }
        set(&mut rest, &mut run, name, &v).map_err(|reason| format!("{name}: {reason}"))?;
    }
    Ok((rest, run))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fallbacks_are_the_core_defaults() {
        let (rest, run) = (RestSettings::default(), Settings::default());
        for s in TABLE {
            if let Some(v) = get(&rest, &run, s.name) {
                assert_eq!(v.usda(), s.fallback, "{}", s.name);
            }
        }
        for s in TABLE {
            if let Some(v) = s.fallback_value() {
                assert_eq!(v.usda(), s.fallback, "{}", s.name);
            }
        }
        assert_eq!(row("maskPrimvar").and_then(Setting::fallback_value), Some(Value::Text(String::new())));
    }

    #[test]
    fn names_are_unique_in_every_front_end() {
        for (i, a) in TABLE.iter().enumerate() {
            for b in &TABLE[i + 1..] {
                assert_ne!(a.name, b.name);
                assert!(a.flag.is_empty() || a.flag != b.flag, "{}", a.flag);
                assert!(a.snake.is_empty() || a.snake != b.snake, "{}", a.snake);
            }
            assert_eq!(a.in_front(front::CLI), !a.flag.is_empty(), "{}", a.name);
            assert_eq!(a.in_front(front::PYTHON | front::CXX), !a.snake.is_empty(), "{}", a.name);
        }
    }

    #[test]
    fn every_core_row_is_set_and_read_back() {
        let (mut rest, mut run) = (RestSettings::default(), Settings::default());
        for s in TABLE {
            let Some(v) = get(&rest, &run, s.name) else { continue };
            assert!(set(&mut rest, &mut run, s.name, &v).unwrap(), "{}", s.name);
            assert_eq!(get(&rest, &run, s.name), Some(v));
        }
        assert!(!set(&mut rest, &mut run, "envelope", &Value::Number(1.0)).unwrap());
    }

    #[test]
    fn off_is_zero_and_auto_is_the_modes() {
        let (_, run) =
            resolve(false, [("tolerance", Value::Number(0.0)), ("maxFaceTurn", Value::Number(0.0))]).unwrap();
        assert_eq!((run.tolerance, run.max_face_turn), (None, None));
        let (_, run) = resolve(false, [("maxFaceTurn", Value::Number(45.0))]).unwrap();
        assert_eq!(run.max_face_turn, Some(45.0));
        let auto = || [("acceleration", Value::Name("auto"))];
        assert_eq!(resolve(true, auto()).unwrap(), (RestSettings::literal(), Settings::literal()));
        assert_eq!(resolve(false, auto()).unwrap().1.acceleration, Acceleration::Auto);
        let given = resolve(true, [("weldSeams", Value::Bool(true)), ("boundaryWeights", Value::Name("curled"))]);
        let (rest, run) = given.unwrap();
        assert!(run.weld_seams && !run.divergence_guard);
        assert_eq!((rest.boundary_weights, rest.anchor), (BoundaryWeights::Curled, Anchor::First));
        assert!(resolve(false, [("transfer", Value::Name("none"))]).unwrap_err().starts_with("transfer: unknown"));
    }

    #[test]
    fn texts_parse_to_the_rows_kind() {
        let r = |n| row(n).unwrap();
        assert_eq!(r("iterations").parse("7"), Ok(Value::Count(7)));
        assert!(r("iterations").parse("-1").is_err());
        assert_eq!(r("boundaryWeights").parse("halfdisk"), Ok(Value::Name("halfdisk")));
        let msg = r("boundaryWeights").parse("halfDisk").unwrap_err();
        assert!(msg.starts_with("unknown boundary weights \"halfDisk\" (allowed: \"curled\""), "{msg}");
        assert_eq!(r("weldSeams").parse("false"), Ok(Value::Bool(false)));
    }
}
