//! `patchrelax compare`: the talk's four claims (Figs. 1–4) as reproducible comparisons. Generates each scenario
//! of `patchrelax-scenes`, runs the method and the baselines (uniform Laplacian, cotangent, Taubin, Delta Mush)
//! with matched iteration counts, prints one table per scenario, and optionally writes all tables as JSON and one
//! side-by-side panel PNG per scenario (input | Laplacian | Delta Mush | Corrective Smooth | patchrelax, overview and
//! close-up rows); `--doc DIR` writes `DIR/comparison.md` and its panels `DIR/img/*.png` (`scripts/gen-comparison`).
//! Given a stage and `--prim`, it compares on that mesh instead (`compare_shot`).

use crate::CliResult;
use clap::{Args, ValueEnum};
use patchrelax_render::encode_png_indexed;
use patchrelax_scenes::compare::{BASELINES, INPUT, METHOD, MethodResult};
use patchrelax_scenes::doc::comparison_page_with;
use patchrelax_scenes::{ComparisonTable, Scenario, Size, all_scenarios, compare, write_panel};
use patchrelax_usd::output::atomic::{Destinations, Staged, commit_all};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  patchrelax compare
  patchrelax compare --size large --json compare.json --png panels/
  patchrelax compare --scenario clumping --scenario volume
  patchrelax compare --doc docs        # docs/comparison.md and docs/img/*.png (what scripts/gen-comparison runs)
  # your own shot: the frame farthest from the rest, or every frame of --frames (at most 48), tables and panels
  patchrelax compare shot.usdc --prim /World/Char/Geo/body --rest-prim /World/Char/Rest --frames 1012:1012 --png cmp/

Scenarios: edge_flows (Fig. 1, modeling mode), clumping (Fig. 2), articulation (Fig. 3), volume (Fig. 4).
Edge error and distances are measured against the scenario's ground truth when it has one, else its rest.
Each panel PNG is named after its scenario (DIR/clumping.png, ...): input | laplacian | delta mush | corrective
smooth lw | patchrelax, a row framing every mesh and a close-up row of the scenario's region of interest (the
elbow, the worst clump, the dense border); faces are coloured by the log2 ratio of their edge lengths to the rest.
`corrective smooth lw` is Blender's Corrective Smooth with the length-weighted smooth type. --doc uses the large
scenarios unless --size says otherwise; every sentence of the page is computed from the measured tables.
With SHOT and --prim the mesh is compared as it is in the stage: the pose is its points at each frame, the rest
is --rest-prim (else the rest its PatchRelaxAPI settings name), the method runs with its schema settings and the
baselines with as many iterations; edge error is measured against the rest. Panels are named PRIMNAME_TIME.png.";

/// Compare patchrelax with Laplacian, cotangent, Taubin, Delta Mush and Corrective Smooth on the talk's scenarios.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct CompareArgs {
    /// A stage to compare on (with --prim) instead of the talk's scenarios.
    #[arg(value_name = "SHOT", requires = "prim", conflicts_with_all = ["scenarios", "doc", "size"])]
    pub shot: Option<PathBuf>,
    /// The Mesh of SHOT to compare on.
    #[arg(long, value_name = "PATH", requires = "shot")]
    pub prim: Option<String>,
    /// The rest of the mesh (default: the rest its PatchRelaxAPI settings name).
    #[arg(long, value_name = "PATH", requires = "shot")]
    pub rest_prim: Option<String>,
    /// Compare every frame in this closed range (default: the frame farthest from the rest).
    #[arg(long, value_name = "START:END", allow_hyphen_values = true, value_parser = crate::relax::parse_frames,
          requires = "shot")]
    pub frames: Option<(f64, f64)>,
    /// Mesh size: small (a few hundred points) or large (a few thousand); default small, large with --doc.
    #[arg(long, value_enum)]
    pub size: Option<SizeArg>,
    /// Run only this scenario (repeatable); default: all four.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// Write every table as one JSON file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write one panel PNG per scenario into this folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// Write the comparison page DIR/comparison.md and its panels DIR/img/<scenario>.png (folders created if
    /// missing; existing files replaced).
    #[arg(long, value_name = "DIR")]
    pub doc: Option<PathBuf>,
}

/// `--size`.
#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum SizeArg {
    Small,
    Large,
}

impl From<SizeArg> for Size {
    fn from(s: SizeArg) -> Size {
        match s {
            SizeArg::Small => Size::Small,
            SizeArg::Large => Size::Large,
        }
    }
}

/// The scenarios named by `names` (all when empty), in figure order; unknown names are an error.
pub fn select(size: Size, names: &[String]) -> CliResult<Vec<Scenario>> {
    let all = all_scenarios(size);
    if let Some(bad) = names.iter().find(|n| !all.iter().any(|s| &s.name == *n)) {
        let known: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
        return Err(format!("unknown scenario {bad:?}; known: {}", known.join(", ")));
    }
    Ok(all.into_iter().filter(|s| names.is_empty() || names.contains(&s.name)).collect())
}

pub fn run(args: CompareArgs) -> CliResult {
    let size_arg = args.size.unwrap_or(if args.doc.is_some() { SizeArg::Large } else { SizeArg::Small });
    let size = Size::from(size_arg);
    let scenarios = match (&args.shot, &args.prim) {
        (Some(shot), Some(prim)) => crate::compare_shot::scenarios(shot, prim, args.rest_prim.as_deref(), args.frames)?,
        _ => select(size, &args.scenarios)?,
    };
    let inputs: Vec<&std::path::Path> = args.shot.iter().map(PathBuf::as_path).collect();
    let mut dests = Destinations::new(&inputs);
    if let Some(doc) = &args.doc {
        if doc.is_file() {
            return Err(format!("{}: --doc wants a folder, and this is a file", doc.display()));
        }
        let img = doc.join("img");
        std::fs::create_dir_all(&img).map_err(|e| format!("{}: cannot create folder: {e}", img.display()))?;
        dests.add(&doc.join("comparison.md"), "comparison page", &["md"]).map_err(|e| e.to_string())?;
        for s in &scenarios {
            dests.add(&img.join(format!("{}.png", s.name)), "panel", &["png"]).map_err(|e| e.to_string())?;
        }
    }
    if let Some(json) = &args.json {
        dests.add(json, "JSON tables", &["json"]).map_err(|e| e.to_string())?;
    }
    if let Some(dir) = &args.png {
        if dir.is_file() {
            return Err(format!("{}: --png wants a folder, and this is a file", dir.display()));
        }
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create folder: {e}", dir.display()))?;
        for s in &scenarios {
            dests.add(&dir.join(format!("{}.png", s.name)), "panel", &["png"]).map_err(|e| e.to_string())?;
        }
    }
    let mut tables = Vec::with_capacity(scenarios.len());
    for scenario in &scenarios {
        let table = compare(scenario);
        println!("{}", table.to_text());
        if let Some(dir) = &args.png {
            let path = write_panel(dir, scenario, &table)
                .map_err(|e| format!("{}: cannot write panel: {e}", dir.display()))?;
            println!("panel {}\n", path.display());
        }
        tables.push(table);
    }
    if let Some(json) = &args.json {
        let size_name = match size_arg {
            SizeArg::Small => "small",
            SizeArg::Large => "large",
        };
        let doc = serde_json::json!({ "size": size_name, "tables": tables });
        let mut bytes = serde_json::to_vec_pretty(&doc).map_err(|e| e.to_string())?;
        bytes.push(b'\n');
        Staged::write(json, |w| w.write_all(&bytes)).and_then(Staged::commit).map_err(|e| e.to_string())?;
        println!("tables -> {}", json.display());
    }
    if let Some(doc) = &args.doc {
        // The convergence section (acceleration, fold guard, tolerance) is measured at the docs' (large) size only.
        let extra = match size_arg {
            SizeArg::Large => patchrelax_scenes::convergence_doc::convergence_section(),
            SizeArg::Small => String::new(),
        };
        let page = comparison_page_with(&scenarios, &tables, &extra);
        let mut staged = Vec::with_capacity(page.panels.len() + 1);
        for (file, image) in &page.panels {
            let bytes = encode_png_indexed(image);
            staged.push(Staged::write(&doc.join(file), |w| w.write_all(&bytes)).map_err(|e| e.to_string())?);
        }
        let md = doc.join("comparison.md");
        staged.push(Staged::write(&md, |w| w.write_all(page.markdown.as_bytes())).map_err(|e| e.to_string())?);
        commit_all(staged).map_err(|e| e.to_string())?;
        println!("comparison page -> {} ({} panels in {})", md.display(), page.panels.len(), doc.join("img").display());
    }
    Ok(())
}

/// The successful baseline row minimising `key` (first in `BASELINES` order on ties).
fn best_baseline(table: &ComparisonTable, key: impl Fn(&MethodResult) -> f64) -> Option<&MethodResult> {
    BASELINES.iter().filter_map(|m| table.row(m)).filter(|r| r.error.is_none()).fold(
        None,
        |best: Option<&MethodResult>, r| match best {
            Some(b) if key(b) <= key(r) => Some(b),
            _ => Some(r),
        },
    )
}

/// Headline rows: per table, patchrelax's edge error and inverted faces against the best baseline on each (and
/// the input's, for scale).
pub fn headline(tables: &[ComparisonTable]) -> String {
    let head = [
        "scenario",
        "err input",
        "err patchrelax",
        "err best baseline",
        "inv input",
        "inv patchrelax",
        "inv best baseline",
    ];
    let mut rows: Vec<[String; 7]> = Vec::new();
    for t in tables {
        let Some(m) = t.row(METHOD) else { continue };
        let input = t.row(INPUT);
        let err = best_baseline(t, |r| r.edge_error);
        let inv = best_baseline(t, |r| r.inverted_faces as f64);
        let failed = if m.error.is_some() { " (failed)" } else { "" };
        rows.push([
            t.scenario.clone(),
            input.map_or("-".to_owned(), |r| format!("{:.4}", r.edge_error)),
            format!("{:.4}{failed}", m.edge_error),
            err.map_or("-".to_owned(), |r| format!("{:.4} {}", r.edge_error, r.method)),
            input.map_or("-".to_owned(), |r| r.inverted_faces.to_string()),
            format!("{}{failed}", m.inverted_faces),
            inv.map_or("-".to_owned(), |r| format!("{} {}", r.inverted_faces, r.method)),
        ]);
    }
    let widths: Vec<usize> =
        (0..head.len()).map(|c| rows.iter().map(|r| r[c].len()).chain([head[c].len()]).max().unwrap_or(0)).collect();
    let line = |cells: &[String]| {
        let mut s = format!("{:<w$}", cells[0], w = widths[0]);
        for (c, cell) in cells.iter().enumerate().skip(1) {
            s.push_str(&format!("  {cell:>w$}", w = widths[c]));
        }
        s.trim_end().to_owned() + "\n"
    };
    let mut s = String::from(
        "patchrelax vs the best baseline (laplacian, cotangent, taubin, delta mush, corrective smooth lw) on the small scenarios; edge \
         error (mean |l/l_ref - 1|) and inverted faces; `patchrelax compare` prints the full tables\n",
    );
    s.push_str(&line(&head.map(String::from)));
    for r in &rows {
        s.push_str(&line(r));
    }
    s
}
