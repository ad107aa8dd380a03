//! Faster convergence of the Jacobi loop (beyond the talk; §8 is a fixed-point iteration
//! `x_{k+1} = G(x_k)`): Nesterov momentum with adaptive restart, and the step that ends each iteration of the loop
//! (the fold guard of [`crate::fold`], then the momentum).
//!
//! With momentum the loop evaluates `G` at an extrapolated point: `y_{k+1} = G(z_k)`,
//! `z_{k+1} = y_{k+1} + β_k (y_{k+1} − y_k)` with `β_k = min(k / (k + 3), β_max)` (`k` counts iterations since the last
//! restart). The momentum restarts (`k = 0`, no extrapolation this iteration) when the new step points against it,
//! `Σ_i (y_{k+1} − z_k)·(y_{k+1} − y_k) < 0` (O'Donoghue & Candès 2015's gradient restart), so an overshoot is undone
//! at once, and when the longest single-vertex step grew since the last iteration (a residual restart: on the §13
//! table's β = 0.8 rows the gradient restart alone let the pawn drift to 6 mean edges; with it the worst row ends
//! at its starting RMS error). The loop returns the last `y`, never an extrapolated point. Each step is per vertex (Jacobi-parallel);
//! masked-out and pinned vertices keep `y_{k+1} = y_k` and are never extrapolated.

use crate::fold::FoldGuard;
use crate::settings::{Acceleration, Settings};
use crate::stencil::Stencils;
use glam::DVec3;
use rayon::prelude::*;

/// Largest momentum coefficient `β_max` (the schedule `k / (k + 3)` reaches it after 27 iterations without restart).
pub const MAX_MOMENTUM: f64 = 0.9;

/// Points per rayon task.
const CHUNK: usize = 4096;

/// What ends each iteration of the loop: the fold guard and the momentum, as the settings ask.
pub(crate) struct Advance {
    guard: Option<FoldGuard>,
    /// `y_k`, the previous output of `G` (momentum only).
    previous: Option<Vec<DVec3>>,
    /// Iterations since the last restart.
    since_restart: u32,
    /// Restarts so far.
    pub restarts: u32,
    /// Longest single-vertex step squared of the previous iteration.
    last2: f64,
    /// `Settings::attachment` as applied: weights (times the mask, 0 on pinned boundaries) and targets.
    hold: Option<(Vec<f64>, Vec<DVec3>)>,
}

impl Advance {
    /// The iteration end for a loop starting at `input` with settings `s`.
    pub fn new(stencils: &Stencils, input: &[DVec3], s: &Settings) -> Advance {
        Advance {
            guard: s.max_face_turn.map(|degrees| FoldGuard::new(stencils, input, degrees)),
            previous: Acceleration::momentum(s).then(|| input.to_vec()),
            since_restart: 0,
            restarts: 0,
            last2: f64::INFINITY,
            hold: s.attachment.as_ref().map(|a| {
                let weights = (0..a.weights.len())
                    .map(|i| {
                        let m = s.mask.as_deref().map_or(1.0, |m| m[i]);
                        if s.pin_boundary && stencils.is_boundary(i) { 0.0 } else { a.weights[i] * m }
                    })
                    .collect();
                (weights, a.targets.iter().map(|t| DVec3::from_array(*t)).collect())
            }),
        }
    }

    /// End an iteration: `x` holds the points `G` was evaluated at, `y` its output, `longest2` its longest step
    /// squared. Afterwards `x` holds the next iteration's points; returns the longest step squared of the iteration
    /// (after the fold guard).
    pub fn finish_iteration(
        &mut self,
        stencils: &Stencils,
        x: &mut Vec<DVec3>,
        y: &mut Vec<DVec3>,
        longest2: f64,
    ) -> f64 {
        let longest2 = match &self.hold {
            Some((weights, targets)) => attach(x, y, weights, targets),
            None => longest2,
        };
        let longest2 = match self.guard.as_mut() {
            Some(guard) => guard.limit(stencils, x, y).unwrap_or(longest2),
            None => longest2,
        };
        let Some(previous) = self.previous.as_mut() else {
            std::mem::swap(x, y);
            return longest2;
        };
        // Restart test: the step y − z against the momentum y − y_prev.
        // Per-chunk sums added in order, so the restart (and the result) does not depend on the thread count.
        let partial: Vec<f64> = y
            .par_chunks(CHUNK)
            .zip(x.par_chunks(CHUNK))
            .zip(previous.par_chunks(CHUNK))
            .map(|((y, z), p)| y.iter().zip(z).zip(p).map(|((y, z), p)| (*y - *z).dot(*y - *p)).sum::<f64>())
            .collect();
        let agreement: f64 = partial.iter().sum();
        let grew = longest2 > self.last2;
        self.last2 = longest2;
        let beta = if agreement < 0.0 || grew {
            self.since_restart = 0;
            self.restarts += 1;
            0.0
        } else {
            self.since_restart += 1;
            (self.since_restart as f64 / (self.since_restart as f64 + 3.0)).min(MAX_MOMENTUM)
        };
        // z = y + β (y − y_prev); y_prev = y.
        x.par_chunks_mut(CHUNK).zip(y.par_chunks(CHUNK)).zip(previous.par_chunks_mut(CHUNK)).for_each(|((z, y), p)| {
            for ((z, y), p) in z.iter_mut().zip(y).zip(p.iter_mut()) {
                *z = *y + beta * (*y - *p);
                *p = *y;
            }
        });
        // The extrapolation must not fold a face either (the next iteration's guard starts from fold-free points).
        if beta > 0.0
            && let Some(guard) = self.guard.as_mut()
        {
            guard.limit(stencils, previous, x);
        }
        longest2
    }

    /// Close the loop: `x` becomes the last output of `G` (not an extrapolated point).
    /// The real iterate after [`Advance::finish_iteration`]: `x`, or with momentum the last `y` (`x` is then the
    /// extrapolated point the next iteration evaluates).
    pub fn current<'a>(&'a mut self, x: &'a mut [DVec3]) -> &'a mut [DVec3] {
        match self.previous.as_mut() {
            Some(previous) => previous,
            None => x,
        }
    }

    pub fn finish(self, x: &mut Vec<DVec3>) {
        if let Some(previous) = self.previous {
            *x = previous;
        }
    }
}

/// The attachment step `y_i ← y_i + a_i (t_i − y_i)` (`Settings::attachment`); returns the iteration's longest step
/// squared measured afterwards (from `x`), so a vertex the attachment holds back does not count as moving.
fn attach(x: &[DVec3], y: &mut [DVec3], weights: &[f64], targets: &[DVec3]) -> f64 {
    let partial: Vec<f64> = y
        .par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .zip(weights.par_chunks(CHUNK).zip(targets.par_chunks(CHUNK)))
        .map(|((y, x), (a, t))| {
            let mut longest2: f64 = 0.0;
            for ((y, x), (a, t)) in y.iter_mut().zip(x).zip(a.iter().zip(t)) {
                if *a > 0.0 {
                    *y += *a * (*t - *y);
                }
                longest2 = longest2.max((*y - *x).length_squared());
            }
            longest2
        })
        .collect();
    partial.into_iter().fold(0.0, f64::max)
}
