//! `patchrelax render`: a PNG of one Mesh of a stage at one time, Lambert-shaded with its wireframe, seen from a
//! chosen direction (3/4 view by default) with the stage's `upAxis` up. With a rest (`--rest-prim` or
//! `--rest-time`) faces are coloured by the mean log2 ratio of their edge lengths to the rest, with a legend.
//! Several stages (`render A.usda B.usda …`) are drawn side by side through one camera and one colour range, each
//! under its label, so a before | after | other comparison can be judged by eye; `--focus` frames a region (a prim's
//! bounds or a point and a radius) instead of the whole meshes.

use crate::CliResult;
use clap::{ArgGroup, Args};
use patchrelax_render::{
    Camera, MAX_DIMENSION, MeshRef, RenderOptions, Tile, UpAxis, ViewDir, edge_length_log_ratio, encode_png,
    layout_size, render, shared_range, side_by_side,
};
use patchrelax_usd::error::{Error, Time};
use patchrelax_usd::input::layout::{self, RestLayout};
use patchrelax_usd::input::read::{self, Input};
use patchrelax_usd::output::atomic::{Destinations, Staged};
use patchrelax_usd::{Layout, PrimSettings};
use std::path::{Path, PathBuf};

const EXAMPLES: &str = "\
Examples:
  patchrelax render shot.usda --prim /World/Char/Geo/body --time 1001 -o body.png
  # faces coloured by edge-length change against the rest prim
  patchrelax render shot.preview.usda --prim /World/cloth --time 12 --rest-prim /World/clothRest -o cloth.png
  # before | after, side by side: one camera, one colour range, zoomed onto the elbow
  patchrelax render shot.usda shot.preview.usda --label before --label after --prim /World/Char/Geo/body \\
      --time 1001 --rest-prim /World/Char/Rest --focus /World/Char/Geo/elbowLocator --range 0.3 -o elbow.png
  # a point and a radius instead of a prim; looking from the left and from above
  patchrelax render a.usda b.usda c.usda --prim /Anim/mesh --time 40 --rest-time 1 --focus 0.2,1.4,0 --radius 0.3 \\
      --azimuth -90 --elevation 30 -o cmp.png

Without --time the mesh is drawn at its earliest time sample (its default value when it has none); with several
stages those must agree, else give --time. A relaxed layer written by `relax -o` holds only overrides: give the
--preview stage (or any stage that composes it) to draw the relaxed mesh. The colour range is symmetric around 0
(blue: shorter edges than the rest, red: longer); --range R fixes it to -R..R (values beyond saturate), else it
covers 95% of the faces of every tile together. With several stages or a --label, --width/--height are the size of
each tile, and the captions above and one legend below are added; a single unlabelled stage is exactly W x H. --focus PRIM frames the ball around PRIM's bounds (its points at the time, read from the
first stage; --radius overrides the ball's radius); --focus X,Y,Z needs --radius. --zoom Z > 1 magnifies either
framing: around the focus, else, with a rest, around the face whose edge lengths changed most (of any tile; the
summary line names it), else around the middle of the meshes' bounds.";

/// Smallest half-width of the automatic colour range (log2 units), so a nearly undeformed mesh is not drawn
/// saturated.
const RANGE_MIN: f64 = 0.05;
/// Default view: azimuth and elevation of the 3/4 view.
const AZIMUTH: f64 = 35.0;
const ELEVATION: f64 = 20.0;
/// The widest or tallest side-by-side image.
const MAX_PANEL: u32 = 4 * MAX_DIMENSION;

/// Render meshes of one or more stages to PNG, side by side through one camera, optionally coloured by edge-length
/// change against a rest.
#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
#[command(group(ArgGroup::new("rest").args(["rest_prim", "rest_time"])))]
pub struct RenderArgs {
    /// Input stages (.usda, .usdc, .usd, .usdz); several are drawn side by side, left to right.
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The Mesh to draw: once for every stage, or once per stage in the same order.
    #[arg(long, value_name = "PATH", required = true)]
    pub prim: Vec<String>,
    /// Time code to read the points at, the same for every stage (default: the earliest sample, else the default
    /// value).
    #[arg(long, visible_alias = "frame", value_name = "T", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub time: Option<f64>,
    /// Caption of each tile, once per stage in the same order (default: the file name).
    #[arg(long, value_name = "TEXT")]
    pub label: Vec<String>,
    /// Colour by edge-length change against this prim's points (default value, else earliest sample), in each stage.
    #[arg(long, value_name = "PATH")]
    pub rest_prim: Option<String>,
    /// Colour by edge-length change against the mesh's own points at this time code.
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub rest_time: Option<f64>,
    /// Fix the colour range to -R..R (log2 edge length / rest; R > 0), the same for every tile.
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = parse_positive)]
    pub range: Option<f64>,
    /// View direction: degrees turned from the front towards +X (default 35).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, value_parser = crate::parse_finite)]
    pub azimuth: Option<f64>,
    /// View direction: degrees above the horizon, -90 to 90 (default 20).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, value_parser = parse_elevation)]
    pub elevation: Option<f64>,
    /// Magnify the framed region Z times (Z > 0; 1 = fit): around --focus, else (with a rest) around the face of
    /// largest edge-length change, else the middle of the bounds.
    #[arg(long, value_name = "Z", allow_hyphen_values = true, value_parser = parse_positive)]
    pub zoom: Option<f64>,
    /// Frame a region instead of the whole meshes: a prim with points (its bounds) or a point X,Y,Z (with --radius).
    #[arg(long, value_name = "PRIM-PATH|X,Y,Z", allow_hyphen_values = true, value_parser = parse_focus)]
    pub focus: Option<Focus>,
    /// Radius of the focus region (R > 0), in scene units.
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = parse_positive, requires = "focus")]
    pub radius: Option<f64>,
    /// Tiles per row (default: all in one row).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub columns: Option<u32>,
    /// Width of each tile in pixels.
    #[arg(long, value_name = "W", default_value_t = 800, allow_negative_numbers = true)]
    pub width: u32,
    /// Height of each tile in pixels.
    #[arg(long, value_name = "H", default_value_t = 600, allow_negative_numbers = true)]
    pub height: u32,
    /// Output PNG.
    #[arg(short, long, value_name = "OUT.png")]
    pub output: PathBuf,
}

/// `--focus`.
#[derive(Clone, Debug, PartialEq)]
pub enum Focus {
    Prim(String),
    Point([f64; 3]),
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(_) => Err(format!("must be a finite number > 0, got {s:?}")),
        Err(_) => Err(format!("{s:?} is not a number")),
    }
}

fn parse_elevation(s: &str) -> Result<f64, String> {
    match crate::parse_finite(s)? {
        x if (-90.0..=90.0).contains(&x) => Ok(x),
        _ => Err(format!("must lie in [-90, 90] degrees, got {s:?}")),
    }
}

/// `--focus`: an absolute prim path, or three finite numbers separated by commas.
pub fn parse_focus(s: &str) -> Result<Focus, String> {
    let s = s.trim();
    if s.starts_with('/') {
        return Ok(Focus::Prim(s.to_owned()));
    }
    let numbers: Vec<f64> = s.split(',').map(crate::parse_finite).collect::<Result<_, _>>().map_err(|_| {
        format!("must be an absolute prim path (/World/elbow) or a point X,Y,Z of finite numbers, got {s:?}")
    })?;
    match numbers[..] {
        [x, y, z] => Ok(Focus::Point([x, y, z])),
        _ => Err(format!("a focus point has 3 coordinates X,Y,Z, got {} in {s:?}", numbers.len())),
    }
}

/// A usage error found after parsing (counts that do not match, a missing companion flag): status 2, one line.
fn usage(message: String) -> ! {
    clap::Error::raw(clap::error::ErrorKind::ArgumentConflict, format!("{message}\n")).exit()
}

/// What the command read from one stage.
struct Drawn {
    file: String,
    prim: String,
    counts: Vec<i32>,
    indices: Vec<i32>,
    points: Vec<[f64; 3]>,
    rest: Option<(Vec<[f64; 3]>, String)>,
    time: Option<f64>,
    up: UpAxis,
    /// Bounds of the focus prim's points (first stage only).
    focus: Option<([f64; 3], [f64; 3])>,
}

fn widen(points: &[[f32; 3]]) -> Vec<[f64; 3]> {
    points.iter().map(|p| p.map(f64::from)).collect()
}

/// Bounds of `points`, or `None` when there are none.
fn bounds(points: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    }))
}

fn read_mesh(
    path: &Path,
    prim_path: &str,
    args: &RenderArgs,
    focus_prim: Option<&str>,
    dests: &Destinations,
) -> patchrelax_usd::Result<Drawn> {
    let input: Input = read::open(path)?;
    let prim = input.prim(prim_path)?;
    let type_name = input.type_name(&prim)?;
    if type_name != "Mesh" {
        let shown = if type_name.is_empty() { "an untyped prim".to_owned() } else { format!("of type {type_name}") };
        // A layer `relax -o` wrote holds only `over`s: the mesh is the stage that composes it over the input.
        let hint = if type_name.is_empty() {
            " (a layer of overrides, like the one `relax -o` writes, has no meshes of its own: render the --preview \
             stage, which composes it over the input)"
        } else {
            ""
        };
        return Err(Error::prim(&input.file, prim_path, format!("is {shown}, not a Mesh{hint}")));
    }
    let topo = input.topology(&prim)?;
    let time = match args.time {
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
            RestLayout::Fixed { points, source } => Some((widen(&points), source)),
            RestLayout::Current => None,
        },
    };
    let focus = match focus_prim {
        None => None,
        Some(f) => {
            let fp = input.prim(f)?;
            let at = time.as_ref().map(std::slice::from_ref);
            let pts = widen(&input.read_vec3(&fp, "points", at)?.into_iter().next().unwrap_or_default());
            if pts.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
                return Err(Error::attribute(&input.file, f, "points", "has non-finite points; cannot focus on it"));
            }
            Some(
                bounds(&pts)
                    .ok_or_else(|| Error::attribute(&input.file, f, "points", "is empty; cannot focus on it"))?,
            )
        }
    };
    input.check_composition()?;
    dests.check_layers(&input.layer_files())?;
    let up = match input.layer_metadata()?.up_axis.as_deref() {
        Some("Z") => UpAxis::Z,
        _ => UpAxis::Y,
    };
    Ok(Drawn {
        file: input.file.clone(),
        prim: prim_path.to_owned(),
        counts: topo.counts,
        indices: topo.indices,
        points: widen(&points),
        rest,
        time,
        up,
        focus,
    })
}

/// The camera every tile shares: the focus region if one is given, else all meshes framed together; then zoomed.
/// Without --focus, a --zoom above 1 with a rest centres on the face of largest edge-length change (of any tile), not
/// on the middle of the bounds (often empty space, or a part that did not change); the note says where.
fn camera(args: &RenderArgs, drawn: &[Drawn], meshes: &[MeshRef]) -> CliResult<(Camera, Option<String>)> {
    let view = ViewDir::Orbit {
        azimuth_deg: args.azimuth.unwrap_or(AZIMUTH),
        elevation_deg: args.elevation.unwrap_or(ELEVATION),
    };
    let up = drawn[0].up;
    let zoom = args.zoom.unwrap_or(1.0);
    let mut note = None;
    let camera = match &args.focus {
        None if zoom > 1.0 => {
            let mut framed = Camera::frame_meshes_with(meshes, view, up);
            if let Some((tile, face, center)) = largest_change(drawn, meshes) {
                framed.center = center;
                note = Some(format!(
                    ", zoomed {zoom}x on the largest edge change (face {face} of {}, at {:.4}, {:.4}, {:.4})",
                    drawn[tile].file, center[0], center[1], center[2]
                ));
            }
            framed
        }
        None => Camera::frame_meshes_with(meshes, view, up),
        Some(Focus::Point(c)) => {
            let r = args.radius.unwrap_or_else(|| usage("--focus X,Y,Z needs --radius R".to_owned()));
            Camera::focus(*c, r, view, up)
        }
        Some(Focus::Prim(path)) => {
            let (lo, hi) = drawn[0].focus.expect("read with the first stage");
            let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
            let half_diagonal = (0..3).map(|k| (0.5 * (hi[k] - lo[k])).powi(2)).sum::<f64>().sqrt();
            let r = args.radius.unwrap_or(half_diagonal);
            if !(r > 0.0 && r.is_finite()) {
                return Err(format!(
                    "{}: {path}: its points are all at one place, so they give no focus radius; add --radius R",
                    drawn[0].file
                ));
            }
            Camera::focus(centre, r, view, up)
        }
    };
    Ok((camera.zoomed(zoom), note))
}

/// The tile, face and face centroid (in that tile's points) of the largest |log2 edge length / rest| over the tiles
/// that have a rest; `None` without a rest.
fn largest_change(drawn: &[Drawn], meshes: &[MeshRef]) -> Option<(usize, usize, [f64; 3])> {
    let mut best: Option<(f64, usize, usize)> = None;
    for (tile, (d, mesh)) in drawn.iter().zip(meshes).enumerate() {
        let Some((rest, _)) = &d.rest else { continue };
        for (face, v) in edge_length_log_ratio(mesh, rest).iter().enumerate().filter(|(_, v)| v.is_finite()) {
            if best.is_none_or(|(b, _, _)| v.abs() > b) {
                best = Some((v.abs(), tile, face));
            }
        }
    }
    let (_, tile, face) = best?;
    let d = &drawn[tile];
    let start: usize = d.counts[..face].iter().map(|&c| c as usize).sum();
    let corners = &d.indices[start..start + d.counts[face] as usize];
    let mut center = [0.0; 3];
    for &v in corners {
        (0..3).for_each(|k| center[k] += d.points[v as usize][k] / corners.len() as f64);
    }
    Some((tile, face, center))
}

pub fn run(args: RenderArgs) -> CliResult {
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if v == 0 || v > MAX_DIMENSION {
            return Err(format!("{name} must be between 1 and {MAX_DIMENSION}, got {v}"));
        }
    }
    let n = args.inputs.len();
    if args.prim.len() != 1 && args.prim.len() != n {
        usage(format!("--prim is given {} times for {n} stages: give it once, or once per stage", args.prim.len()));
    }
    if !args.label.is_empty() && args.label.len() != n {
        usage(format!("--label is given {} times for {n} stages: give it once per stage", args.label.len()));
    }
    if matches!(args.focus, Some(Focus::Point(_))) && args.radius.is_none() {
        usage("--focus X,Y,Z needs --radius R (the size of the region to frame)".to_owned());
    }
    let side_by_side_layout = n > 1 || !args.label.is_empty();
    let columns = args.columns.map_or(0, |c| c as usize);
    if side_by_side_layout {
        let (w, h) = layout_size(n, columns, args.width, args.height, true);
        if w > MAX_PANEL || h > MAX_PANEL {
            return Err(format!(
                "{n} tiles of {}x{} make a {w}x{h} image, over {MAX_PANEL} pixels: use smaller tiles or --columns",
                args.width, args.height
            ));
        }
    }
    let inputs: Vec<&Path> = args.inputs.iter().map(PathBuf::as_path).collect();
    let mut dests = Destinations::new(&inputs);
    dests.add(&args.output, "image", &["png"]).map_err(|e| e.to_string())?;
    let focus_prim = match &args.focus {
        Some(Focus::Prim(p)) => Some(p.as_str()),
        _ => None,
    };
    let mut drawn: Vec<Drawn> = Vec::with_capacity(n);
    for (i, path) in args.inputs.iter().enumerate() {
        let prim = &args.prim[if args.prim.len() == 1 { 0 } else { i }];
        let file = path.display().to_string();
        let focus = if i == 0 { focus_prim } else { None };
        let d = patchrelax_usd::panics::contain(&file, || read_mesh(path, prim, &args, focus, &dests))
            .map_err(|e| e.to_string())?;
        drawn.push(d);
    }
    if let Some(other) = drawn.iter().find(|d| d.time != drawn[0].time) {
        return Err(format!(
            "the stages start at different times ({}: {}, {}: {}); give --time T to draw them at one time",
            drawn[0].file,
            Time(drawn[0].time),
            other.file,
            Time(other.time)
        ));
    }
    if let Some(other) = drawn.iter().find(|d| d.up != drawn[0].up) {
        return Err(format!(
            "{} and {} have different upAxis, so one camera cannot show both upright",
            drawn[0].file, other.file
        ));
    }
    let meshes: Vec<MeshRef> = drawn
        .iter()
        .map(|d| MeshRef { points: &d.points, face_vertex_counts: &d.counts, face_vertex_indices: &d.indices })
        .collect();
    for (d, mesh) in drawn.iter().zip(&meshes) {
        mesh.validate().map_err(|e| format!("{}: {}: cannot draw at {}: {e}", d.file, d.prim, Time(d.time)))?;
    }
    let (camera, zoom_note) = camera(&args, &drawn, &meshes)?;
    let scalars: Vec<Option<Vec<f64>>> = drawn
        .iter()
        .zip(&meshes)
        .map(|(d, mesh)| d.rest.as_ref().map(|(rest, _)| edge_length_log_ratio(mesh, rest)))
        .collect();
    let coloured = scalars.iter().any(Option::is_some);
    let range = match args.range {
        Some(r) => Some((-r, r)),
        None if coloured => {
            let sets: Vec<&[f64]> = scalars.iter().flatten().map(Vec::as_slice).collect();
            Some(shared_range(&sets, 0.95, RANGE_MIN, f64::INFINITY))
        }
        None => None,
    };
    let options = RenderOptions {
        width: args.width,
        height: args.height,
        scalar_range: range,
        legend: coloured.then(|| "log2 edge length / rest".to_owned()),
        ..RenderOptions::default()
    };
    let image = if side_by_side_layout {
        let labels: Vec<String> = (0..n)
            .map(|i| match args.label.get(i) {
                Some(l) => l.clone(),
                None => args.inputs[i].file_name().map_or(drawn[i].file.clone(), |f| f.to_string_lossy().into_owned()),
            })
            .collect();
        let tiles: Vec<Tile> =
            (0..n).map(|i| Tile { label: &labels[i], mesh: meshes[i], face_scalar: scalars[i].as_deref() }).collect();
        side_by_side(&tiles, &camera, columns, &options)
    } else {
        render(&meshes[0], &camera, &RenderOptions { face_scalar: scalars[0].as_deref(), ..options })
    };
    let png = encode_png(&image);
    Staged::write(&args.output, |w| w.write_all(&png)).and_then(Staged::commit).map_err(|e| e.to_string())?;
    let d = &drawn[0];
    let coloured = match (&d.rest, range) {
        (Some((_, source)), Some((_, r))) => format!(", coloured against {source}, range -{r:.3}..{r:.3}"),
        _ => String::new(),
    };
    let stages = if n > 1 { format!(" of {n} stages side by side") } else { String::new() };
    println!(
        "rendered {} at {}{stages} ({} points, {} faces{coloured}{}) -> {} ({}x{})",
        d.prim,
        Time(d.time),
        d.points.len(),
        d.counts.len(),
        zoom_note.unwrap_or_default(),
        args.output.display(),
        image.width,
        image.height
    );
    Ok(())
}
