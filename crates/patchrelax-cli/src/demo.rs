//! `patchrelax demo`: a self-contained example. Builds a graded quad tube bent and twisted by two-bone linear
//! blend skinning over five time samples (the undeformed tube is the rest prim, the skinned one applies
//! PatchRelaxAPI), writes it as `demo.usda`, relaxes it through the same job as `relax`, writes the relaxed layer,
//! a preview and a report next to it, and prints a before/after table of the core's metrics per frame, followed by
//! the headline rows of `patchrelax compare` on the small scenarios.

use crate::relax::{run_job, summary};
use crate::{CliResult, shapes};
use clap::Args;
use patchrelax::Stencils;
use patchrelax::metrics::Metrics;
use patchrelax_usd::Job;
use patchrelax_usd::authoring::Scene;
use patchrelax_usd::input::read::Topology;
use patchrelax_usd::openusd::sdf::Value;
use patchrelax_usd::openusd::usd;
use std::path::{Path, PathBuf};

const EXAMPLES: &str = "\
Examples:
  patchrelax demo                 # writes demo-out/
  patchrelax demo /tmp/demo && usdview /tmp/demo/demo.preview.usda";

/// Build a skinned-tube scene, relax it, and print before/after metrics.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct DemoArgs {
    /// Folder for the scene, the relaxed layer, the preview and the report (created if missing).
    #[arg(default_value = "demo-out")]
    pub dir: PathBuf,
}

const TUBE: &str = "/Demo/Tube";
const REST: &str = "/Demo/TubeRest";
/// Bend angle (degrees) per time sample 1..=5; twist is a quarter of it.
const BENDS: [f64; 5] = [0.0, 15.0, 30.0, 45.0, 60.0];
/// Amplitude of the per-vertex jitter added to the skinned pose (a noisy simulation or sculpt layer).
const JITTER: f64 = 0.01;
const NU: usize = 32;
const NV: usize = 49;
const LENGTH: f64 = 6.0;

pub fn run(args: DemoArgs) -> CliResult {
    std::fs::create_dir_all(&args.dir).map_err(|e| format!("{}: cannot create folder: {e}", args.dir.display()))?;
    let input = args.dir.join("demo.usda");
    let (topo, rest, poses) = build(&input)?;
    let job = Job {
        input: input.clone(),
        output: args.dir.join("demo.relaxed.usda"),
        preview: Some(args.dir.join("demo.preview.usda")),
        report: Some(args.dir.join("demo.report.json")),
        ..Job::default()
    };
    let report = run_job(&job)?;
    for line in crate::relax::warnings(&report) {
        eprintln!("{line}");
    }
    let relaxed = read_back(&job.output)?;
    println!("{}", table(&topo, &rest, &poses, &relaxed)?);
    println!("{}", summary(&report));
    println!("scene {}, report {}", input.display(), args.dir.join("demo.report.json").display());
    println!("view: usdview {}", args.dir.join("demo.preview.usda").display());
    println!();
    let tables: Vec<_> = patchrelax_scenes::all_scenarios(patchrelax_scenes::Size::Small)
        .iter()
        .map(patchrelax_scenes::compare)
        .collect();
    print!("{}", crate::compare::headline(&tables));
    Ok(())
}

/// Write the input scene; returns the topology, the rest and the poses (time, points).
#[allow(clippy::type_complexity)]
fn build(path: &Path) -> CliResult<(Topology, Vec<[f32; 3]>, Vec<(f64, Vec<[f32; 3]>)>)> {
    let (counts, indices) = patchrelax_meshgen::quad_grid(NU, NV, patchrelax_meshgen::Wrap::Columns).into_parts();
    let rest = shapes::tube(NU, NV, LENGTH, 0.5);
    let poses: Vec<(f64, Vec<[f32; 3]>)> = BENDS
        .iter()
        .enumerate()
        .map(|(k, deg)| {
            let bend = deg.to_radians();
            let skinned = shapes::skin(&rest, 0.5 * LENGTH, 1.0, bend, 0.25 * bend);
            let noisy = skinned
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let n = |s| (JITTER * shapes::hash(i, k, s)) as f32;
                    [p[0] + n(1), p[1] + n(2), p[2] + n(3)]
                })
                .collect();
            ((k + 1) as f64, noisy)
        })
        .collect();
    let topo = Topology { counts: counts.clone(), indices: indices.clone(), left_handed: false };
    let normals: Vec<(f64, Vec<[f32; 3]>)> = poses
        .iter()
        .map(|(t, p)| {
            (
                *t,
                patchrelax_usd::output::derived::normals(
                    &topo,
                    p,
                    patchrelax_usd::output::derived::Interpolation::Vertex,
                ),
            )
        })
        .collect();

    let e = |e: patchrelax_usd::Error| e.to_string();
    let mut s = Scene::new();
    s.metadata("upAxis", Value::token("Y"))
        .metadata("metersPerUnit", Value::Double(0.01))
        .metadata("timeCodesPerSecond", Value::Double(24.0))
        .metadata("framesPerSecond", Value::Double(24.0))
        .metadata("startTimeCode", Value::Double(1.0))
        .metadata("endTimeCode", Value::Double(BENDS.len() as f64))
        .metadata("defaultPrim", Value::token("Demo"))
        .metadata(
            patchrelax_usd::openusd::sdf::FieldKey::Documentation.as_str(),
            Value::String("patchrelax demo: a graded tube posed by two-bone linear blend skinning".into()),
        );
    s.def("/Demo", "Xform").map_err(e)?;
    s.mesh(TUBE, &counts, &indices, None, &poses).map_err(e)?;
    s.points(TUBE, "normals", "normal3f[]", None, &normals).map_err(e)?;
    s.property_field(TUBE, "normals", "interpolation", Value::token("vertex")).map_err(e)?;
    s.mesh(REST, &counts, &indices, Some(&rest), &[]).map_err(e)?;
    s.attr(REST, "visibility", "token", Value::token("invisible"), false).map_err(e)?;
    let settings = [("layout", Value::token("restPrim"))];
    s.patch_relax(TUBE, &settings, Some(REST)).map_err(e)?;
    s.write(path).map_err(e)?;
    Ok((topo, rest, poses))
}

/// The relaxed samples, read back from the written layer.
fn read_back(layer: &Path) -> CliResult<Vec<(f64, Vec<[f32; 3]>)>> {
    let name = layer.to_str().ok_or("output path is not UTF-8")?;
    let stage = usd::Stage::open(name).map_err(|e| format!("{name}: cannot read back: {e:#}"))?;
    let attr = stage.prim(TUBE).attribute("points");
    let query = attr.query();
    let times = attr.time_sample_times().map_err(|e| format!("{name}: {e:#}"))?;
    times
        .into_iter()
        .map(|t| {
            let p = query.get_at::<Vec<[f32; 3]>>(usd::TimeCode::new(t)).map_err(|e| format!("{name}: {e:#}"))?;
            Ok((t, p.ok_or_else(|| format!("{name}: no points at time {t}"))?))
        })
        .collect()
}

/// The before/after table.
fn table(
    topo: &Topology,
    rest: &[[f32; 3]],
    poses: &[(f64, Vec<[f32; 3]>)],
    relaxed: &[(f64, Vec<[f32; 3]>)],
) -> CliResult<String> {
    let stencils = Stencils::from_polygons(&topo.counts, &topo.indices, rest.len()).map_err(|e| e.to_string())?;
    let measure = |p: &[[f32; 3]]| Metrics::measure(&stencils, p, rest).map_err(|e| e.to_string());
    let mut s = format!(
        "tube {} points, {} quads; rest = undeformed tube; metrics against the rest (before -> after)\n",
        rest.len(),
        topo.counts.len()
    );
    s.push_str(&format!(
        "{:>4} {:>5}  {:>21}  {:>21}  {:>9}  {:>19}\n",
        "time", "bend", "edge error mean %", "edge error max %", "inverted", "span variation"
    ));
    for ((t, pose), (t2, after)) in poses.iter().zip(relaxed) {
        if t != t2 {
            return Err(format!("relaxed sample at {t2} does not match input sample {t}"));
        }
        let (b, a) = (measure(pose)?, measure(after)?);
        let bend = BENDS.get((*t as usize).saturating_sub(1)).copied().unwrap_or_default();
        s.push_str(&format!(
            "{:>4} {:>4}°  {:>9.3} -> {:>8.3}  {:>9.3} -> {:>8.3}  {:>3} -> {:>3}  {:>8.4} -> {:>7.4}\n",
            t,
            bend,
            100.0 * b.edge_length.mean,
            100.0 * a.edge_length.mean,
            100.0 * b.edge_length.max,
            100.0 * a.edge_length.max,
            b.inverted_faces,
            a.inverted_faces,
            b.span_variation.mean,
            a.span_variation.mean,
        ));
    }
    Ok(s)
}
