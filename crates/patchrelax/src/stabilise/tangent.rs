//! §13 fix for the surface-constrained mode (table rows β = 0.8 and β = 1, every mesh; the held-out human's hands):
//! the tangent surface mode. The literal Lift (§7) is neutral along the normal, so on curved meshes the surface
//! drifts with K; instead the surface share moves each vertex within the tangent plane it had in the input pose and
//! keeps a `(1 − β)` share of the 3D restoring force along the normal.
//!
//! Long runs: this step-damped rule `x ← x + τ (I − β n₀n₀ᵀ) d` has the 3D mode's fixed point,
//! but `d` is not a symmetric operator (per-star weights, mirrored boundaries, pose rotations) and the damping can
//! push a soft mode out of the unit circle: on the pawn's open base (free boundary, β 0.7–0.9) an axial stretch grew
//! by ≈ 0.5 % per iteration, from 1e-4 noise as from 0.05, to 0.94 mean edges at K = 1000 and 9 at 4000. Mapping the
//! total motion of the 3D iteration instead, `x₀ + (I − β n₀n₀ᵀ)(x̃ − x₀)`, is stable for every K but loses the
//! sliding along the input surface that surface mode is for (the volume scenario's edge error 0.076 → 0.207). So the
//! first [`STEP_DAMPED_ITERATIONS`] iterations use the step-damped rule (where that growth stays below ≈ 2.7× of a
//! mode that starts far below the noise) and any further iterations run the 3D iteration from there, mapped onto the
//! input tangent planes.

use crate::displacement::{Pass, blend};
use crate::frame::{star_normal, wedge_normal};
use crate::rest::{Rest, face_normal_sum};
use crate::settings::{Settings, SurfaceMode};
use crate::star::Star;
use crate::stats::Stats;
use crate::stencil::Stencils;
use glam::{DMat3, DVec3};

/// Exponent `k` of the tangent surface mode's normal-offset share `1 − β^k`: the share of the rest offset's normal
/// part that the surface step transfers. Near β = 1 a vertex can hardly move along its normal, so transferring the
/// rest offset's normal part through a tilted rotation only produces a spurious sideways push; measured on the §13
/// meshes, k = 20 keeps β ≤ 0.8 identical to the full transfer and makes β = 1 stable.
pub const NORMAL_TRANSFER_EXPONENT: i32 = 20;

/// The 3D step `x + τ(base − α R v̂)` blended with the tangent surface share: the same step without its component
/// along the input normal, transferring the rest offset's tangential part and a share `1 − β^k` of its normal part
/// (see [`NORMAL_TRANSFER_EXPONENT`]). `rotated_frame` is `R F̂` (`None` when α = 0).
#[inline]
pub(crate) fn tangent_update(
    rest: &Rest,
    pass: &Pass,
    i: usize,
    s: &Settings,
    base: DVec3,
    rotated_frame: Option<DMat3>,
) -> DVec3 {
    match rotated_frame {
        Some(m) => transfer_update(pass, i, s, base, m * rest.offset[i], m.z_axis),
        None => transfer_update(pass, i, s, base, DVec3::ZERO, DVec3::ZERO),
    }
}

/// [`tangent_update`] with the transferred rest offset `rv = R v̂` given in world coordinates and `normal` the
/// rotated rest normal `R n̂` (the axis whose share `1 − β^k` the surface step keeps).
#[inline]
pub(crate) fn transfer_update(pass: &Pass, i: usize, s: &Settings, base: DVec3, rv: DVec3, normal: DVec3) -> DVec3 {
    let xi = pass.x[i];
    let x3 = xi + s.step * (base - s.alpha * rv);
    let beta = s.surface_blend;
    if beta == 0.0 {
        return x3;
    }
    let n0 = pass.input_normals[i];
    let keep = 1.0 - beta.powi(NORMAL_TRANSFER_EXPONENT);
    let rv_s = rv - (1.0 - keep) * rv.dot(normal) * normal;
    let ds = base - s.alpha * rv_s;
    blend(xi, x3, xi + s.step * (ds - ds.dot(n0) * n0), beta)
}

/// Iterations of a tangent surface mode run that use the step-damped rule before the motion map takes over.
pub const STEP_DAMPED_ITERATIONS: u32 = 200;

/// True when a run continues past the step-damped start with the motion map.
pub(crate) fn uses_motion_map(s: &Settings) -> bool {
    s.surface_blend > 0.0 && s.surface_mode == SurfaceMode::Tangent && s.iterations > STEP_DAMPED_ITERATIONS
}

/// A long tangent surface mode run: [`STEP_DAMPED_ITERATIONS`] step-damped iterations of `inner` (the loop without
/// this map), then the remaining ones as 3D iterations from there, whose motion is mapped by [`project_motion`] with
/// the input's normals ([`input_normals`] of the run's input).
pub(crate) fn relax_tangent(
    stencils: &Stencils,
    rest: &Rest,
    x: &mut Vec<DVec3>,
    s: &Settings,
    inner: fn(&Stencils, &Rest, &mut Vec<DVec3>, &Settings) -> Stats,
) -> Stats {
    let first = Settings { iterations: STEP_DAMPED_ITERATIONS, ..s.clone() };
    let n0 = input_normals(stencils, rest, x, s);
    let stats = inner(stencils, rest, x, &first);
    if stats.converged || stats.diverged || stats.iterations < first.iterations {
        return stats;
    }
    let base = x.clone();
    let more = Settings { iterations: s.iterations - first.iterations, surface_blend: 0.0, ..s.clone() };
    let later = inner(stencils, rest, x, &more);
    project_motion(&base, &n0, x, s.surface_blend);
    stats.then(later)
}

/// The tangent surface mode's map of a 3D result `x` (relaxed from `input`): each vertex keeps the tangential part
/// of its motion and `1 − β` of its part along the input normal (a vertex without an input normal keeps its 3D
/// motion).
pub(crate) fn project_motion(input: &[DVec3], normals: &[DVec3], x: &mut [DVec3], beta: f64) {
    use rayon::prelude::*;
    x.par_iter_mut().zip(input.par_iter().zip(normals)).with_min_len(4096).for_each(|(p, (p0, n))| {
        let d = *p - *p0;
        *p = *p0 + d - beta * d.dot(*n) * *n;
    });
}

/// Unit vertex normals of the input pose (zero where the star has none), the planes the tangent surface mode keeps
/// each vertex in.
pub(crate) fn input_normals(stencils: &Stencils, rest: &Rest, x: &[DVec3], s: &Settings) -> Vec<DVec3> {
    use rayon::prelude::*;
    let mut normals: Vec<DVec3> = (0..stencils.len())
        .into_par_iter()
        .map_init(Star::default, |star, i| {
            if stencils.is_frozen(i) || !star.measure(stencils, x, i) {
                return DVec3::ZERO;
            }
            let wedge = wedge_normal(&star.spokes, &star.degenerate, stencils.is_boundary(i));
            star_normal(wedge, star.mean_length, || face_normal_sum(stencils, x, i)).unwrap_or(DVec3::ZERO)
        })
        .collect();
    // Welded seam vertices move as one, so they share one plane: the normalised sum of their one-sided normals.
    if s.weld_seams && !s.pin_boundary {
        rest.seams.share_normals(&mut normals);
    }
    normals
}
