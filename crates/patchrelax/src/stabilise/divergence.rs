//! §13 backstop for the rows whose iteration map is linearly unstable (issue row "pawn, free boundary, β 0.7–0.9,
//! K = 1000"): the divergence guard. With a surface blend between the extremes the tangent mode damps each
//! vertex's motion along its input normal by `1 − β`; the Jacobi map `x ← x + τ M d(x)` keeps the fixed point of
//! the 3D mode, but `d` is not a symmetric operator (per-star weights, mirrored boundaries, pose rotations), and the
//! damping `M = I − β n nᵀ` can push one of its soft modes out of the unit circle: on the pawn's open base an axial
//! stretch grows by ≈ 0.5 % per iteration, from 1e-4 noise exactly as from 0.05. The guard watches the longest step
//! of every iteration; once it has stayed [`GROWTH`] times above its minimum for [`PERSISTENCE`] iterations the
//! loop stops and returns the last
//! snapshot, taken whenever the longest step halved (so at most twice the minimum step, and a handful of copies
//! per run). A converging run never triggers it.

use glam::DVec3;

/// Growth of the longest step over its running minimum that counts as divergence.
pub const GROWTH: f64 = 8.0;

/// Consecutive iterations the longest step must stay above [`GROWTH`] times its minimum before the guard stops the
/// run. A diverging mode grows steadily; a converging run whose longest step jitters (one star of a collapsed
/// candy-wrapper twist flipping between two rotations) spikes for an iteration or two: on the noisy skinned limb a
/// single spike stopped a run that was still converging (joint edge error 0.151 returned at K = 360 where K = 340
/// had reached 0.133).
pub const PERSISTENCE: u32 = 10;

/// Longest steps (in mean rest edge lengths) below this are rounding noise and never count as growth.
pub const FLOOR: f64 = 1e-9;

/// The guard's state during one relaxation.
#[derive(Debug, Default)]
pub struct Guard {
    /// Smallest longest step seen so far.
    minimum: f64,
    /// The longest step of the iteration that produced the snapshot.
    snapshot_step: f64,
    /// Points after `snapshot_iteration` iterations.
    snapshot: Vec<DVec3>,
    snapshot_iteration: u32,
    /// Consecutive iterations above the growth bound.
    above: u32,
}

/// What the loop does after an iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    Continue,
    /// The run diverges: the points were reset to the snapshot after `iteration` iterations with longest step
    /// `step`.
    Restored {
        iteration: u32,
        step: f64,
    },
}

impl Guard {
    /// Observe iteration `iteration` (1-based), whose longest step was `step` mean edges and which produced `x`.
    pub fn observe(&mut self, iteration: u32, step: f64, x: &mut [DVec3]) -> Verdict {
        if iteration == 1 || step < self.minimum {
            self.minimum = step;
        }
        if iteration == 1 || step <= 0.5 * self.snapshot_step {
            self.snapshot.clear();
            self.snapshot.extend_from_slice(x);
            self.snapshot_step = step;
            self.snapshot_iteration = iteration;
            return Verdict::Continue;
        }
        if step > GROWTH * self.minimum && step > FLOOR {
            self.above += 1;
            if self.above >= PERSISTENCE {
                x.copy_from_slice(&self.snapshot);
                return Verdict::Restored { iteration: self.snapshot_iteration, step: self.snapshot_step };
            }
        } else {
            self.above = 0;
        }
        Verdict::Continue
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(steps: &[f64]) -> (Vec<Verdict>, Vec<DVec3>) {
        let mut guard = Guard::default();
        let mut x = vec![DVec3::ZERO];
        let mut verdicts = Vec::new();
        for (k, &s) in steps.iter().enumerate() {
            x[0] = DVec3::splat(k as f64 + 1.0);
            let v = guard.observe(k as u32 + 1, s, &mut x);
            verdicts.push(v);
            if v != Verdict::Continue {
                break;
            }
        }
        (verdicts, x)
    }

    #[test]
    fn a_converging_run_never_triggers() {
        let steps: Vec<f64> = (0..400).map(|k| 0.9f64.powi(k) * (1.0 + 0.3 * (k as f64).sin())).collect();
        let (verdicts, _) = run(&steps);
        assert!(verdicts.iter().all(|v| *v == Verdict::Continue));
    }

    #[test]
    fn rounding_noise_at_convergence_is_not_growth() {
        let mut steps: Vec<f64> = (0..60).map(|k| 0.5f64.powi(k)).collect();
        steps.extend([1e-18, 1e-16, 1e-17, 1e-15]);
        assert!(run(&steps).0.iter().all(|v| *v == Verdict::Continue));
    }

    #[test]
    fn growth_restores_the_last_halving_snapshot() {
        // Halves to 0.125 at iteration 4 (snapshot), dips to 0.1, then grows by 1.5 per iteration.
        let mut steps = vec![1.0, 0.5, 0.3, 0.125, 0.1];
        steps.extend((1..20).map(|k| 0.1 * 1.5f64.powi(k)));
        let (verdicts, x) = run(&steps);
        assert_eq!(*verdicts.last().unwrap(), Verdict::Restored { iteration: 4, step: 0.125 });
        assert_eq!(x[0], DVec3::splat(4.0));
        // 0.1 · 1.5^k > 0.8 first at k = 6 (iteration 11), and stays above for PERSISTENCE iterations: iteration 20.
        assert_eq!(verdicts.len(), 10 + PERSISTENCE as usize);
    }

    #[test]
    fn a_spike_of_a_converging_run_is_not_divergence() {
        let mut steps: Vec<f64> = (0..100).map(|k| 0.95f64.powi(k)).collect();
        steps.extend([0.5, 0.6, 0.01, 0.009]);
        steps.extend((0..50).map(|k| 0.008 * 0.95f64.powi(k)));
        assert!(run(&steps).0.iter().all(|v| *v == Verdict::Continue));
    }
}
