//! `patchrelax render`: a PNG of one Mesh of a stage at one time, Lambert-shaded with its wireframe, seen in a 3/4
//! view with the stage's `upAxis` up. With a rest (`--rest-prim` or `--rest-time`) faces are coloured by the mean
//! log2 ratio of their edge lengths to the rest, with a legend.

use crate::CliResult;
use clap::{ArgGroup, Args};
use patchrelax_render::{
    Camera, MAX_DIMENSION, MeshRef, RenderOptions, UpAxis, ViewDir, edge_length_log_ratio, encode_png, render,
};
use patchrelax_usd::atomic::{Destinations, Staged};
use patchrelax_usd::error::{Error, Time};
use patchrelax_usd::layout::{self, Rest};
use patchrelax_usd::read::{self, Input};
use patchrelax_usd::{Layout, PrimSettings};
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  patchrelax render shot.usda --prim /World/Char/Geo/body --frame 1001 -o body.png
  # faces coloured by edge-length change against the rest prim
  patchrelax render shot.relaxed.usda --prim /World/cloth --frame 12 --rest-prim /World/clothRest -o cloth.png
  # against the mesh's own points at time 1, 1600 x 1200
  patchrelax render anim.usda --prim /Anim/mesh --frame 40 --rest-time 1 --width 1600 --height 1200 -o f40.png

Without --frame the mesh is drawn at its earliest time sample (its default value when it has none). The colour
range is symmetric around 0 (blue: shorter edges than the rest, red: longer) and covers 95% of the faces.";

/// Smallest half-width of the colour range (log2 units), so a nearly undeformed mesh is not drawn saturated.
const RANGE_MIN: f64 = 0.05;

/// Render one mesh of a stage to PNG, optionally coloured by edge-length change against a rest.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
#[command(group(ArgGroup::new("rest").args(["rest_prim", "rest_time"])))]
pub struct RenderArgs {
    /// Input stage (.usda, .usdc, .usd, .usdz).
    pub input: PathBuf,
    /// The Mesh to draw.
    #[arg(long, value_name = "PATH")]
    pub prim: String,
    /// Time code to read the points at (default: the earliest sample, else the default value).
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub frame: Option<f64>,
    /// Colour by edge-length change against this prim's points (default value, else earliest sample).
    #[arg(long, value_name = "PATH")]
    pub rest_prim: Option<String>,
    /// Colour by edge-length change against the mesh's own points at this time code.
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub rest_time: Option<f64>,
    /// Image width in pixels.
    #[arg(long, value_name = "W", default_value_t = 800, allow_negative_numbers = true)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, value_name = "H", default_value_t = 600, allow_negative_numbers = true)]
    pub height: u32,
    /// Output PNG.
    #[arg(short, long, value_name = "OUT.png")]
    pub output: PathBuf,
}

/// What the command read from the stage.
struct Drawn {
    counts: Vec<i32>,
    indices: Vec<i32>,
    points: Vec<[f64; 3]>,
    rest: Option<(Vec<[f64; 3]>, String)>,
    time: Option<f64>,
    up: UpAxis,
}

fn widen(points: &[[f32; 3]]) -> Vec<[f64; 3]> {
    points.iter().map(|p| p.map(f64::from)).collect()
}

fn read_mesh(args: &RenderArgs, dests: &Destinations) -> patchrelax_usd::Result<Drawn> {
    let input: Input = read::open(&args.input)?;
    let prim = input.prim(&args.prim)?;
    let type_name = input.type_name(&prim)?;
    if type_name != "Mesh" {
        let shown = if type_name.is_empty() { "an untyped prim".to_owned() } else { format!("of type {type_name}") };
        return Err(Error::prim(&input.file, &args.prim, format!("is {shown}, not a Mesh")));
    }
    let topo = input.topology(&prim)?;
    let time = match args.frame {
        Some(t) => Some(t),
        None => input.sample_times(&prim, "points")?.first().copied(),
    };
    let points = input.read_vec3(&prim, "points", time.as_ref().map(std::slice::from_ref))?;
    let points = points.into_iter().next().unwrap_or_default();
    let settings = match (&args.rest_prim, args.rest_time) {
        (Some(p), _) => {
            Some(PrimSettings { layout: Layout::RestPrim, rest_prim: Some(p.clone()), ..Default::default() })
        }
        (None, Some(t)) => Some(PrimSettings { layout: Layout::RestTime, rest_time: Some(t), ..Default::default() }),
        (None, None) => None,
    };
    let rest = match settings {
        None => None,
        Some(s) => match layout::resolve(&input, &prim, &topo, points.len(), &s)? {
            Rest::Fixed { points, source } => Some((widen(&points), source)),
            Rest::Current => None,
        },
    };
    input.check_composition()?;
    dests.check_layers(&input.layer_files())?;
    let up = match input.layer_metadata()?.up_axis.as_deref() {
        Some("Z") => UpAxis::Z,
        _ => UpAxis::Y,
    };
    Ok(Drawn { counts: topo.counts, indices: topo.indices, points: widen(&points), rest, time, up })
}

pub fn run(args: RenderArgs) -> CliResult {
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if v == 0 || v > MAX_DIMENSION {
            return Err(format!("{name} must be between 1 and {MAX_DIMENSION}, got {v}"));
        }
    }
    let mut dests = Destinations::new(&[&args.input]);
    dests.add(&args.output, "image", &["png"]).map_err(|e| e.to_string())?;
    let file = args.input.display().to_string();
    let d = patchrelax_usd::guard::contain(&file, || read_mesh(&args, &dests)).map_err(|e| e.to_string())?;
    let mesh = MeshRef { points: &d.points, face_vertex_counts: &d.counts, face_vertex_indices: &d.indices };
    mesh.validate().map_err(|e| format!("{file}: {}: cannot draw at {}: {e}", args.prim, Time(d.time)))?;
    let camera = Camera::frame_meshes_with(&[mesh], ViewDir::ThreeQuarter, d.up);
    let scalars = d.rest.as_ref().map(|(rest, _)| edge_length_log_ratio(&mesh, rest));
    let range = scalars.as_ref().map(|s| {
        let mut m: Vec<f64> = s.iter().filter(|v| v.is_finite()).map(|v| v.abs()).collect();
        m.sort_by(f64::total_cmp);
        let r = m.get(m.len() * 95 / 100).or(m.last()).copied().unwrap_or(RANGE_MIN).max(RANGE_MIN);
        (-r, r)
    });
    let options = RenderOptions {
        width: args.width,
        height: args.height,
        face_scalar: scalars.as_deref(),
        scalar_range: range,
        legend: scalars.is_some().then(|| "log2 edge length / rest".to_owned()),
        ..RenderOptions::default()
    };
    let image = render(&mesh, &camera, &options);
    let png = encode_png(&image);
    Staged::write(&args.output, |w| w.write_all(&png)).and_then(Staged::commit).map_err(|e| e.to_string())?;
    let coloured = match &d.rest {
        Some((_, source)) => format!(", coloured against {source}"),
        None => String::new(),
    };
    println!(
        "rendered {} at {} ({} points, {} faces{coloured}) -> {} ({}x{})",
        args.prim,
        Time(d.time),
        d.points.len(),
        d.counts.len(),
        args.output.display(),
        image.width,
        image.height
    );
    Ok(())
}
