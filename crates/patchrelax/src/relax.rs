//! The relaxation loop (docs/method.md §8): Jacobi iterations, double-buffered, parallel over vertices with rayon.
//!
//! Each iteration reads the current points and writes `y_i = x_i + m_i (x_new − x_i)`; frozen, masked-out and (with
//! `pin_boundary`) boundary vertices keep their position (§10.17, A21, A22). The vertices of the rest's compiled
//! plan run the block kernels (`kernel`); the plan's exact vertices, and the lanes a kernel hands back, run the
//! reference per-vertex code. The spoke transfer runs three passes per iteration (each star's best-fit rotation and
//! Laplacian, the rotations smoothed, the spoke update). Configurations without block kernels (the literal Lift
//! surface mode) run the reference loop (`reference`) throughout. What every run does around its loop (validation,
//! the hold, the mask, the result's check) is in `dispatch`, shared with the reference loop.

// Casts to and from `Real`, the block kernels' precision alias, are kept so it can change in one place.
#![allow(clippy::unnecessary_cast)]

use crate::accelerate::Advance;
use crate::dispatch::Loop;
use crate::displacement::Pass;
use crate::error::Result;
use crate::kernel::{
    Outputs, Params, Scatter, State, StateOut, Tally, direct_blocks, fit_direct_blocks, fit_state_blocks, flat,
    smooth_blocks, smoothed_blocks, spoke_blocks, state_blocks,
};
use crate::plan::{LANES, Plan, Real};
use crate::points::Point;
use crate::reference::{Reference, jacobi_step};
use crate::rest::Rest;
use crate::settings::{RotationMode, Settings, SurfaceMode, Transfer};
use crate::stabilise::divergence::Guard;
use crate::stabilise::smoothing::NO_ROTATION;
use crate::stabilise::spokes::spoke_update_with;
use crate::stabilise::tangent::{NORMAL_TRANSFER_EXPONENT, input_normals, tangent_update};
use crate::star::Star;
use crate::stats::Stats;
use crate::stencil::Stencils;
use crate::update::{local_state, update};
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;
use std::ops::Range;

/// Vertices per rayon task of the block passes.
const TASK_VERTICES: usize = 512;

/// Relax `points` in place against `rest` (§8). Points may be `[f32; 3]`, `[f64; 3]`, `Vec3` or `DVec3`; positions
/// are f64 throughout. Fails on invalid settings, a wrong point count or non-finite points.
pub fn relax<P: Point>(stencils: &Stencils, rest: &Rest, points: &mut [P], settings: &Settings) -> Result<Stats> {
    crate::dispatch::relax_with::<Kernels, P>(stencils, rest, points, settings)
}

/// True when `settings` run on the block kernels (3D or tangent surface mode, either rotation, either transfer;
/// the literal Lift surface mode runs the reference code).
pub fn has_block_kernels(settings: &Settings) -> bool {
    let lift = settings.surface_blend > 0.0 && settings.surface_mode == SurfaceMode::Lift;
    !lift
}

/// The loop on the block kernels, where they can run; the reference loop elsewhere.
pub(crate) struct Kernels;

impl Loop for Kernels {
    fn iterate(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
        match rest.plan.as_ref() {
            // The kernels index points by the plan's vertex ids without bounds checks: only with the topology the
            // plan was compiled for; and only on CPUs with fused multiply-add (elsewhere they would call a software
            // fma).
            Some(plan)
                if has_block_kernels(s)
                    && crate::kernel::has_fma()
                    && plan.point_count == x.len()
                    && plan.point_count == stencils.len() =>
            {
                relax_planned(stencils, rest, plan, x, s)
            }
            _ => Reference::iterate(stencils, rest, x, s),
        }
    }
}

/// A rayon task: a range of blocks of one valence, or of the plan's exact vertices.
#[derive(Clone)]
enum Task {
    V3(Range<usize>),
    V4(Range<usize>),
    V5(Range<usize>),
    V6(Range<usize>),
    V7(Range<usize>),
    V8(Range<usize>),
    Exact(Range<usize>),
}

fn tasks(plan: &Plan) -> Vec<Task> {
    let per_task = TASK_VERTICES / LANES;
    let mut tasks = Vec::new();
    let mut split = |len: usize, size: usize, make: fn(Range<usize>) -> Task| {
        for lo in (0..len).step_by(size) {
            tasks.push(make(lo..(lo + size).min(len)));
        }
    };
    split(plan.v4.len(), per_task, Task::V4);
    split(plan.v3.len(), per_task, Task::V3);
    split(plan.v5.len(), per_task, Task::V5);
    split(plan.v6.len(), per_task, Task::V6);
    split(plan.v7.len(), per_task, Task::V7);
    split(plan.v8.len(), per_task, Task::V8);
    split(plan.exact.len(), TASK_VERTICES, Task::Exact);
    tasks
}

/// Run `$body` on the blocks of `task` with `$blocks` bound to the block slice and `$fits` to the aligned rest
/// spokes, or return the exact vertices the task covers.
macro_rules! on_blocks {
    ($plan:expr, $task:expr, |$blocks:ident, $fits:ident| $body:expr) => {{
        macro_rules! run {
            ($v:ident, $r:expr) => {{
                let $blocks = &$plan.$v[$r.clone()];
                let $fits = &$plan.fit.$v[$r.clone()];
                $body;
                &[][..]
            }};
        }
        match $task {
            Task::V3(r) => run!(v3, r),
            Task::V4(r) => run!(v4, r),
            Task::V5(r) => run!(v5, r),
            Task::V6(r) => run!(v6, r),
            Task::V7(r) => run!(v7, r),
            Task::V8(r) => run!(v8, r),
            Task::Exact(r) => &$plan.exact[r.clone()],
        }
    }};
}

/// The loop with the compiled plan: block kernels for the plan's blocks, the reference per-vertex code for the rest.
fn relax_planned(stencils: &Stencils, rest: &Rest, plan: &Plan, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
    let n = stencils.len();
    let mut y = x.clone();
    let unit = rest.mean_edge_length().max(f64::MIN_POSITIVE);
    let mut stats = Stats::start(rest.frozen_vertices(stencils));
    let mask = s.mask.as_deref();
    let input_normals = if s.surface_blend > 0.0 { input_normals(stencils, rest, x, s) } else { Vec::new() };
    // The spoke transfer (`stabilise::spokes`) always runs the first pass (its rotations are the spokes' ends'),
    // with rotation smoothing a smoothing pass after it, then the spoke update.
    let spokes = s.transfer == Transfer::Spokes && s.alpha != 0.0;
    let smoothed = (s.rotation_smoothing || spokes) && s.alpha != 0.0;
    let smooth_spokes = spokes && s.rotation_smoothing;
    let fit = rest.rotation_mode == RotationMode::Fit;
    let len = if smoothed { n } else { 0 };
    let mut rotations = vec![[0.0 as Real; 4]; len];
    let mut laplacians = vec![[0.0 as Real; 3]; len];
    let mut smoothed_rotations = vec![[0.0 as Real; 4]; if smooth_spokes { n } else { 0 }];
    let tasks = tasks(plan);
    let keep = 1.0 - s.surface_blend.powi(NORMAL_TRANSFER_EXPONENT);
    let mut guard = Guard::default();
    let welding = rest.seams.welds(s);
    let mut advance = Advance::new(stencils, x, s);
    for _ in 0..s.iterations {
        let current: &[DVec3] = x;
        if smoothed {
            let out = StateOut { rotation: Scatter::new(&mut rotations), laplacian: Scatter::new(&mut laplacians) };
            tasks.par_iter().for_each_init(Star::default, |star, task| {
                let mut fallback = Vec::new();
                // The spoke transfer's star rotation is the `fit` rotation's best fit, whatever the rotation mode.
                let exact = on_blocks!(plan, task, |blocks, fits| if fit || spokes {
                    fit_state_blocks(blocks, fits, flat(current), &out, &mut fallback)
                } else {
                    state_blocks(blocks, flat(current), &out, &mut fallback)
                });
                for &i in exact.iter().chain(&fallback) {
                    let i = i as usize;
                    let (q, v) = local_state(stencils, rest, current, i, s, star).unwrap_or((NO_ROTATION, DVec3::ZERO));
                    // SAFETY: vertex `i` is in this task only (an exact vertex of this task or a lane it handed back).
                    unsafe {
                        out.rotation.write(i, [q.x as Real, q.y as Real, q.z as Real, q.w as Real]);
                        out.laplacian.write(i, [v.x as Real, v.y as Real, v.z as Real]);
                    }
                }
            });
        }
        if smooth_spokes {
            let own: &[[Real; 4]] = &rotations;
            let out = Scatter::new(&mut smoothed_rotations);
            tasks.par_iter().for_each(|task| {
                let exact = on_blocks!(plan, task, |blocks, _fits| smooth_blocks(blocks, own, &out));
                for &i in exact {
                    let i = i as usize;
                    let q = smoothed_state_rotation(stencils, rest, own, i);
                    // SAFETY: vertex `i` is an exact vertex of this task only.
                    unsafe { out.write(i, q) };
                }
            });
        }
        let params = Params {
            x: flat(current),
            input_normals: &input_normals,
            mask,
            alpha: s.alpha as Real,
            step: s.step as Real,
            beta: s.surface_blend as Real,
            keep: keep as Real,
        };
        let state = State { rotation: &rotations, laplacian: &laplacians };
        let carried: &[[Real; 4]] = if smooth_spokes { &smoothed_rotations } else { &rotations };
        let pass = Pass { x: current, input_normals: &input_normals, rotations: &[] };
        let out = Outputs { y: Scatter::new(&mut y) };
        let (max_step2, skipped) = tasks
            .par_iter()
            .map_init(Star::default, |star, task| {
                let mut tally = Tally::default();
                let exact = on_blocks!(plan, task, |blocks, fits| match (spokes, smoothed, fit) {
                    (true, _, _) => spoke_blocks(blocks, fits, &params, carried, &laplacians, &out, &mut tally),
                    (false, true, _) => smoothed_blocks(blocks, &params, &state, &out, &mut tally),
                    (false, false, true) => fit_direct_blocks(blocks, fits, &params, &out, &mut tally),
                    (false, false, false) => direct_blocks(blocks, &params, &out, &mut tally),
                });
                let mut skipped = 0u64;
                for &i in exact.iter().chain(&tally.fallback) {
                    let i = i as usize;
                    let step = jacobi_step(stencils, s, current, i, || {
                        if spokes {
                            let base = laplacians[i];
                            let base = DVec3::new(base[0] as f64, base[1] as f64, base[2] as f64);
                            spoke_update_with(stencils, rest, &pass, |j| quat(carried[j]), base, i, s)
                        } else if smoothed {
                            update_from_block_state(stencils, rest, &pass, &state, i, s)
                        } else {
                            update(stencils, rest, &pass, i, s, star)
                        }
                    });
                    if !(welding && rest.seams.is_member(i)) {
                        tally.longest[0] = tally.longest[0].max(step.length2);
                    }
                    skipped += u64::from(step.skipped);
                    // SAFETY: vertex `i` is in this task only.
                    unsafe { out.y.write(i, step.y) };
                }
                (tally.max_step2(), skipped)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0.max(b.0), a.1 + b.1));
        let max_step2 = rest.seams.weld_step(s.mask.as_deref(), welding, x, &mut y, max_step2);
        let max_step2 = advance.finish_iteration(stencils, x, &mut y, max_step2);
        if stats.end_iteration(&mut guard, advance.current(x), max_step2.sqrt(), unit, skipped, s) {
            break;
        }
    }
    advance.finish(x);
    stats
}

/// A quaternion of the block state as a `DQuat`.
#[inline]
fn quat(q: [Real; 4]) -> DQuat {
    DQuat::from_xyzw(q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64)
}

/// The spoke transfer's smoothed rotation of exact vertex `i` from the first pass's own rotations: the reference
/// `smoothed_rotation` ([`NO_ROTATION`] where the vertex has none).
fn smoothed_state_rotation(stencils: &Stencils, rest: &Rest, own: &[[Real; 4]], i: usize) -> [Real; 4] {
    let o = quat(own[i]);
    if o.length_squared() == 0.0 {
        return [0.0; 4];
    }
    let mut sum = NO_ROTATION;
    for (&j, &wj) in stencils.ring(i).iter().zip(rest.transfer_weights(stencils, i)) {
        let q = quat(own[j as usize]);
        sum += if q.dot(o) < 0.0 { -q } else { q } * wj;
    }
    let len = sum.length();
    let r = if len > 1e-6 { sum * (1.0 / len) } else { o };
    [r.x as Real, r.y as Real, r.z as Real, r.w as Real]
}

/// Second pass of a smoothed iteration for one vertex of the exact path, from the first pass's state: the
/// reference `update_from_state` (smoothed rotation, then the 3D / tangent surface update) in f64.
fn update_from_block_state(
    stencils: &Stencils,
    rest: &Rest,
    pass: &Pass,
    state: &State,
    i: usize,
    s: &Settings,
) -> Option<DVec3> {
    let own = quat(state.rotation[i]);
    if own.length_squared() == 0.0 {
        return None;
    }
    let mut sum = NO_ROTATION;
    for (&j, &wj) in stencils.ring(i).iter().zip(rest.transfer_weights(stencils, i)) {
        let q = quat(state.rotation[j as usize]);
        sum += if q.dot(own) < 0.0 { -q } else { q } * wj;
    }
    let len = sum.length();
    let smoothed = if len > 1e-6 { sum * (1.0 / len) } else { own };
    let frame = DMat3::from_quat(smoothed * rest.frames[i]);
    let v = state.laplacian[i];
    let base = DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    Some(tangent_update(rest, pass, i, s, base, Some(frame)))
}
