//! Fold-free steps (beyond the talk): a guard on each Jacobi iteration (§8) so that no face turns more
//! than `θ_max` (`Settings::max_face_turn`) from the orientation it had in the input pose; at 90° no face turns
//! against it.
//!
//! Every face whose input Newell normal `n⁰_f` is non-zero is *guarded*. After an iteration proposes new points `y`
//! from the current points `x`, a guarded face is *folded* when `n_f(y) · n⁰_f ≤ cos θ_max ‖n_f(y)‖ ‖n⁰_f‖`. Every vertex of a folded face
//! halves its step (`y_i ← x_i + ½ (y_i − x_i)`), up to [`HALVINGS`] times, then stays at `x_i`; the check repeats
//! until no guarded face is folded. Because the current points are fold-free (the input is, by definition, and
//! every accepted iteration is), a face whose vertices all stay is not folded, so the loop ends. Each round is
//! Jacobi-parallel (faces, then vertices, each reading the previous round only), so the result does not depend on
//! the thread count.
//!
//! The reference is the input, so a face already inverted in the input cannot be turned back (it is guarded in its
//! inverted orientation): the guard fits poses whose folds the relaxation would create (articulation), not poses
//! whose folds it should remove (clumping).

use crate::polygon::newell_normal;
use crate::stencil::Stencils;
use glam::DVec3;
use rayon::prelude::*;

/// Halvings of a vertex's step before it stays where it is.
pub const HALVINGS: u32 = 4;

/// Faces per rayon task of the face pass.
const CHUNK: usize = 2048;

/// The guard's reference orientations and per-face state.
pub(crate) struct FoldGuard {
    /// Per face: the unit reference normal (zero: unguarded).
    reference: Vec<DVec3>,
    /// `cos θ_max`.
    cone: f64,
    /// Per face: within the cone in the current points (then it must stay so).
    guarded: Vec<bool>,
    /// Faces not guarded yet (the update of `guarded` is skipped at 0).
    unguarded: usize,
    /// Per face: within the cone in the candidate of the current round.
    within: Vec<bool>,
    /// Per vertex: halvings applied in the current iteration.
    halved: Vec<u8>,
}

fn face_normal(stencils: &Stencils, x: &[DVec3], f: usize) -> DVec3 {
    newell_normal(stencils.face(f).iter().map(|&v| x[v as usize]))
}

impl FoldGuard {
    /// The guard of a relaxation starting at `input` that lets no face turn more than `max_turn_degrees` from its
    /// orientation in `input`.
    pub fn new(stencils: &Stencils, input: &[DVec3], max_turn_degrees: f64) -> FoldGuard {
        let faces = stencils.face_count();
        let mut guard = FoldGuard {
            reference: (0..faces)
                .into_par_iter()
                .map(|f| face_normal(stencils, input, f).normalize_or_zero())
                .collect(),
            cone: max_turn_degrees.to_radians().cos(),
            guarded: vec![false; faces],
            unguarded: faces,
            within: vec![false; faces],
            halved: vec![0; stencils.len()],
        };
        guard.mark(stencils, input);
        guard.guarded.copy_from_slice(&guard.within);
        guard.unguarded = guard.guarded.iter().filter(|g| !**g).count();
        guard
    }

    /// Mark the faces of `y` within their cone; true when a guarded face is not.
    fn mark(&mut self, stencils: &Stencils, y: &[DVec3]) -> bool {
        let mut within = std::mem::take(&mut self.within);
        let guard = &*self;
        let folded = within
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, out)| {
                let mut folded = false;
                for (k, within) in out.iter_mut().enumerate() {
                    let f = c * CHUNK + k;
                    *within = guard.within_cone(stencils, y, f);
                    folded |= guard.guarded[f] && !*within;
                }
                folded
            })
            .reduce(|| false, |a, b| a || b);
        self.within = within;
        folded
    }

    /// Limit the candidate `y` of an iteration from the points `x` (where every guarded face is within its cone) so
    /// that every guarded face stays within it (see the module doc); faces that enter their cone are guarded from
    /// then on. Returns the longest remaining step squared when a step was limited, `None` otherwise.
    pub fn limit(&mut self, stencils: &Stencils, x: &[DVec3], y: &mut [DVec3]) -> Option<f64> {
        let limited = self.mark(stencils, y);
        if limited {
            // Later rounds touch only the folded faces' vertices and their faces (few), in ascending order.
            self.halved.fill(0);
            let (guarded, within) = (&self.guarded, &self.within);
            let mut folded: Vec<u32> =
                (0..within.len()).into_par_iter().filter(|&f| guarded[f] && !within[f]).map(|f| f as u32).collect();
            let (mut vertices, mut faces) = (Vec::new(), Vec::new());
            while !folded.is_empty() {
                vertices.clear();
                vertices.extend(folded.iter().flat_map(|&f| stencils.face(f as usize).iter().copied()));
                vertices.sort_unstable();
                vertices.dedup();
                for &v in &vertices {
                    let (i, halved) = (v as usize, &mut self.halved[v as usize]);
                    *halved += 1;
                    y[i] = if u32::from(*halved) > HALVINGS { x[i] } else { x[i] + 0.5 * (y[i] - x[i]) };
                }
                faces.clear();
                faces.extend(vertices.iter().flat_map(|&v| stencils.vertex_faces(v as usize).iter().copied()));
                faces.sort_unstable();
                faces.dedup();
                folded.clear();
                for &f in &faces {
                    let within = self.within_cone(stencils, y, f as usize);
                    self.within[f as usize] = within;
                    if self.guarded[f as usize] && !within {
                        folded.push(f);
                    }
                }
            }
        }
        if self.unguarded > 0 {
            self.guarded.par_iter_mut().zip(&self.within).for_each(|(g, w)| *g |= *w);
            self.unguarded = self.guarded.par_iter().filter(|g| !**g).count();
        }
        limited.then(|| y.par_iter().zip(x).map(|(a, b)| (*a - *b).length_squared()).reduce(|| 0.0, f64::max))
    }

    /// Face `f` of `y` is within its cone.
    #[inline]
    fn within_cone(&self, stencils: &Stencils, y: &[DVec3], f: usize) -> bool {
        // `n · r > cos θ ‖n‖` (`r` is a unit vector or zero) without a square root.
        let (r, n) = (self.reference[f], face_normal(stencils, y, f));
        let d = n.dot(r);
        let bound = self.cone * self.cone * n.length_squared();
        r != DVec3::ZERO && if self.cone >= 0.0 { d > 0.0 && d * d > bound } else { d >= 0.0 || d * d < bound }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two quads sharing an edge; pushing the shared edge past the far side folds the first quad.
    fn strip() -> (Stencils, Vec<DVec3>) {
        let m = patchrelax_meshgen::grid(3, 2, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        (Stencils::from_polygons(&m.counts, &m.indices, 6).unwrap(), m.points)
    }

    #[test]
    fn a_folding_step_is_limited_and_a_harmless_one_is_not() {
        let (stencils, x) = strip();
        let mut guard = FoldGuard::new(&stencils, &x, 90.0);
        // Harmless: everything shifts.
        let mut y: Vec<DVec3> = x.iter().map(|p| *p + DVec3::new(0.3, 0.1, 0.0)).collect();
        assert_eq!(guard.limit(&stencils, &x, &mut y), None);
        // Folding: the shared edge (1, 4) moves to x = -1, past the first quad's far edge.
        let mut y = x.clone();
        y[1].x = -1.0;
        y[4].x = -1.0;
        let longest = guard.limit(&stencils, &x, &mut y).expect("limited");
        for f in 0..stencils.face_count() {
            assert!(face_normal(&stencils, &y, f).dot(face_normal(&stencils, &x, f)) > 0.0, "face {f} folded");
        }
        // Halved (not frozen): the edge still moved left, by 2 / 2^k for some k <= HALVINGS.
        assert!(y[1].x < 1.0 && y[1].x > 0.0, "{}", y[1].x);
        assert!(longest > 0.0 && longest <= 4.0);
    }
}
