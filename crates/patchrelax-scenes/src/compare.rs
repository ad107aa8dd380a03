//! Run the method, the §11 baselines and Blender's length-weighted Corrective Smooth on one scenario with matched iteration counts and measure each output:
//! edge-length error, inversions, volume change, span variation, distance to the ground truth, displacement and
//! wall time. The result is plain serialisable data (`ComparisonTable`); its text form lives in `table.rs`.

use crate::scenario::Scenario;
use glam::DVec3;
use patchrelax::baselines::{
    CorrectiveSmooth, CorrectiveSmoothParams, CotangentParams, DeltaMush, DeltaMushParams, SmoothParams, SmoothType,
    TaubinParams, smooth_cotangent, smooth_taubin, smooth_uniform,
};
use patchrelax::metrics::{edge_length_error, inverted_faces, relative_volume_change, span_variation};
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
use std::time::Instant;

/// Row label of the unrelaxed input.
pub const INPUT: &str = "input";
/// Row label of the method with the scenario's main settings.
pub const METHOD: &str = "patchrelax";
/// Row labels of the baselines.
pub const LAPLACIAN: &str = "laplacian";
pub const COTANGENT: &str = "cotangent";
pub const TAUBIN: &str = "taubin";
pub const DELTA_MUSH: &str = "delta mush";
/// Blender's Corrective Smooth in its length-weighted smooth type (`baselines::corrective_smooth`).
pub const CORRECTIVE_SMOOTH: &str = "corrective smooth lw";
/// Every baseline row, in table order.
pub const BASELINES: [&str; 5] = [LAPLACIAN, COTANGENT, TAUBIN, DELTA_MUSH, CORRECTIVE_SMOOTH];

/// The measurements of one method's output. Lengths are relative (edge error) or in mean rest edge lengths
/// (distances).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct MethodResult {
    /// Row label: `input`, `patchrelax`, a method variant, or a baseline.
    pub method: String,
    /// Mean `|l / l_ref − 1|` over the edges, against the ground truth (or the rest).
    pub edge_error: f64,
    /// Max of the same.
    pub edge_error_max: f64,
    /// Faces whose normal points against the orientation reference's.
    pub inverted_faces: usize,
    /// `(V − V_ref) / V_ref` on closed meshes, against the ground truth (or the rest).
    pub volume_change: Option<f64>,
    /// Mean `|ln(r / r_ref)|` of opposite-spoke ratios along the quad edge loops, against the ground truth (or the
    /// rest): how well the relative spacing of the loops is kept.
    pub span_variation: f64,
    /// The same against the input pose: how much the relative spacing changed.
    pub span_variation_input: f64,
    /// Mean distance to the ground truth, in mean rest edge lengths (`None` without a ground truth).
    pub truth_distance: Option<f64>,
    /// Max distance moved from the input, in mean rest edge lengths.
    pub max_displacement: f64,
    /// Skinned scenes (`Scenario::regions`): mean `|l / l_rest − 1|` over the joint's edges.
    pub joint_edge_error: Option<f64>,
    /// Skinned scenes: mean distance of the rigid vertices from where the rig put them, in mean rest edge lengths.
    pub rigid_moved: Option<f64>,
    /// Wall time in milliseconds, including any precompute (rest charts, Delta Mush bind).
    pub wall_ms: f64,
    /// Why the method produced no output (its row then measures the input).
    pub error: Option<String>,
    /// Output points (not serialised).
    #[serde(skip)]
    pub points: Vec<DVec3>,
}

/// All rows of one scenario plus the computed verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct ComparisonTable {
    /// Scenario name.
    pub scenario: String,
    /// Scenario description.
    pub description: String,
    /// What edge error and distances are measured against: `ground truth` or `rest`.
    pub reference: String,
    /// Iterations given to every iterative method.
    pub iterations: u32,
    /// Modeling mode: the rest is the input itself.
    pub modeling: bool,
    /// Mesh size.
    pub points: usize,
    /// Mesh faces.
    pub faces: usize,
    /// `input`, then the method and its variants, then the baselines.
    pub rows: Vec<MethodResult>,
    /// One line: which method wins which column (computed, ties reported).
    pub note: String,
}

impl ComparisonTable {
    /// The row labelled `method`.
    pub fn row(&self, method: &str) -> Option<&MethodResult> {
        self.rows.iter().find(|r| r.method == method)
    }
}

/// Run every method on `scenario` and measure the outputs.
pub fn compare(scenario: &Scenario) -> ComparisonTable {
    let stencils = scenario.stencils();
    let k = scenario.iterations;
    let pin = scenario.settings.pin_boundary;
    let mut outputs: Vec<(String, std::result::Result<Vec<DVec3>, String>, f64)> =
        vec![(INPUT.to_string(), Ok(scenario.pose.clone()), 0.0)];
    let timed = |f: &dyn Fn() -> patchrelax::Result<Vec<DVec3>>| {
        let start = Instant::now();
        let out = f().map_err(|e| e.to_string());
        (out, start.elapsed().as_secs_f64() * 1e3)
    };
    let method_runs = std::iter::once((METHOD.to_string(), scenario.settings.clone())).chain(scenario.variants.clone());
    for (label, settings) in method_runs {
        let (out, ms) = timed(&|| run_method(&stencils, scenario, &scenario.rest_settings, &settings));
        outputs.push((label, out, ms));
    }
    for (label, rest, settings) in crate::shape::shape_runs(scenario) {
        let (out, ms) = timed(&|| run_method(&stencils, scenario, &rest, &settings));
        outputs.push((label, out, ms));
    }
    let smooth = SmoothParams { iterations: k, lambda: 0.5, pin_boundary: pin };
    let (out, ms) = timed(&|| {
        let mut x = scenario.pose.clone();
        smooth_uniform(&stencils, &mut x, &smooth).map(|()| x)
    });
    outputs.push((LAPLACIAN.to_string(), out, ms));
    let cot = CotangentParams { iterations: k, lambda: 0.5, pin_boundary: pin, clamp_negative: true };
    let (out, ms) = timed(&|| {
        let mut x = scenario.pose.clone();
        smooth_cotangent(&stencils, &mut x, &cot).map(|()| x)
    });
    outputs.push((COTANGENT.to_string(), out, ms));
    let taubin = TaubinParams { iterations: k, lambda: 0.5, mu: -0.53, pin_boundary: pin };
    let (out, ms) = timed(&|| {
        let mut x = scenario.pose.clone();
        smooth_taubin(&stencils, &mut x, &taubin).map(|()| x)
    });
    outputs.push((TAUBIN.to_string(), out, ms));
    let mush = DeltaMushParams { smoothing_iterations: k, lambda: 0.5, pin_boundary: pin, scale: 1.0 };
    let (out, ms) = timed(&|| DeltaMush::bind(&stencils, &scenario.rest, &mush)?.deform(&stencils, &scenario.pose));
    outputs.push((DELTA_MUSH.to_string(), out, ms));
    let cs = CorrectiveSmoothParams {
        iterations: k,
        lambda: 0.5,
        smooth_type: SmoothType::LengthWeighted,
        pin_boundary: pin,
        scale: 1.0,
    };
    let (out, ms) =
        timed(&|| CorrectiveSmooth::bind(&stencils, &scenario.rest, &cs)?.deform(&stencils, &scenario.pose));
    outputs.push((CORRECTIVE_SMOOTH.to_string(), out, ms));

    let unit = crate::mesh::mean_edge_length(
        &crate::mesh::Topology { counts: scenario.counts.clone(), indices: scenario.indices.clone() },
        &scenario.rest,
    )
    .max(f64::MIN_POSITIVE);
    let rows: Vec<MethodResult> =
        outputs.into_iter().map(|(label, out, ms)| measure(&stencils, scenario, label, out, ms, unit)).collect();
    let mut table = ComparisonTable {
        scenario: scenario.name.clone(),
        description: scenario.description.clone(),
        reference: if scenario.ground_truth.is_some() { "ground truth" } else { "rest" }.to_string(),
        iterations: k,
        modeling: scenario.rest == scenario.pose,
        points: scenario.rest.len(),
        faces: scenario.counts.len(),
        rows,
        note: String::new(),
    };
    table.note = crate::table::verdict(&table);
    table
}

fn run_method(
    stencils: &Stencils,
    scenario: &Scenario,
    rest: &RestSettings,
    settings: &Settings,
) -> patchrelax::Result<Vec<DVec3>> {
    let rest = Rest::new(stencils, &scenario.rest, rest)?;
    let mut x = scenario.pose.clone();
    relax(stencils, &rest, &mut x, settings)?;
    Ok(x)
}

fn measure(
    stencils: &Stencils,
    scenario: &Scenario,
    method: String,
    out: std::result::Result<Vec<DVec3>, String>,
    wall_ms: f64,
    unit: f64,
) -> MethodResult {
    let (points, error) = match out {
        Ok(p) if p.iter().all(|q| q.is_finite()) => (p, None),
        Ok(_) => (scenario.pose.clone(), Some("non-finite output".to_string())),
        Err(e) => (scenario.pose.clone(), Some(e)),
    };
    let reference = scenario.reference();
    let edge = edge_length_error(stencils, &points, reference).unwrap_or_default();
    MethodResult {
        method,
        edge_error: edge.mean,
        edge_error_max: edge.max,
        inverted_faces: inverted_faces(stencils, &points, scenario.orientation()).unwrap_or(0),
        volume_change: relative_volume_change(stencils, &points, reference).ok().flatten(),
        span_variation: span_variation(stencils, &points, reference).map(|s| s.mean).unwrap_or(0.0),
        span_variation_input: span_variation(stencils, &points, &scenario.pose).map(|s| s.mean).unwrap_or(0.0),
        truth_distance: scenario
            .ground_truth
            .as_deref()
            .map(|gt| distances(&points, gt, unit).sum::<f64>() / points.len().max(1) as f64),
        max_displacement: distances(&points, &scenario.pose, unit).fold(0.0, f64::max),
        joint_edge_error: scenario.regions.as_ref().map(|r| r.joint_edge_error(stencils, &points, &scenario.rest)),
        rigid_moved: scenario.regions.as_ref().map(|r| r.rigid_moved(&points, &scenario.pose, unit)),
        wall_ms,
        error,
        points,
    }
}

/// Per-point distances between two point sets, in units of `unit`.
fn distances<'a>(a: &'a [DVec3], b: &'a [DVec3], unit: f64) -> impl Iterator<Item = f64> + 'a {
    a.iter().zip(b).map(move |(p, q)| (*p - *q).length() / unit)
}
