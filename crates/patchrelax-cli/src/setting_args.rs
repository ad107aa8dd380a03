//! The setting flags of `patchrelax relax`: one flag per row of the core's settings table offered on the command
//! line (`patchrelax::settings::table`), parsed into the USD processor's [`Overrides`] and written back as words
//! for farm tasks. The rest sources (`--rest-prim`, `--rest-time`, `--rest-attr`, `--rest-current`) are
//! `RelaxArgs`' own: one of them per job, `--rest-prim` once per `--prim`.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Arg, ArgAction, ArgMatches, Command};
use patchrelax::settings::table::{Kind, Setting, TABLE, Value, front};
use patchrelax_usd::Overrides;

/// The table's rows that are flags here (the rest sources aside).
fn rows() -> impl Iterator<Item = &'static Setting> {
    const REST: [&str; 4] = ["layout", "restPrim", "restTime", "restAttr"];
    TABLE.iter().filter(|r| r.in_front(front::CLI) && !REST.contains(&r.name))
}

/// The flags that take no value: given, they are on.
const SWITCHES: [&str; 2] = ["pinBoundary", "literal"];

/// More than the table's one line, for `--help`: the command line's words for the effect and its trade-offs.
fn details(name: &str) -> &'static str {
    match name {
        "iterations" => {
            "A frame stops once it meets --tolerance (on by default), so this is the cap; a frame that hits it is \
             named on stderr. Read each frame's iterations and lastStep in --report."
        }
        "maskPrimvar" => "Read at each frame when time-sampled.",
        "maskMode" => {
            "blend: output = input + m x (relaxed - input), as Maya deltaMush and Blender Corrective Smooth weights; \
             mask-0 vertices stay in place. step: the mask scales each iteration's step, so a fractional value mostly \
             slows the iteration."
        }
        "pinSubset" => "A face subset pins its faces' vertices; a point subset its points.",
        "envelope" => {
            "0: the input, 1: fully relaxed. patchRelax:envelope may be time-sampled; this flag is one envelope for \
             every frame."
        }
        "tolerance" => {
            "In the mesh's mean edge length in its rest layout, so it does not depend on scene units. The report \
             gives each frame's iterations run and last step in that unit."
        }
        "acceleration" => {
            "nesterov on clumped cloth: the 100-iteration result in 25 iterations. Converging faster also means \
             drifting faster where more iterations hurt (bent joints, surface blend): pair it with fewer \
             --iterations or a --tolerance."
        }
        "maxFaceTurn" => {
            "90 = not against its orientation in the input pose. 45 keeps a skinned elbow from pleating; it also \
             keeps the input's own folds, so leave it off for clumped cloth. 0 switches an authored limit off."
        }
        "literal" => {
            "First-spoke anchor, half-disk boundary weights, no rotation smoothing, lifted surface mode, offset \
             transfer, no hold, 20 iterations, no tolerance: it diverges on some meshes. The stabilisation \
             attributes are not read; their flags still apply on top of it."
        }
        "passBand" => "0.05 keeps a sphere's and a noisy Suzanne's volume within 1 %.",
        "layoutPrefilter" => {
            "So noise in a rest that is the noisy input itself (--rest-current, modeling) is not kept as intended \
             spacing; about --iterations."
        }
        "boundaryWeights" => {
            "curled: the chart mirrored across the boundary where it curls (keeps curled rims from drifting), the \
             half-disk's elsewhere (converges faster); mirrored: everywhere."
        }
        "transfer" => "spokes: each rest spoke by the mean rotation of its two ends, so a bent joint keeps its edges.",
        "holdRigid" => {
            "Where the pose is a rigid motion of the rest (a limb between joints) it stays where the rig put it, so \
             more iterations never unbend a limb. Rigging mode only (alpha above 0, a rest other than the pose)."
        }
        _ => "",
    }
}

/// The value name shown in the usage (`--alpha <A>`).
fn value_name(row: &Setting) -> &'static str {
    match (row.name, row.kind) {
        ("alpha", _) => "A",
        ("surfaceBlend", _) => "B",
        ("step", _) => "S",
        ("envelope", _) => "E",
        ("tolerance", _) => "T",
        ("passBand", _) => "K",
        ("maxFaceTurn", _) => "DEG",
        ("boundaryWeights", _) => "RULE",
        (_, Kind::Count) => "N",
        (_, Kind::Bool) => "BOOL",
        (_, Kind::Name(_)) => "MODE",
        _ => "NAME",
    }
}

/// The flag of `row`.
fn arg(row: &'static Setting) -> Arg {
    let mut help = row.doc.to_owned();
    if !row.range.is_empty() {
        help.push_str(&format!("; {}", row.range));
    }
    if row.in_front(front::SCHEMA) {
        help.push_str(&format!(". Overrides {}", row.attribute()));
    }
    let long = match details(row.name) {
        "" => format!("{help}."),
        more => format!("{help}.\n{more}"),
    };
    let arg = Arg::new(row.flag).long(row.flag).help(format!("{help}.")).long_help(long);
    if SWITCHES.contains(&row.name) {
        return arg.action(ArgAction::SetTrue);
    }
    let arg = arg.value_name(value_name(row)).action(ArgAction::Set);
    match row.kind {
        Kind::Count => arg.allow_negative_numbers(true).value_parser(|s: &str| crate::parse_count(s).map(Value::Count)),
        Kind::Number => {
            let arg = arg.allow_hyphen_values(true);
            match row.name {
                "envelope" => arg.value_parser(|s: &str| crate::relax::parse_envelope(s).map(Value::Number)),
                "maxFaceTurn" => arg.value_parser(|s: &str| crate::parse_finite(s).map(Value::Number)),
                _ => arg.value_parser(|s: &str| s.parse::<f64>().map(Value::Number).map_err(|e| e.to_string())),
            }
        }
        Kind::Bool => arg.value_parser(clap::builder::BoolValueParser::new().map(Value::Bool)),
        Kind::Name(names) => arg.value_parser(
            PossibleValuesParser::new(names.iter()).map(move |n: String| row.parse(&n).expect("a possible value")),
        ),
        Kind::Text | Kind::Path => arg.value_parser(clap::builder::StringValueParser::new().map(Value::Text)),
    }
}

/// The setting flags given, as overrides (no rest source: `RelaxArgs` adds it).
#[derive(Debug, Clone, Default)]
pub struct SettingArgs {
    pub overrides: Overrides,
}

impl clap::Args for SettingArgs {
    fn augment_args(cmd: Command) -> Command {
        rows().fold(cmd, |cmd, row| cmd.arg(arg(row)))
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl clap::FromArgMatches for SettingArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut overrides = Overrides::default();
        for row in rows() {
            let value = match SWITCHES.contains(&row.name) {
                true => m.get_flag(row.flag).then_some(Value::Bool(true)),
                false => m.get_one::<Value>(row.flag).cloned(),
            };
            if let Some(v) = value {
                overrides
                    .put(row.name, &v)
                    .map_err(|e| clap::Error::raw(clap::error::ErrorKind::ValueValidation, e))?;
            }
        }
        Ok(SettingArgs { overrides })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

impl SettingArgs {
    /// The flags given, as command-line words (a switch that is on is its flag alone).
    pub fn words(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in self.overrides.values() {
            let row = rows().find(|r| r.name == name).expect("an override of a command-line setting");
            let word = match v {
                Value::Bool(true) if SWITCHES.contains(&name) => None,
                Value::Bool(false) if SWITCHES.contains(&name) => continue,
                Value::Count(n) => Some(n.to_string()),
                Value::Number(x) => Some(format!("{x:?}")),
                Value::Bool(b) => Some(b.to_string()),
                Value::Name(n) => Some(n.to_owned()),
                Value::Text(t) => Some(t),
            };
            out.push(format!("--{}", row.flag));
            out.extend(word);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};

    #[derive(Parser)]
    struct Parse {
        #[command(flatten)]
        settings: SettingArgs,
    }

    #[derive(Parser)]
    struct Relax {
        #[command(flatten)]
        relax: crate::relax::RelaxArgs,
    }

    /// A value of `row` other than its fallback, as a flag's words.
    fn example(row: &Setting) -> Vec<String> {
        let flag = format!("--{}", row.flag);
        let value = match row.kind {
            _ if SWITCHES.contains(&row.name) => return vec![flag],
            Kind::Count => "3".to_owned(),
            Kind::Number => "0.25".to_owned(),
            Kind::Bool => (row.fallback == "0").to_string(),
            Kind::Name(names) => names.iter().last().unwrap().to_owned(),
            Kind::Text | Kind::Path => "primvars:x".to_owned(),
        };
        vec![flag, value]
    }

    #[test]
    fn every_command_line_setting_of_the_table_is_a_flag_that_reaches_the_overrides_and_the_farm() {
        let cmd = Parse::command();
        for row in TABLE.iter().filter(|r| r.in_front(front::CLI)) {
            let rest = matches!(row.name, "layout" | "restPrim" | "restTime" | "restAttr");
            let relax = Relax::command();
            assert!(
                relax.get_arguments().any(|a| a.get_long() == Some(row.flag)),
                "patchrelax relax lacks --{} (the table's {})",
                row.flag,
                row.name
            );
            if rest {
                continue;
            }
            let words = example(row);
            let parsed = Parse::try_parse_from(std::iter::once("patchrelax".to_owned()).chain(words.clone())).unwrap();
            assert!(parsed.settings.overrides.has(row.name), "--{} does not reach the overrides", row.flag);
            assert_eq!(parsed.settings.words(), words, "the farm's words for {}", row.name);
            let help = cmd.get_arguments().find(|a| a.get_long() == Some(row.flag)).unwrap().get_help().unwrap();
            assert!(help.to_string().starts_with(row.doc), "{help}");
        }
    }
}
