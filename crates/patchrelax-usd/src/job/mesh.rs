//! Reading one mesh for a relax: its settings (schema, then overrides), topology, posed points at the selected
//! sample times (skinned by UsdSkel when it is bound), rest layout, mask and pinned vertices, envelopes and
//! authored normals.

use crate::error::{Error, Result};
use crate::input::layout::{self, RestLayout};
use crate::input::read::{self, Input};
use crate::input::skel::Skinned;
use crate::schema::{self, Overrides, PrimSettings};

use super::Job;
use super::normals::{AuthoredNormals, authored_normals};

/// Everything read from the stage for one mesh.
pub(super) struct MeshInput {
    pub(super) settings: PrimSettings,
    pub(super) topo: read::Topology,
    /// Stage times of the `points` samples (`None`: a default value only).
    pub(super) times: Option<Vec<f64>>,
    /// Which of them `--frames` selects.
    pub(super) selected: Vec<bool>,
    pub(super) poses: Vec<Vec<[f32; 3]>>,
    pub(super) rest: RestLayout,
    /// Per-run core settings (with the mask primvar read) and the rest settings.
    pub(super) core: patchrelax::Settings,
    pub(super) rest_settings: patchrelax::RestSettings,
    /// A time-sampled mask read at each selected frame (same layout as `poses`; `None` for the others); empty when
    /// the mask is static (then it is `core.mask`) or there is none.
    pub(super) frame_masks: Vec<Option<Vec<f64>>>,
    /// The envelope of each pose: output = input + envelope · (relaxed − input).
    pub(super) envelopes: Vec<f64>,
    pub(super) normals: Vec<AuthoredNormals>,
    /// The UsdSkel skinning when the mesh is skinned (`poses` are then its skinned points, see [`crate::input::skel`]).
    pub(super) skinned: Option<Skinned>,
    /// For a skinned mesh, the per-vertex rigid prior from its skin weights (one entry per point: the largest
    /// normalised joint weight, 1.0 for a vertex fully weighted to one joint, lower in blend zones, 0.5 halfway
    /// between two joints); `None` for other meshes. Not used by the core yet: it is the input of the core's
    /// rigidity measure, to be handed to it with the other per-run core data.
    pub(super) rigid_prior: Option<Vec<f64>>,
}

impl MeshInput {
    pub(super) fn point_count(&self) -> usize {
        self.poses[0].len()
    }
}

/// Read a mesh's settings (schema, then overrides), topology, posed points, rest, mask and authored normals.
/// With `window`, only those sample times are read and relaxed (a value clip's).
pub(super) fn read_mesh(
    input: &Input,
    path: &str,
    job: &Job,
    overrides: &Overrides,
    window: Option<&[f64]>,
) -> Result<MeshInput> {
    let file = input.file.as_str();
    let prim = input.mesh(path)?;
    let mut settings = PrimSettings::read_except(input, &prim, overrides)?;
    settings.apply(overrides);
    settings.check(file, path)?;
    let topo = input.topology(&prim)?;
    let skinned = Skinned::read(input, &prim)?;
    let (times, selected) = match window {
        Some(w) => (Some(w.to_vec()), vec![true; w.len()]),
        None => {
            let all_times = match &skinned {
                Some(s) => s.times.clone().unwrap_or_default(),
                None => input.sample_times(&prim, "points")?,
            };
            let times = (!all_times.is_empty()).then_some(all_times);
            let selected = select_frames(file, path, times.as_deref(), job.frames)?;
            (times, selected)
        }
    };
    let poses = match &skinned {
        Some(s) => s.poses(input, times.as_deref())?,
        None => input.read_vec3(&prim, "points", times.as_deref())?,
    };
    let point_count = poses[0].len();
    let rest = match skinned.as_ref().and_then(|s| skinned_rest(input, path, s, &settings).transpose()) {
        Some(rest) => rest?,
        None => layout::resolve(input, &prim, &topo, point_count, &settings)?,
    };
    let mut core = settings.core();
    let mut frame_masks = Vec::new();
    if !settings.mask_primvar.is_empty() {
        let name = layout::mask_attribute(input, &prim, &settings.mask_primvar)?;
        match times.as_deref() {
            Some(ts) if layout::mask_is_animated(input, &prim, &name)? => {
                frame_masks = ts
                    .iter()
                    .zip(&selected)
                    .map(|(&t, &sel)| {
                        sel.then(|| layout::read_mask(input, &prim, &name, point_count, Some(t))).transpose()
                    })
                    .collect::<Result<_>>()?;
            }
            _ => core.mask = Some(layout::read_mask(input, &prim, &name, point_count, None)?),
        }
    }
    if !settings.pin_subset.is_empty() {
        // Pinned vertices get mask 0 in the static mask and in every frame's mask.
        let pinned = layout::subset_vertices(input, &prim, &topo, &settings.pin_subset, point_count)?;
        let pin = |mask: &mut Vec<f64>| pinned.iter().for_each(|&v| mask[v] = 0.0);
        if frame_masks.is_empty() {
            pin(core.mask.get_or_insert_with(|| vec![1.0; point_count]));
        }
        frame_masks.iter_mut().flatten().for_each(pin);
    }
    let envelopes = schema::envelopes(input, &prim, &settings, overrides.envelope.is_some(), times.as_deref())?;
    let normals = authored_normals(input, &prim, &topo)?;
    let rest_settings = settings.rest();
    let rigid_prior = skinned.as_ref().map(|s| s.rigid_prior.clone());
    Ok(MeshInput {
        settings,
        topo,
        times,
        selected,
        poses,
        rest,
        core,
        rest_settings,
        frame_masks,
        envelopes,
        normals,
        skinned,
        rigid_prior,
    })
}

/// The rest of a skinned mesh where it differs from [`layout::resolve`]'s: with no rest prim (the default layout
/// `restPrim` unset) the bind pose, the mesh's own `points`; with layout `restTime` the skinned pose at that time
/// (unauthored: the animation's first sample). `None`: as for any mesh.
pub(super) fn skinned_rest(
    input: &Input,
    path: &str,
    skinned: &Skinned,
    settings: &PrimSettings,
) -> Result<Option<RestLayout>> {
    Ok(match settings.layout {
        schema::Layout::RestPrim if settings.rest_prim.is_none() => Some(RestLayout::Fixed {
            points: skinned.bind_pose(),
            source: format!(
                "{path}.points through primvars:skel:geomBindTransform (the bind pose of the skinned mesh)"
            ),
        }),
        schema::Layout::RestTime => {
            let time = settings.rest_time.or_else(|| skinned.times.as_ref().and_then(|t| t.first().copied()));
            Some(RestLayout::Fixed {
                points: skinned.pose(input, time)?,
                source: format!("{path} skinned by {} at {}", skinned.animation, crate::error::Time(time)),
            })
        }
        _ => None,
    })
}

/// The stage times a mesh is posed at: its animation's samples when UsdSkel skins it, else its `points` samples.
pub(super) fn pose_times(input: &Input, path: &str) -> Result<Vec<f64>> {
    let prim = input.mesh(path)?;
    match Skinned::read(input, &prim)? {
        Some(s) => Ok(s.times.unwrap_or_default()),
        None => input.sample_times(&prim, "points"),
    }
}

/// Which samples `--frames START:END` selects (all without it; the single default value when there are no samples);
/// a range that selects none of the mesh's samples is an error naming them.
pub(super) fn select_frames(
    file: &str,
    path: &str,
    times: Option<&[f64]>,
    frames: Option<(f64, f64)>,
) -> Result<Vec<bool>> {
    let selected: Vec<bool> = match (times, frames) {
        (Some(ts), Some((a, b))) => ts.iter().map(|t| (a..=b).contains(t)).collect(),
        (Some(ts), None) => vec![true; ts.len()],
        (None, _) => vec![true],
    };
    if let (Some(ts), Some((a, b))) = (times, frames)
        && !selected.contains(&true)
    {
        let (first, last) = (ts[0], ts[ts.len() - 1]);
        return Err(Error::prim(
            file,
            path,
            format!("no points samples in frames {a}:{b} (its {} samples lie in {first}..{last})", ts.len()),
        ));
    }
    Ok(selected)
}
