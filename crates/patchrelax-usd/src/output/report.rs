//! What a relax job did, per prim and in total: the `--report FILE.json` document and the source of the
//! command's summary line. Field names are camelCase in JSON.

use crate::error::{Error, Result};
use crate::output::atomic::Staged;
use crate::schema::PrimSettings;
use patchrelax::Stats;
use std::path::Path;

/// The whole job.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Report {
    /// `patchrelax`.
    pub tool: &'static str,
    /// Crate version.
    pub version: &'static str,
    pub input: String,
    pub output: String,
    pub preview: Option<String>,
    /// `--frames START:END` when given.
    pub frame_range: Option<[f64; 2]>,
    pub prims: Vec<PrimReport>,
    /// Meshes that could not be relaxed (only with `keep_going`; they are not in the output layer).
    pub failed: Vec<PrimFailure>,
    /// The one-line error of a run that failed (no layer was written); `null` when it ran.
    pub error: Option<String>,
    pub totals: Totals,
    pub timings: Timings,
}

/// One relaxed prim.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PrimReport {
    pub path: String,
    /// Settings after schema fallbacks and command-line overrides.
    pub settings: PrimSettings,
    /// Where the rest came from.
    pub rest: String,
    pub points: usize,
    pub faces: usize,
    /// Relaxed stage times (`null` for a default value).
    pub frames: Vec<Option<f64>>,
    /// Samples outside `--frames`, copied unchanged so the output layer does not hide them.
    pub copied_frames: Vec<f64>,
    /// Core statistics per relaxed frame.
    pub stats: Vec<FrameStats>,
    /// Authored normals attributes that were recomputed or blocked, and the blocked `velocities`/`accelerations`.
    pub normals: Vec<String>,
    /// For a mesh skinned by UsdSkel: where its poses came from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skinned: Option<SkinnedReport>,
    pub timings: PrimTimings,
}

/// The UsdSkel binding of a skinned mesh ([`crate::input::skel`]).
#[derive(Debug, Clone, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct SkinnedReport {
    pub skel_root: String,
    pub skeleton: String,
    pub animation: String,
    /// Vertices whose joint weights did not sum to 1 and were normalised.
    pub normalised_weights: usize,
    /// Vertices fully weighted to one joint (rigid prior 1).
    pub rigid_vertices: usize,
}

/// A mesh that could not be relaxed, and why (the one-line error).
#[derive(Debug, Clone, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PrimFailure {
    pub path: String,
    pub error: String,
    /// The error's advice, for the front end to spell (not in the JSON report).
    #[serde(skip)]
    pub advice: Option<crate::error::Advice>,
}

/// Core statistics of one frame.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct FrameStats {
    /// Stage time (`null` for a default value).
    pub time: Option<f64>,
    /// The envelope applied (1: the relaxed points as they are).
    pub envelope: f64,
    /// The core's statistics: `iterations` run, `lastStep` (the longest step of the last iteration, in mean rest
    /// edge lengths), `converged` (the tolerance was reached), `frozenVertices`, `skippedUpdates`, `diverged` (the
    /// divergence guard stopped the run and returned its last iterate before the growth).
    #[serde(flatten)]
    pub stats: Stats,
}

/// Seconds spent on one prim.
#[derive(Debug, Clone, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PrimTimings {
    /// Reading topology, points, rest and mask from the stage.
    pub read: f64,
    /// Building stencils and the rest precompute.
    pub setup: f64,
    /// The relaxation of all frames (wall clock, frames in parallel).
    pub relax: f64,
    /// Extent and normals.
    pub derived: f64,
}

/// Job totals.
#[derive(Debug, Clone, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Totals {
    pub prims: usize,
    /// Distinct stage times relaxed (of any prim).
    pub frames: usize,
    /// Relaxed frames summed over prims (mesh-frames).
    pub prim_frames: usize,
    /// Points summed over prims.
    pub vertices: usize,
    /// Points × relaxed frames.
    pub vertex_frames: usize,
}

/// Seconds spent per phase of the job.
#[derive(Debug, Clone, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Timings {
    /// Opening the stage and finding the prims.
    pub open: f64,
    /// Reading from the stage.
    pub read: f64,
    /// Stencils, rest precompute and relaxation.
    pub relax: f64,
    /// Extent and normals.
    pub derived: f64,
    /// Building and writing the output (and preview) layers.
    pub write: f64,
    pub total: f64,
}

impl Report {
    /// Stage the JSON report at `dest`.
    pub fn stage(&self, dest: &Path) -> Result<Staged> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::output(dest, format!("cannot encode: {e}")))?;
        Staged::write(dest, |w| w.write_all(&json))
    }
}
