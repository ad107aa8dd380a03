//! What one relaxation did (§8's loop, either implementation): iterations run, the last step, convergence under
//! the tolerance, the divergence guard's verdict. A leaf of the loops (`relax`, `reference`, `shape`,
//! `stabilise::tangent`), so none of them imports another for it.

use crate::settings::Settings;
use crate::stabilise::divergence::{Guard, Verdict};
use glam::DVec3;

/// What one relaxation did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Stats {
    /// Iterations run (fewer than requested when the tolerance stopped the loop).
    pub iterations: u32,
    /// Longest single-vertex step of the last iteration, in mean rest edge lengths.
    pub last_step: f64,
    /// True when the stopping tolerance was reached.
    pub converged: bool,
    /// Vertices that never move (frozen stars or no rest chart).
    pub frozen_vertices: usize,
    /// Vertex-iterations skipped because the pose star had no frame (A29).
    pub skipped_updates: u64,
    /// True when the divergence guard stopped the run (`Settings::divergence_guard`): the points are those after
    /// `iterations` iterations, the last snapshot before the longest step started to grow.
    pub diverged: bool,
}

impl Stats {
    /// Stats of a loop that has not run yet, on a rest with `frozen_vertices` vertices that never move
    /// ([`crate::Rest::frozen_vertices`]).
    pub(crate) fn start(frozen_vertices: usize) -> Stats {
        Stats { frozen_vertices, ..Stats::default() }
    }

    /// Record one iteration (its longest step, in the rest's mean edge lengths `unit`, and its skipped vertices);
    /// true when the stopping tolerance is reached. Frozen vertices are not counted as skipped (they never move by
    /// definition).
    pub(crate) fn record(&mut self, longest_step: f64, unit: f64, skipped: u64, tolerance: Option<f64>) -> bool {
        self.record_net(longest_step, unit, skipped.saturating_sub(self.frozen_vertices as u64), tolerance)
    }

    /// [`Stats::record`] with a skipped count that already leaves the frozen vertices out (a compound iteration
    /// made of sub-runs, `shape`).
    pub(crate) fn record_net(&mut self, longest_step: f64, unit: f64, skipped: u64, tolerance: Option<f64>) -> bool {
        self.iterations += 1;
        self.last_step = longest_step / unit;
        self.skipped_updates += skipped;
        self.converged = tolerance.is_some_and(|t| self.last_step <= t);
        self.converged
    }

    /// These stats followed by `later`'s (a run continued by another): counts summed, the last step and the
    /// stopping state from `later`.
    pub(crate) fn then(self, later: Stats) -> Stats {
        Stats {
            iterations: self.iterations + later.iterations,
            last_step: later.last_step,
            converged: later.converged,
            frozen_vertices: self.frozen_vertices,
            skipped_updates: self.skipped_updates + later.skipped_updates,
            diverged: self.diverged || later.diverged,
        }
    }

    /// The end of one iteration of either loop, on its result `x` (the real iterate, also with acceleration):
    /// record it and let the divergence guard restore its snapshot into `x`. True when the loop stops.
    pub(crate) fn end_iteration(
        &mut self,
        guard: &mut Guard,
        x: &mut [DVec3],
        longest_step: f64,
        unit: f64,
        skipped: u64,
        s: &Settings,
    ) -> bool {
        let stop = self.record(longest_step, unit, skipped, s.tolerance);
        if s.divergence_guard
            && let Verdict::Restored { iteration, step } = guard.observe(self.iterations, self.last_step, x)
        {
            (self.iterations, self.last_step, self.converged, self.diverged) = (iteration, step, false, true);
            return true;
        }
        stop
    }
}
