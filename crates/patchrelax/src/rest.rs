//! Rest ("baseline patch layout") data precomputed once per rest shape (docs/method.md §8 precompute, A16).
//!
//! Per vertex: the span-aware weights of the rest chart (§4), the anchor spoke (A9, §13), the rest offset
//! `v̂ = Σ w ê` stored in the rest frame's coordinates so each iteration only builds the pose frame (§5–§6), the rest
//! frame itself (for rotation smoothing and the tangent surface mode), and the 2D rest offset `v̂^2D = Σ w û` in
//! anchor-aligned chart coordinates for the literal surface mode (§7).

use crate::error::Result;
use crate::frame::{newell_normal, star_normal, wedge_normal};
use crate::plan::{Plan, RestArrays};
use crate::points::{Point, check_points};
use crate::settings::{Anchor, BoundaryWeights, RestSettings, RotationMode};
use crate::stabilise::anchor::most_tangential;
use crate::stabilise::boundary::{is_curled, mirrored_weights};
use crate::stabilise::seams::Seams;
use crate::star::Star;
use crate::stencil::Stencils;
use crate::weights::span_weights;
use glam::{DMat3, DQuat, DVec2, DVec3};
use rayon::prelude::*;

/// The rest star has no chart: the vertex never moves (A27).
pub(crate) const NO_CHART: u8 = 1;
/// The rest star has no frame (vanishing normal or anchor): the vertex moves only when α = 0 (A29).
pub(crate) const NO_FRAME: u8 = 2;

/// Rest-dependent data, built once and reused for every frame relaxed against this rest.
#[derive(Debug, Clone)]
pub struct Rest {
    pub(crate) rotation_mode: RotationMode,
    pub(crate) anchor_rule: Anchor,
    /// Span-aware weights, one per spoke, in the stencils' flat spoke order.
    pub(crate) weights: Vec<f64>,
    /// Anchor spoke position within each ring.
    pub(crate) anchor: Vec<u16>,
    /// `v̂` in rest-frame coordinates `F̂ᵀ v̂`.
    pub(crate) offset: Vec<DVec3>,
    /// Rest frames `F̂ = [t̂ b̂ n̂]` as unit quaternions (identity where the star has none).
    pub(crate) frames: Vec<DQuat>,
    /// `v̂^2D`: anchor-aligned chart coordinates (`frames`) or raw chart coordinates (`fit`).
    pub(crate) offset2d: Vec<DVec2>,
    pub(crate) flags: Vec<u8>,
    pub(crate) boundary_rule: BoundaryWeights,
    /// λ|μ pairs the rest points were filtered with before the precompute (`shape.rs`).
    pub(crate) layout_prefilter: u32,
    /// Literal half-disk weights of boundary stars whose transfer weights are mirrored (per vertex: start in
    /// `half_disk`, or `u32::MAX` when the star uses one set of weights).
    pub(crate) half_disk_start: Vec<u32>,
    pub(crate) half_disk: Vec<f64>,
    /// `fit` mode only: rest points and rest chart points (per spoke).
    pub(crate) fit: Option<FitRest>,
    pub(crate) mean_edge_length: f64,
    /// The compiled plan of the block kernels (with the `fit` rest data for the `fit` rotation).
    pub(crate) plan: Option<Plan>,
    /// Boundary vertices that coincide in the rest (`stabilise::seams`).
    pub(crate) seams: Seams,
    /// The rest points the precompute ran on (after the layout prefilter): rest spokes of the spoke transfer and
    /// the rest patches of the rigid hold.
    pub(crate) points: Vec<DVec3>,
    /// The rest side of the rigid hold (`hold`), built by the first relaxation that holds rigid parts.
    pub(crate) hold_rest: std::sync::OnceLock<crate::hold::HoldRest>,
}

#[derive(Debug, Clone)]
pub(crate) struct FitRest {
    pub points: Vec<DVec3>,
    pub chart: Vec<DVec2>,
}

/// Per-vertex result of the rest precompute.
struct VertexRest {
    anchor: u16,
    offset: DVec3,
    offset2d: DVec2,
    flags: u8,
    frame: DQuat,
    half_disk: Option<Vec<f64>>,
}

impl Rest {
    /// Precompute the rest data of `rest_points` on `stencils` for `settings` (rotation mode, anchor rule, boundary
    /// weights), which the rest then owns: every relaxation against it uses them.
    pub fn new<P: Point>(stencils: &Stencils, rest_points: &[P], settings: &RestSettings) -> Result<Self> {
        let points = check_points("rest", rest_points, stencils.len())?;
        let points = crate::layout::prefiltered_layout(stencils, points, settings.layout_prefilter);
        Self::from_dvec3(stencils, points, settings)
    }

    fn from_dvec3(stencils: &Stencils, points: Vec<DVec3>, settings: &RestSettings) -> Result<Self> {
        let n = stencils.len();
        let mut weights = vec![0.0; stencils.spoke_count()];
        let mut fit_chart = match settings.rotation_mode {
            RotationMode::Fit => vec![DVec2::ZERO; stencils.spoke_count()],
            RotationMode::Frames => Vec::new(),
        };
        // Split the per-spoke arrays at vertex boundaries in blocks so rayon tasks own disjoint parts.
        let blocks = vertex_blocks(stencils, 4096);
        let mut weight_parts = split_by(&mut weights, &blocks, stencils);
        let mut chart_parts: Vec<Option<&mut [DVec2]>> = if fit_chart.is_empty() {
            blocks.iter().map(|_| None).collect()
        } else {
            split_by(&mut fit_chart, &blocks, stencils).into_iter().map(Some).collect()
        };
        // One exactly sized vector per block (no growth copies of the whole mesh's records).
        let per_block: Vec<Vec<VertexRest>> = blocks
            .par_iter()
            .zip(weight_parts.par_iter_mut())
            .zip(chart_parts.par_iter_mut())
            .map(|((&(lo, hi), w), chart)| {
                let mut star = Star::default();
                let base = stencils.ring_offset(lo);
                let mut out = Vec::with_capacity(hi - lo);
                for i in lo..hi {
                    let (a, b) = (stencils.ring_offset(i) - base, stencils.ring_offset(i + 1) - base);
                    let chart = chart.as_deref_mut().map(|c| &mut c[a..b]);
                    out.push(vertex_rest(stencils, &points, i, settings, &mut star, &mut w[a..b], chart));
                }
                out
            })
            .collect();
        drop(weight_parts);
        drop(chart_parts);
        let mean_edge_length = stencils.mean_edge_length(&points);
        let mut rest = Rest {
            rotation_mode: settings.rotation_mode,
            anchor_rule: settings.anchor,
            weights,
            anchor: Vec::with_capacity(n),
            offset: Vec::with_capacity(n),
            frames: Vec::with_capacity(n),
            offset2d: Vec::with_capacity(n),
            flags: Vec::with_capacity(n),
            boundary_rule: settings.boundary_weights,
            layout_prefilter: settings.layout_prefilter,
            half_disk_start: Vec::with_capacity(n),
            half_disk: Vec::new(),
            fit: None,
            mean_edge_length,
            plan: None,
            seams: Seams::find(stencils, &points, mean_edge_length),
            points: Vec::new(),
            hold_rest: std::sync::OnceLock::new(),
        };
        for v in per_block.into_iter().flatten() {
            rest.anchor.push(v.anchor);
            rest.offset.push(v.offset);
            rest.offset2d.push(v.offset2d);
            rest.flags.push(v.flags);
            match v.half_disk {
                Some(w) => {
                    rest.half_disk_start.push(rest.half_disk.len() as u32);
                    rest.half_disk.extend_from_slice(&w);
                }
                None => rest.half_disk_start.push(u32::MAX),
            }
            rest.frames.push(v.frame);
        }
        if settings.rotation_mode == RotationMode::Fit {
            rest.fit = Some(FitRest { points: points.clone(), chart: fit_chart });
        }
        rest.points = points;
        let arrays = RestArrays {
            weights: &rest.weights,
            anchor: &rest.anchor,
            frames: &rest.frames,
            offset: &rest.offset,
            flags: &rest.flags,
            half_disk_start: &rest.half_disk_start,
            points: &rest.points,
        };
        let plan = Plan::new(stencils, &arrays);
        rest.plan = Some(plan);
        Ok(rest)
    }

    /// Span-aware weights of vertex `i` in ring order (§4): the weights of its own chart, used for the smoothing
    /// share of the update (all of it at α = 0).
    pub fn weights<'a>(&'a self, stencils: &Stencils, i: usize) -> &'a [f64] {
        self.half_disk_weights(stencils, i).unwrap_or_else(|| self.transfer_weights(stencils, i))
    }

    /// Weights of the rest-layout transfer term `v − R v̂` of vertex `i`: equal to [`Rest::weights`] except on
    /// boundary stars with [`BoundaryWeights::Mirrored`] (and the curled ones with [`BoundaryWeights::Curled`]).
    pub fn transfer_weights<'a>(&'a self, stencils: &Stencils, i: usize) -> &'a [f64] {
        &self.weights[stencils.ring_offset(i)..stencils.ring_offset(i + 1)]
    }

    /// Literal half-disk weights of boundary vertex `i` when its transfer weights are mirrored (§13 fix), else
    /// `None` (the star has a single set of weights, [`Rest::weights`]). One weight per ring spoke.
    #[inline]
    pub fn half_disk_weights<'a>(&'a self, stencils: &Stencils, i: usize) -> Option<&'a [f64]> {
        let start = self.half_disk_start[i];
        (start != u32::MAX).then(|| {
            let start = start as usize;
            &self.half_disk[start..start + stencils.ring(i).len()]
        })
    }

    /// Anchor spoke of vertex `i` (position in its ring).
    pub fn anchor(&self, i: usize) -> usize {
        self.anchor[i] as usize
    }

    /// True when vertex `i`'s rest star has no chart (the vertex never moves).
    pub fn has_chart(&self, i: usize) -> bool {
        self.flags[i] & NO_CHART == 0
    }

    /// Vertices that never move: frozen stars and stars without a rest chart.
    pub fn frozen_vertices(&self, stencils: &Stencils) -> usize {
        (0..stencils.len()).filter(|&i| stencils.is_frozen(i) || !self.has_chart(i)).count()
    }

    /// The rest points the precompute ran on (after the layout prefilter).
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// Mean rest edge length (the unit of the stopping tolerance and of reports).
    pub fn mean_edge_length(&self) -> f64 {
        self.mean_edge_length
    }

    /// The groups of boundary vertices that coincide in this rest (unwelded seams), which
    /// `Settings::weld_seams` moves as one.
    pub fn seams(&self) -> &Seams {
        &self.seams
    }

    /// Rotation mode this rest was built for.
    pub fn rotation_mode(&self) -> RotationMode {
        self.rotation_mode
    }

    /// The settings this rest was built with.
    pub fn settings(&self) -> RestSettings {
        RestSettings {
            rotation_mode: self.rotation_mode,
            anchor: self.anchor_rule,
            boundary_weights: self.boundary_rule,
            layout_prefilter: self.layout_prefilter,
        }
    }

    /// Anchor rule this rest was built for.
    pub fn anchor_rule(&self) -> Anchor {
        self.anchor_rule
    }

    /// Vertices whose updates run on the block kernels (the plan's blocks). The others run the exact reference code.
    pub fn block_vertices(&self) -> usize {
        self.plan.as_ref().map_or(0, Plan::block_vertices)
    }

    /// Heap bytes held by the rest data.
    pub fn heap_bytes(&self) -> usize {
        let fit = self.fit.as_ref().map_or(0, |f| 24 * f.points.len() + 16 * f.chart.len());
        8 * self.weights.len()
            + 2 * self.anchor.len()
            + 24 * self.offset.len()
            + 32 * self.frames.len()
            + 16 * self.offset2d.len()
            + self.flags.len()
            + 4 * self.half_disk_start.len()
            + 8 * self.half_disk.len()
            + fit
            + 24 * self.points.len()
            + self.plan.as_ref().map_or(0, Plan::heap_bytes)
            + self.hold_rest.get().map_or(0, crate::hold::HoldRest::heap_bytes)
    }
}

/// Rest data of one vertex; writes its weights (and `fit` chart) into the given slices.
fn vertex_rest(
    stencils: &Stencils,
    points: &[DVec3],
    i: usize,
    settings: &RestSettings,
    star: &mut Star,
    w: &mut [f64],
    fit_chart: Option<&mut [DVec2]>,
) -> VertexRest {
    let frozen = VertexRest {
        anchor: 0,
        offset: DVec3::ZERO,
        offset2d: DVec2::ZERO,
        flags: NO_CHART,
        frame: DQuat::IDENTITY,
        half_disk: None,
    };
    if stencils.is_frozen(i) || !star.measure(stencils, points, i) {
        w.iter_mut().for_each(|x| *x = 0.0);
        return frozen;
    }
    let boundary = stencils.is_boundary(i);
    if !star.decal(boundary) {
        w.iter_mut().for_each(|x| *x = 0.0);
        return frozen;
    }
    span_weights(&star.chart, &star.degenerate, star.mean_length, w);
    let mirror = boundary
        && match settings.boundary_weights {
            BoundaryWeights::Mirrored => true,
            BoundaryWeights::Curled => is_curled(&star.spokes, w, star.mean_length),
            BoundaryWeights::HalfDisk => false,
        };
    let half_disk = mirror.then(|| mirrored_weights(&star.chart, &star.degenerate, star.mean_length, w)).flatten();
    let offset: DVec3 = star.spokes.iter().zip(w.iter()).map(|(e, w)| *e * *w).sum();
    let offset2d: DVec2 = star.chart.iter().zip(w.iter()).map(|(u, w)| *u * *w).sum();
    let offset2d_raw = offset2d;
    let normal = star_normal(wedge_normal(&star.spokes, &star.degenerate, boundary), star.mean_length, || {
        face_normal_sum(stencils, points, i)
    });
    let first = star.degenerate.iter().position(|d| !d).unwrap_or(0);
    let anchor = match (settings.anchor, normal) {
        (Anchor::Tangential, Some(n)) => {
            most_tangential(&star.spokes, &star.lengths, &star.degenerate, n).unwrap_or(first)
        }
        _ => first,
    };
    if let Some(c) = fit_chart {
        c.copy_from_slice(&star.chart);
    }
    let anchor = anchor.min(u16::MAX as usize) as u16;
    let mut flags = 0;
    let frame = normal.and_then(|n| crate::frame::frame(n, star.spokes[anchor as usize], star.mean_length));
    // The fit rotation needs only the normal; its rest frame may take any tangent.
    let frame = match (frame, normal, settings.rotation_mode) {
        (None, Some(n), RotationMode::Fit) => {
            let t = n.any_orthonormal_vector();
            Some(DMat3::from_cols(t, n.cross(t), n))
        }
        (f, _, _) => f,
    };
    let (offset, offset2d, frame) = match frame {
        Some(f) => (
            f.transpose() * offset,
            DVec2::from_angle(-star.angles[anchor as usize]).rotate(offset2d),
            DQuat::from_mat3(&f).normalize(),
        ),
        None => {
            flags |= NO_FRAME;
            (offset, offset2d, DQuat::IDENTITY)
        }
    };
    let offset2d = if settings.rotation_mode == RotationMode::Fit { offset2d_raw } else { offset2d };
    VertexRest { anchor, offset, offset2d, flags, frame, half_disk }
}

/// Sum of the Newell normals of the faces around vertex `i` (A11 fallback).
pub(crate) fn face_normal_sum(stencils: &Stencils, points: &[DVec3], i: usize) -> DVec3 {
    stencils
        .vertex_faces(i)
        .iter()
        .map(|&f| newell_normal(stencils.face(f as usize).iter().map(|&v| points[v as usize])))
        .sum()
}

/// Contiguous vertex ranges of about `size` vertices.
pub(crate) fn vertex_blocks(stencils: &Stencils, size: usize) -> Vec<(usize, usize)> {
    let n = stencils.len();
    (0..n.div_ceil(size)).map(|b| (b * size, ((b + 1) * size).min(n))).collect()
}

/// Split a per-spoke array into the spoke ranges of the given vertex blocks.
pub(crate) fn split_by<'a, T>(
    mut data: &'a mut [T],
    blocks: &[(usize, usize)],
    stencils: &Stencils,
) -> Vec<&'a mut [T]> {
    let mut parts = Vec::with_capacity(blocks.len());
    for &(lo, hi) in blocks {
        let (head, tail) = data.split_at_mut(stencils.ring_offset(hi) - stencils.ring_offset(lo));
        parts.push(head);
        data = tail;
    }
    parts
}
