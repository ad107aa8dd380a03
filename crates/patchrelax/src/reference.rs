//! The reference implementation of the relaxation loop (docs/method.md §8): the scalar f64 code the fast block
//! kernels are tested against. Jacobi iterations, double-buffered, parallel over vertices with rayon; each vertex
//! measures its star every iteration and runs the per-vertex functions of `displacement` (§5–§7, §13).
//!
//! Each iteration reads the current points and writes `y_i = x_i + m_i (x_new − x_i)`; frozen, masked-out and (with
//! `pin_boundary`) boundary vertices keep their position (§10.17, A21, A22).

use crate::accelerate::Advance;
use crate::dispatch::Loop;
use crate::displacement::Pass;
use crate::error::Result;
use crate::points::Point;
use crate::rest::Rest;
use crate::settings::{Settings, SurfaceMode, Transfer};
use crate::stabilise::divergence::Guard;
use crate::stabilise::smoothing::{NO_ROTATION, smooth_rotations, update_from_state};
use crate::stabilise::spokes::spoke_update;
use crate::stabilise::tangent::input_normals;
use crate::star::Star;
use crate::stats::Stats;
use crate::stencil::Stencils;
use crate::update::{local_state, update};
use glam::DVec3;
use rayon::prelude::*;

/// Vertices per rayon task.
const CHUNK: usize = 1024;

/// [`crate::relax()`] computed by the reference code only (every vertex through the scalar f64 per-vertex path), for
/// agreement tests and benchmarks.
pub fn relax<P: Point>(stencils: &Stencils, rest: &Rest, points: &mut [P], settings: &Settings) -> Result<Stats> {
    crate::dispatch::relax_with::<Reference, P>(stencils, rest, points, settings)
}

/// The reference loop: every vertex through the scalar f64 per-vertex path.
pub(crate) struct Reference;

impl Loop for Reference {
    fn iterate(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
        iterate(stencils, rest, x, s)
    }
}

/// `s.iterations` Jacobi iterations of the reference code on `x`.
fn iterate(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
    let mut y = x.clone();
    let unit = rest.mean_edge_length().max(f64::MIN_POSITIVE);
    let mut stats = Stats::start(rest.frozen_vertices(stencils));
    let input_normals = match (s.surface_blend > 0.0, s.surface_mode) {
        (true, SurfaceMode::Tangent) => input_normals(stencils, rest, x, s),
        _ => Vec::new(),
    };
    // Rotation smoothing runs a first pass (each vertex's own rotation and Laplacian); the second pass then needs
    // no star measurement, unless the literal lift needs the pose charts.
    let lift = s.surface_blend > 0.0 && s.surface_mode == SurfaceMode::Lift;
    let spokes = s.transfer == Transfer::Spokes && !lift;
    let smoothed = (s.rotation_smoothing || spokes) && s.alpha != 0.0;
    let from_state = smoothed && !lift;
    let len = if smoothed { stencils.len() } else { 0 };
    let mut rotations = vec![NO_ROTATION; len];
    let mut smoothed_rotations = if spokes && s.rotation_smoothing { vec![NO_ROTATION; len] } else { Vec::new() };
    // Per vertex, written by the first pass: its Laplacian (valid where its rotation is not NO_ROTATION).
    let mut bases = vec![DVec3::ZERO; len];
    let mut guard = Guard::default();
    let welding = rest.seams.welds(s);
    let mut advance = Advance::new(stencils, x, s);
    for _ in 0..s.iterations {
        let current: &[DVec3] = x;
        if smoothed {
            rotations.par_chunks_mut(CHUNK).zip(bases.par_chunks_mut(CHUNK)).enumerate().for_each_init(
                Star::default,
                |star, (c, (qs, bs))| {
                    for (k, (q, b)) in qs.iter_mut().zip(bs.iter_mut()).enumerate() {
                        (*q, *b) = local_state(stencils, rest, current, c * CHUNK + k, s, star)
                            .unwrap_or((NO_ROTATION, DVec3::ZERO));
                    }
                },
            );
        }
        // The spoke transfer with rotation smoothing carries each spoke by its ends' smoothed rotations.
        if spokes && s.rotation_smoothing && smoothed {
            smooth_rotations(stencils, rest, &rotations, &mut smoothed_rotations);
        }
        let rotations_used = if spokes && s.rotation_smoothing && smoothed { &smoothed_rotations } else { &rotations };
        let pass = Pass { x: current, input_normals: &input_normals, rotations: rotations_used };
        let (max_step, skipped) = y
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map_init(Star::default, |star, (c, out)| {
                let mut max_step: f64 = 0.0;
                let mut skipped = 0u64;
                for (k, yi) in out.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let step = jacobi_step(stencils, s, current, i, || {
                        if from_state && spokes {
                            spoke_update(stencils, rest, &pass, &bases, i, s)
                        } else if from_state {
                            update_from_state(stencils, rest, &pass, &bases, i, s)
                        } else {
                            update(stencils, rest, &pass, i, s, star)
                        }
                    });
                    *yi = step.y;
                    if !(welding && rest.seams.is_member(i)) {
                        max_step = max_step.max(step.length2.sqrt());
                    }
                    skipped += u64::from(step.skipped);
                }
                (max_step, skipped)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0.max(b.0), a.1 + b.1));
        let max_step2 = rest.seams.weld_step(s.mask.as_deref(), welding, x, &mut y, max_step * max_step);
        let max_step = advance.finish_iteration(stencils, x, &mut y, max_step2).sqrt();
        if stats.end_iteration(&mut guard, advance.current(x), max_step, unit, skipped, s) {
            break;
        }
    }
    advance.finish(x);
    stats
}

/// One vertex's Jacobi step (§8, A22): a masked-out (`m_i = 0`) or pinned boundary vertex stays; otherwise
/// `y_i = x_i + m_i (x_new − x_i)` with `x_new` from `target`, or the vertex stays and counts as skipped when it has
/// no target this iteration (A29).
pub(crate) struct JacobiStep {
    pub y: DVec3,
    /// `‖y_i − x_i‖²`.
    pub length2: f64,
    pub skipped: bool,
}

#[inline]
pub(crate) fn jacobi_step(
    stencils: &Stencils,
    s: &Settings,
    x: &[DVec3],
    i: usize,
    target: impl FnOnce() -> Option<DVec3>,
) -> JacobiStep {
    let xi = x[i];
    let stay = |skipped| JacobiStep { y: xi, length2: 0.0, skipped };
    let m = s.mask.as_deref().map_or(1.0, |m| m[i]);
    if m == 0.0 || (s.pin_boundary && stencils.is_boundary(i)) {
        return stay(false);
    }
    match target() {
        Some(target) => {
            let step = m * (target - xi);
            JacobiStep { y: xi + step, length2: step.length_squared(), skipped: false }
        }
        None => stay(true),
    }
}
