//! `patchrelax compare SHOT --prim P [--rest-prim R] [--frames A:B]`: the user's own mesh as comparison scenarios,
//! one per frame, so the method and the baselines (Laplacian, cotangent, Taubin, Delta Mush, Corrective Smooth) run
//! on the same input (the baselines with the method's iteration count when it is fixed, else with
//! [`PEER_ITERATIONS`]): the mesh's points at each frame are the pose, the rest is `R` (else
//! the rest its PatchRelaxAPI settings name), and the method's settings are the mesh's schema settings. Without
//! `--frames` the frame farthest from the rest is compared (at most `MAX_FRAMES` with `--frames`).

use crate::CliResult;
use glam::DVec3;
use patchrelax_render::UpAxis;
use patchrelax_scenes::Scenario;
use patchrelax_usd::input::layout::{self, RestLayout};
use patchrelax_usd::input::read;
use patchrelax_usd::{Layout, PrimSettings};
use std::path::Path;

/// The baselines' iteration count when the method's is only a cap (a tolerance is set, the defaults): Delta Mush and
/// Corrective Smooth are filters whose result keeps changing with K, near their best joint error at 10–20 on the
/// skinned limb (docs/rigging.md), and run at the default cap of 200 they drift far from the pose.
pub const PEER_ITERATIONS: u32 = 20;

/// The most frames one `compare SHOT` run compares (each is a full table and, with `--png`, a panel).
pub const MAX_FRAMES: usize = 48;

/// The scenarios of `prim` in the stage at `path`: one per compared frame, in time order.
pub fn scenarios(
    path: &Path,
    prim_path: &str,
    rest_prim: Option<&str>,
    frames: Option<(f64, f64)>,
) -> CliResult<Vec<Scenario>> {
    let file = path.display().to_string();
    let result = patchrelax_usd::panics::contain(&file, || read_scenarios(path, prim_path, rest_prim, frames));
    result.map_err(|e| e.to_string())
}

fn read_scenarios(
    path: &Path,
    prim_path: &str,
    rest_prim: Option<&str>,
    frames: Option<(f64, f64)>,
) -> patchrelax_usd::Result<Vec<Scenario>> {
    use patchrelax_usd::error::Error;
    let input = read::open(path)?;
    let prim = input.mesh(prim_path)?;
    input.check_composition()?;
    let mut settings = PrimSettings::read(&input, &prim)?;
    if let Some(r) = rest_prim {
        settings.layout = Layout::RestPrim;
        settings.rest_prim = Some(r.to_owned());
    }
    let topo = input.topology(&prim)?;
    let times = input.sample_times(&prim, "points")?;
    let selected: Vec<f64> = match frames {
        Some((a, b)) => times.iter().copied().filter(|t| (a..=b).contains(t)).collect(),
        None => times.clone(),
    };
    if !times.is_empty() && selected.is_empty() {
        let (a, b) = frames.unwrap_or_default();
        return Err(Error::prim(&input.file, prim_path, format!("no points samples in --frames {a}:{b}")));
    }
    if selected.len() > MAX_FRAMES {
        return Err(Error::prim(
            &input.file,
            prim_path,
            format!("{} frames selected; compare at most {MAX_FRAMES} at a time (narrow --frames)", selected.len()),
        ));
    }
    let poses = input.read_vec3(&prim, "points", (!selected.is_empty()).then_some(selected.as_slice()))?;
    let point_count = poses.first().map_or(0, Vec::len);
    let rest = layout::resolve(&input, &prim, &topo, point_count, &settings)?;
    let widen = |p: &[[f32; 3]]| p.iter().map(|q| DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64)).collect();
    let up_axis = match input.layer_metadata()?.up_axis.as_deref() {
        Some("Z") => UpAxis::Z,
        _ => UpAxis::Y,
    };
    let core = settings.core();
    let mut out: Vec<(Option<f64>, Vec<DVec3>, Vec<DVec3>)> = Vec::new();
    for (i, pose) in poses.iter().enumerate() {
        let rest_points = match &rest {
            RestLayout::Fixed { points, .. } => widen(points),
            RestLayout::Current => widen(pose),
        };
        out.push((selected.get(i).copied(), rest_points, widen(pose)));
    }
    // Without --frames: the frame whose pose is farthest from its rest (the one a rigger looks at first).
    if frames.is_none() && out.len() > 1 {
        let spread = |(_, r, p): &(Option<f64>, Vec<DVec3>, Vec<DVec3>)| {
            r.iter().zip(p).map(|(a, b)| a.distance(*b)).sum::<f64>()
        };
        let far = (0..out.len()).max_by(|&a, &b| spread(&out[a]).total_cmp(&spread(&out[b]))).unwrap_or(0);
        out = vec![out.swap_remove(far)];
    }
    let stem = prim_path.rsplit('/').next().unwrap_or("mesh").to_owned();
    let scenarios = out
        .into_iter()
        .map(|(time, rest, pose)| {
            let at = time.map_or("default".to_owned(), |t| format!("{t}"));
            Scenario {
                name: format!("{stem}_{}", at.replace(['.', '-'], "_")),
                description: format!(
                    "{prim_path} of {} at time {at}, rest {}",
                    input.file,
                    match &rest_source(&settings) {
                        Some(s) => s.clone(),
                        None => "each frame itself (modeling)".to_owned(),
                    }
                ),
                counts: topo.counts.clone(),
                indices: topo.indices.clone(),
                rest,
                pose,
                ground_truth: None,
                orientation_reference: None,
                rest_settings: settings.rest(),
                settings: core.clone(),
                variants: Vec::new(),
                iterations: if core.tolerance.is_some() {
                    core.iterations.min(PEER_ITERATIONS)
                } else {
                    core.iterations
                },
                up_axis,
                view: Default::default(),
                regions: None,
            }
        })
        .collect();
    Ok(scenarios)
}

/// The rest the settings name, in words (`None`: each frame itself).
fn rest_source(s: &PrimSettings) -> Option<String> {
    match s.layout {
        Layout::Current => None,
        Layout::RestPrim => Some(format!("prim {}", s.rest_prim.as_deref().unwrap_or("?"))),
        Layout::RestTime => Some(s.rest_time.map_or("the earliest sample".to_owned(), |t| format!("time {t}"))),
        Layout::RestAttr => Some(format!("attribute {}", s.rest_attr)),
    }
}
