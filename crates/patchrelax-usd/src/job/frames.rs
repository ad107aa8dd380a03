//! Relaxing one mesh: its stencils and (fixed) rest built once, then its selected frames relaxed in parallel, each
//! from its own input pose, then extent and normals derived.

use crate::error::{Error, Result};
use crate::input::layout::RestLayout;
use crate::input::read::Input;
use crate::output::report::{FrameStats, PrimReport, PrimTimings, SkinnedReport};
use crate::output::write::PrimOutput;
use crate::schema::Overrides;
use patchrelax::{Stats, Stencils};
use rayon::prelude::*;
use std::time::Instant;

use super::envelope::blend;
use super::mesh::{MeshInput, read_mesh};
use super::normals::{AuthoredNormals, derive};
use super::{Job, Progress};

/// One mesh's relax: read it, build its stencils and rest, relax the selected frames, derive extent and normals.
pub(super) fn relax_prim(
    input: &Input,
    path: &str,
    job: &Job,
    overrides: &Overrides,
    window: Option<&[f64]>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(PrimOutput, PrimReport)> {
    let mut timings = PrimTimings::default();
    let t = Instant::now();
    let mut mesh = read_mesh(input, path, job, overrides, window)?;
    timings.read = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let prepared = prepare(input.file.as_str(), path, &mesh)?;
    timings.setup = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let relaxed = relax_frames(input.file.as_str(), path, &mut mesh, &prepared, progress)?;
    timings.relax = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (extents, normals) = derive(&mesh);
    timings.derived = t.elapsed().as_secs_f64();

    let report = PrimReport {
        path: path.to_owned(),
        rest: mesh.rest.describe(),
        points: mesh.point_count(),
        faces: mesh.topo.counts.len(),
        frames: relaxed.frames,
        copied_frames: relaxed.copied,
        stats: relaxed.stats,
        normals: mesh.normals.iter().map(AuthoredNormals::describe).collect(),
        skinned: mesh.skinned.as_ref().map(|s| SkinnedReport {
            skel_root: s.skel_root.clone(),
            skeleton: s.skeleton.clone(),
            animation: s.animation.clone(),
            normalised_weights: s.normalised,
            rigid_vertices: mesh.rigid_prior.as_deref().unwrap_or_default().iter().filter(|&&p| p >= 1.0).count(),
        }),
        settings: mesh.settings,
        timings,
    };
    let unbind_skeleton = mesh.skinned.is_some();
    let output =
        PrimOutput { path: path.to_owned(), times: mesh.times, points: mesh.poses, extents, normals, unbind_skeleton };
    Ok((output, report))
}

/// The mesh's stencils and, for a fixed rest, its rest precompute (built once, shared by every frame).
pub(super) struct Prepared {
    stencils: Stencils,
    rest: Option<patchrelax::Rest>,
}

pub(super) fn prepare(file: &str, path: &str, mesh: &MeshInput) -> Result<Prepared> {
    let point_count = mesh.point_count();
    let stencils = Stencils::from_polygons(&mesh.topo.counts, &mesh.topo.indices, point_count)
        .map_err(|e| Error::core(file, path, " (topology)", e))?;
    mesh.core.validate(point_count).map_err(|e| Error::core(file, path, "", e))?;
    let rest = match &mesh.rest {
        RestLayout::Fixed { points, source } => Some(
            patchrelax::Rest::new(&stencils, points, &mesh.rest_settings)
                .map_err(|e| Error::core(file, path, format!(" (rest {source})"), e))?,
        ),
        RestLayout::Current => None,
    };
    Ok(Prepared { stencils, rest })
}

/// What relaxing a mesh's frames did: the relaxed and the copied sample times, and the core's stats per frame.
pub(super) struct Relaxed {
    frames: Vec<Option<f64>>,
    copied: Vec<f64>,
    stats: Vec<FrameStats>,
}

/// Relax the selected frames in place, in parallel (each from its own input pose, A30); the first failure, in time
/// order, is the error.
pub(super) fn relax_frames(
    file: &str,
    path: &str,
    mesh: &mut MeshInput,
    prepared: &Prepared,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Relaxed> {
    let frame_count = mesh.selected.iter().filter(|s| **s).count();
    progress(Progress::Prim { index: 0, count: 1, path, frames: frame_count });
    let (stencils, times, rest_settings) = (&prepared.stencils, &mesh.times, &mesh.rest_settings);
    let (frame_masks, envelopes) = (&mesh.frame_masks, &mesh.envelopes);
    let results: Vec<Option<std::result::Result<Stats, (String, patchrelax::Error)>>> = mesh
        .poses
        .par_iter_mut()
        .zip(mesh.selected.par_iter())
        .enumerate()
        .map(|(i, (pose, &sel))| {
            if !sel {
                return None;
            }
            let at = match times {
                Some(ts) => format!(" at time {}", ts[i]),
                None => " at the default time".to_owned(),
            };
            let framed;
            let core = match frame_masks.get(i) {
                Some(Some(mask)) => {
                    framed = patchrelax::Settings { mask: Some(mask.clone()), ..mesh.core.clone() };
                    &framed
                }
                _ => &mesh.core,
            };
            let envelope = envelopes[i];
            let before = (envelope < 1.0).then(|| pose.clone());
            let result = match &prepared.rest {
                Some(r) => patchrelax::relax(stencils, r, pose, core).map_err(|e| (at, e)),
                None => patchrelax::Rest::new(stencils, pose, rest_settings)
                    .and_then(|r| patchrelax::relax(stencils, &r, pose, core))
                    .map_err(|e| (at, e)),
            };
            if let (Ok(_), Some(before)) = (&result, before) {
                blend(pose, &before, envelope);
            }
            progress(Progress::Frame);
            Some(result)
        })
        .collect();
    let mut relaxed =
        Relaxed { frames: Vec::with_capacity(frame_count), copied: Vec::new(), stats: Vec::with_capacity(frame_count) };
    for (i, r) in results.into_iter().enumerate() {
        let time = times.as_ref().map(|ts| ts[i]);
        match r {
            None => relaxed.copied.extend(time),
            Some(Err((at, e))) => return Err(Error::core(file, path, at, e)),
            Some(Ok(s)) => {
                relaxed.frames.push(time);
                relaxed.stats.push(FrameStats { time, envelope: mesh.envelopes[i], stats: s });
            }
        }
    }
    Ok(relaxed)
}
