//! Normals and motion vectors of the relaxed output: the normals attributes a mesh authors are recomputed for the
//! relaxed points keeping their smoothing groups ([`crate::output::derived`]), its motion vectors blocked.

use crate::error::Result;
use crate::input::layout;
use crate::input::read::{self, Input};
use crate::output::derived::{self, Interpolation, SmoothingGroups};
use crate::output::write::NormalsOutput;
use openusd::sdf::Value;
use openusd::usd;
use rayon::prelude::*;

use super::mesh::MeshInput;

/// Extent of every frame and the authored normals recomputed for the relaxed points, keeping their smoothing
/// groups (blocked ones stay blocked).
pub(super) fn derive(mesh: &MeshInput) -> (Vec<[[f32; 3]; 2]>, Vec<NormalsOutput>) {
    let extents = mesh.poses.par_iter().map(|p| derived::extent(p)).collect();
    let normals = mesh
        .normals
        .iter()
        .map(|n| NormalsOutput {
            values: match n.output.interpolation {
                Some(interp) => mesh
                    .poses
                    .par_iter()
                    .map(|p| derived::normals_keeping(&mesh.topo, p, interp, n.groups.as_ref()))
                    .collect(),
                None => Vec::new(),
            },
            ..n.output.clone()
        })
        .collect();
    (extents, normals)
}

/// An authored normals attribute and, for `faceVarying`/`uniform` values that fit the topology, the smoothing
/// groups its values define (kept by the recomputed normals, see [`crate::output::derived`]).
pub(super) struct AuthoredNormals {
    pub(super) output: NormalsOutput,
    pub(super) groups: Option<SmoothingGroups>,
}

impl AuthoredNormals {
    /// For the report, e.g. `normals (faceVarying, recomputed keeping 500 smoothing groups)`.
    pub(super) fn describe(&self) -> String {
        let n = &self.output;
        match (n.interpolation, &self.groups) {
            (None, _) if MOTION.contains(&n.attr.as_str()) => format!("{} (blocked: {MOTION_REASON})", n.attr),
            (None, _) => format!("{} (blocked)", n.attr),
            (Some(i), Some(g)) => {
                format!("{} ({}, recomputed keeping {} smoothing groups)", n.attr, i.token(), g.len())
            }
            (Some(i @ (Interpolation::FaceVarying | Interpolation::Uniform)), None) => format!(
                "{} ({}, recomputed without smoothing groups: the authored values do not fit the topology)",
                n.attr,
                i.token()
            ),
            (Some(i), None) => format!("{} ({}, recomputed)", n.attr, i.token()),
        }
    }
}

/// The normals attributes the mesh authors (`normals`, `primvars:normals`) with their interpolation and, for
/// faceVarying and uniform ones, the smoothing groups of their values (default, else earliest sample; indices
/// expanded).
pub(super) fn authored_normals(input: &Input, prim: &usd::Prim, topo: &read::Topology) -> Result<Vec<AuthoredNormals>> {
    let path = prim.path().as_str();
    let mut out = Vec::new();
    for (name, fallback) in [("normals", Interpolation::Vertex), ("primvars:normals", Interpolation::Constant)] {
        let attr = prim.attribute(name);
        let Some(type_name) = attr.type_name().map_err(|e| input.attr_err(path, name, &e))? else { continue };
        let Some(value) = input.static_value(&attr)? else { continue };
        let interp = attr.get_metadata::<Value>("interpolation").map_err(|e| input.attr_err(path, name, &e))?;
        let interpolation = match interp.as_ref().and_then(|v| v.as_str()) {
            None => Some(fallback),
            Some(token) => Interpolation::parse(token),
        };
        let indices = layout::primvar_indices(input, prim, name, None)?;
        let block_indices = indices.is_some();
        let groups = match interpolation {
            Some(i @ (Interpolation::FaceVarying | Interpolation::Uniform)) => {
                // Values that are not 3-vectors or indices out of range: no groups (recomputed as without them).
                let values = read::vec3_array(value).ok();
                let values = match (values, &indices) {
                    (Some(v), Some(ix)) => ix
                        .iter()
                        .map(|&k| usize::try_from(k).ok().and_then(|k| v.get(k).copied()))
                        .collect::<Option<Vec<_>>>(),
                    (v, None) => v,
                    (None, Some(_)) => None,
                };
                values.and_then(|v| SmoothingGroups::new(&topo.counts, &topo.indices, i, &v))
            }
            _ => None,
        };
        let output = NormalsOutput {
            attr: name.to_owned(),
            type_name: type_name.as_str().to_owned(),
            interpolation,
            values: Vec::new(),
            block_indices,
        };
        out.push(AuthoredNormals { output, groups });
    }
    // Velocities and accelerations are blocked, not recomputed: the input's describe the unrelaxed motion (motion
    // blur would disagree with the relaxed points by the correction's change per frame), and ones derived from
    // the relaxed samples would need each frame's neighbours, which a chunk or a `--frames` run does not have.
    // Blocked, renderers interpolate the relaxed points' own samples, which is consistent in every run.
    for name in MOTION {
        let attr = prim.attribute(name);
        let Some(type_name) = attr.type_name().map_err(|e| input.attr_err(path, name, &e))? else { continue };
        let sampled = attr.num_time_samples().map_err(|e| input.attr_err(path, name, &e))? > 0;
        let default = attr.get::<Value>().map_err(|e| input.attr_err(path, name, &e))?;
        if !sampled && default.is_none_or(|v| v.is_value_block()) {
            continue;
        }
        let type_name = type_name.as_str().to_owned();
        let output = NormalsOutput {
            attr: name.to_owned(),
            type_name,
            interpolation: None,
            values: Vec::new(),
            block_indices: false,
        };
        out.push(AuthoredNormals { output, groups: None });
    }
    Ok(out)
}

/// The motion attributes the output blocks when the mesh authors them (see [`authored_normals`]).
pub const MOTION: [&str; 2] = ["velocities", "accelerations"];

/// Why [`MOTION`] attributes are blocked, in the report.
pub(super) const MOTION_REASON: &str =
    "the input's values describe the unrelaxed motion; renderers use the relaxed points' samples";
