//! A vertex star measured on one point set: spokes `e_k = x_{j_k} − x_i`, their lengths and degeneracy (§1, A26).
//!
//! Scratch storage reused across vertices (one per worker thread), so the per-iteration loop does not allocate.

use crate::decal::classify;
use crate::stencil::Stencils;
use glam::{DVec2, DVec3};

/// Per-thread scratch for one star.
#[derive(Debug, Default, Clone)]
pub struct Star {
    /// Spokes `e_k`.
    pub spokes: Vec<DVec3>,
    /// Lengths `‖e_k‖`.
    pub lengths: Vec<f64>,
    /// Zero-length spokes (A26).
    pub degenerate: Vec<bool>,
    /// Decal chart points (filled by the caller when needed).
    pub chart: Vec<DVec2>,
    /// Decal chart angles.
    pub angles: Vec<f64>,
    /// Mean non-degenerate spoke length ℓ (0 when every spoke is degenerate).
    pub mean_length: f64,
    /// Position of the centre vertex.
    pub center: DVec3,
}

impl Star {
    /// Measure the star of vertex `i` on `points`. Returns `false` when every spoke is degenerate.
    #[inline]
    pub fn measure(&mut self, stencils: &Stencils, points: &[DVec3], i: usize) -> bool {
        let ring = stencils.ring(i);
        let n = ring.len();
        self.spokes.clear();
        self.lengths.clear();
        let xi = points[i];
        self.center = xi;
        for &j in ring {
            let e = points[j as usize] - xi;
            self.spokes.push(e);
            self.lengths.push(e.length());
        }
        self.degenerate.resize(n, false);
        match classify(&self.lengths, &mut self.degenerate) {
            Some(l) => {
                self.mean_length = l;
                true
            }
            None => {
                self.mean_length = 0.0;
                false
            }
        }
    }

    /// Compute the decal map of the measured star into `chart`/`angles`; `false` if it has none (A27).
    #[inline]
    pub fn decal(&mut self, boundary: bool) -> bool {
        let n = self.spokes.len();
        self.chart.resize(n, DVec2::ZERO);
        self.angles.resize(n, 0.0);
        crate::decal::decal_map(
            &self.spokes,
            &self.lengths,
            &self.degenerate,
            boundary,
            &mut self.chart,
            &mut self.angles,
        )
    }
}
