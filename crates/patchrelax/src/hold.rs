//! Rigging mode's rigid hold (beyond the talk; `Settings::hold_rigid`). With α = 1 and the undeformed rest, the
//! iteration's only fixed point is the rest shape itself up to one rigid motion: a bent limb unbends as K grows.
//! A rig moves most of a character rigidly, so the pose itself says what must stay: around every vertex the best
//! rotation of its rest patch (the vertices within [`HOLD_RINGS`] edges) onto the posed patch, and the residual of
//! that fit relative to the patch's size. A small residual means the rig moved the patch rigidly; the vertex is then
//! attached to that rigid motion of its rest position, `t_i = R_i (x̂_i − ĉ_i) + c_i`, which is where the rig put it
//! (with cache noise: its denoised position, the fit averaging the noise over the patch). A large residual (a joint)
//! leaves the vertex free, with a smooth transition between: `a_i = 1 − smoothstep(r₀, r₁, r_i)`, eroded by
//! [`HOLD_EROSION`] rings (so the free zone reaches past the joint) and smoothed [`HOLD_SMOOTHING`] times. Far from
//! every part this measure holds, a second residual over smaller patches of lightly filtered copies may hold a short
//! end the first cannot see ([`SECOND_RINGS`]). A held vertex's target is fitted over the rigid part around it only
//! (grown through vertices with some rigidity), so the two sides of a hard weight step do not average.
//!
//! Every iteration then ends with `y_i ← y_i + a_i (t_i − y_i)` (`accelerate::Advance`): held parts are boundary
//! conditions of the joints between them, and the iteration has a limit that keeps the pose.

use crate::frame::{fit_rotation, fit_rotation_near};
use crate::settings::Attachment;
use crate::stencil::Stencils;
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

/// Edge rings of the patch whose best rotation measures a vertex's rigidity.
pub const HOLD_RINGS: usize = 3;
/// Residual (relative to the patch's RMS radius) below which a patch is rigid: fully held.
pub const RIGID_RESIDUAL: f64 = 0.02;
/// Residual above which a patch is deformed: free.
pub const DEFORMED_RESIDUAL: f64 = 0.06;
/// Rings by which the free zone is widened (held weights eroded by a minimum over the ring).
pub const HOLD_EROSION: usize = 1;
/// Edge rings of the patch whose rigid motion places a held vertex. Cache noise averages out over the patch (its
/// centroid error falls as one over the square root of its size), but a larger patch reaches into the joint: on the
/// skinned limb 6 rings moved the clean pose's rigid parts by 0.004 mean edges and 8 rings by 0.014, for a noisy
/// pose's placement error of 0.020 (3 rings) → 0.013 (6) → 0.020 (8).
pub const TARGET_RINGS: usize = 8;
/// Attachment weight of a fully rigid vertex per iteration. Below 1 the hold is a spring, which was meant to let
/// the relaxation average the targets' noise over a whole rigid part; measured, it does not (noisy limb: 0.020 →
/// 0.018 at 0.3) and the clean limb's rigid parts drift (0.001 at 0.3, 0.035 at 0.03), so a rigid vertex is held.
pub const HOLD_STRENGTH: f64 = 1.0;
// Tried and left out: attaching only the low-frequency part of the difference to the pose (smoothed 3-10 times over
// the held vertices) kept 40 % of a noisy limb's noise on its rigid parts (0.038 against 0.009 for these targets).
/// Taubin λ|μ pairs (boundary kept) both copies are filtered with before the residuals are measured: cache noise is
/// high-frequency and a joint's distortion is not, so the filter tells them apart.
pub const RIGIDITY_PREFILTER: u32 = 5;
/// Rings of a second residual, measured on copies filtered by one Taubin pair only (0: none; unfiltered, cache noise
/// hid a noisy coarse hand), for the parts the 5-pair measure cannot see: a short end whose filtered patches reach into the joint next to it (the small limb's hand, two rings
/// long, was free and untwisted by 90°: 36 faces turned against the rig's 0; held by this measure, 2).
pub const SECOND_RINGS: usize = 2;
/// Smallest rigidity of the second residual that holds a vertex (0.5 lost the noisy coarse hand: 50 inverted faces).
pub const SECOND_MINIMUM: f64 = 0.2;
/// Taubin λ|μ pairs of the copies the second residual is measured on.
pub const SECOND_PREFILTER: u32 = 1;
/// Rings from the nearest vertex the 5-pair measure holds beyond which the second residual may hold a vertex.
/// Near a held part the filtered measure decides, so the free zone of a hard weight step keeps the width the filter
/// gives it (the second residual is near zero right up to the step).
pub const SECOND_DISTANCE: u32 = 6;
/// Smoothing passes of the held weights (each the mean over the vertex and its ring).
pub const HOLD_SMOOTHING: usize = 2;

/// The parameters of the rigid hold (the module's constants are the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldParams {
    /// [`HOLD_RINGS`].
    pub rings: usize,
    /// [`RIGID_RESIDUAL`].
    pub rigid: f64,
    /// [`DEFORMED_RESIDUAL`].
    pub deformed: f64,
    /// [`HOLD_EROSION`].
    pub erosion: usize,
    /// [`HOLD_SMOOTHING`].
    pub smoothing: usize,
    /// [`RIGIDITY_PREFILTER`].
    pub prefilter: u32,
    /// [`TARGET_RINGS`].
    pub target_rings: usize,
    /// [`HOLD_STRENGTH`].
    pub strength: f64,
    /// [`SECOND_RINGS`].
    pub second_rings: usize,
}

impl Default for HoldParams {
    fn default() -> Self {
        HoldParams {
            rings: HOLD_RINGS,
            rigid: RIGID_RESIDUAL,
            deformed: DEFORMED_RESIDUAL,
            erosion: HOLD_EROSION,
            smoothing: HOLD_SMOOTHING,
            prefilter: RIGIDITY_PREFILTER,
            target_rings: TARGET_RINGS,
            strength: HOLD_STRENGTH,
            second_rings: SECOND_RINGS,
        }
    }
}

/// The rigid hold of `pose` against `rest` (see the module doc): weights and targets per vertex. Frozen vertices
/// get weight 0 (they never move).
pub fn rigid_hold(stencils: &Stencils, rest: &[DVec3], pose: &[DVec3]) -> Attachment {
    rigid_hold_with(stencils, rest, pose, &HoldParams::default())
}

/// [`rigid_hold`] with other parameters (for measurements).
pub fn rigid_hold_with(stencils: &Stencils, rest: &[DVec3], pose: &[DVec3], p: &HoldParams) -> Attachment {
    rigid_hold_from(stencils, rest, &HoldRest::new(stencils, rest, p), pose, p)
}

/// The rest side of the rigid hold, the same for every frame relaxed against one rest (`Rest` keeps it for the
/// default parameters): the rest points low-passed by [`HoldParams::prefilter`] λ|μ pairs, and by
/// [`SECOND_PREFILTER`] pairs for the second residual (empty without one).
#[derive(Debug, Clone)]
pub(crate) struct HoldRest {
    prefilter: u32,
    filtered: Vec<DVec3>,
    lightly_filtered: Vec<DVec3>,
}

impl HoldRest {
    pub(crate) fn new(stencils: &Stencils, rest: &[DVec3], p: &HoldParams) -> HoldRest {
        let light = |points: &[DVec3]| crate::layout::prefiltered_layout(stencils, points.to_vec(), SECOND_PREFILTER);
        HoldRest {
            prefilter: p.prefilter,
            filtered: crate::layout::prefiltered_layout(stencils, rest.to_vec(), p.prefilter),
            lightly_filtered: if p.second_rings > 0 { light(rest) } else { Vec::new() },
        }
    }

    /// Heap bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        std::mem::size_of_val(self.filtered.as_slice()) + std::mem::size_of_val(self.lightly_filtered.as_slice())
    }
}

/// [`rigid_hold_with`] with the rest side given (`rest_lo`, built with the same parameters).
pub(crate) fn rigid_hold_from(
    stencils: &Stencils,
    rest: &[DVec3],
    rest_lo: &HoldRest,
    pose: &[DVec3],
    p: &HoldParams,
) -> Attachment {
    rigid_hold_fitted(stencils, rest, rest_lo, pose, p, patch_fit)
}

/// [`rigid_hold_from`] with the patch fit given (tests compare fits).
fn rigid_hold_fitted(
    stencils: &Stencils,
    rest: &[DVec3],
    rest_lo: &HoldRest,
    pose: &[DVec3],
    p: &HoldParams,
    patch_fit: PatchFit,
) -> Attachment {
    debug_assert_eq!(rest_lo.prefilter, p.prefilter);
    let n = stencils.len();
    let rest_side = rest_lo;
    let rest_lo = &rest_side.filtered;
    let pose_lo = crate::layout::prefiltered_layout(stencils, pose.to_vec(), p.prefilter);
    let mut rigidity = rigidities_where(stencils, rest_lo, &pose_lo, p.rings, p, patch_fit, None);
    if p.second_rings > 0 {
        // A part rigid on the lightly filtered copies but far from anything the 5-pair measure holds (a short end, a
        // coarse hand whose filtered patches reach into the wrist) would be free and drift to the rest: there the
        // larger of the two rigidities decides. Cache noise makes the second residual large, so it holds nothing
        // the filter would not. Measured only where it may count, after the ring distance to the nearest vertex
        // the filtered measure holds.
        let mut survives = rigidity.clone();
        for _ in 0..p.erosion {
            survives = erode(stencils, &survives);
        }
        let distance = stencils.ring_distances((0..n).filter(|&i| survives[i] >= 0.5), SECOND_DISTANCE + 1);
        let far: Vec<bool> = distance.iter().map(|&d| d > SECOND_DISTANCE).collect();
        if far.contains(&true) {
            let (rest_1, pose_1) = (
                &rest_side.lightly_filtered,
                crate::layout::prefiltered_layout(stencils, pose.to_vec(), SECOND_PREFILTER),
            );
            let second = rigidities_where(stencils, rest_1, &pose_1, p.second_rings, p, patch_fit, Some(&far));
            for (r, second) in rigidity.iter_mut().zip(second) {
                // Only a clear rigidity (at least [`SECOND_MINIMUM`]): a weak pull (weights of 0.01-0.02 where a
                // forearm between two joints is almost rigid) slowed a run so that the tolerance stopped it 6 %
                // above its limit.
                if second >= SECOND_MINIMUM {
                    *r = r.max(second);
                }
            }
        }
    }
    // Targets of the vertices that may be held (the eroded weights only shrink), from a fit over the larger patch
    // weighted by each patch vertex's rigidity, so the joint does not pull on it.
    let targets: Vec<DVec3> = per_vertex(n, |scratch, warm, i| {
        if rigidity[i] == 0.0 {
            return pose[i];
        }
        gather_patch_within(stencils, i, p.target_rings, Some(&rigidity), scratch);
        patch_fit(rest, pose, &scratch.patch, Some(&rigidity), false, warm).1
    });
    let mut weights = rigidity;
    for _ in 0..p.erosion {
        weights = erode(stencils, &weights);
    }
    for _ in 0..p.smoothing {
        weights = (0..n)
            .map(|i| {
                let ring = stencils.ring(i);
                (weights[i] + ring.iter().map(|&j| weights[j as usize]).sum::<f64>()) / (1 + ring.len()) as f64
            })
            .collect();
    }
    for (i, w) in weights.iter_mut().enumerate() {
        *w = if stencils.is_frozen(i) { 0.0 } else { *w * p.strength };
    }
    Attachment { weights, targets: targets.iter().map(|t| t.to_array()).collect() }
}

/// Per vertex, `1 − smoothstep(rigid, deformed, r)` of the residual `r` of its `rings`-ring patch fit; 0 where
/// `wanted` is false (every vertex is measured without it).
fn rigidities_where(
    stencils: &Stencils,
    rest: &[DVec3],
    pose: &[DVec3],
    rings: usize,
    p: &HoldParams,
    patch_fit: PatchFit,
    wanted: Option<&[bool]>,
) -> Vec<f64> {
    per_vertex(stencils.len(), |scratch, warm, i| {
        if wanted.is_some_and(|w| !w[i]) {
            return 0.0;
        }
        gather_patch(stencils, i, rings, scratch);
        1.0 - smoothstep(p.rigid, p.deformed, patch_fit(rest, pose, &scratch.patch, None, true, warm).0)
    })
}

/// Vertices per task of the patch loops: each task fits its vertices in order, each rotation started from the one
/// before it (neighbouring patches turn alike). Fixed, so the results do not depend
/// on the thread count.
const PATCH_TASK: usize = 4096;

/// `f(scratch, warm, i)` for every vertex `i < n`, in tasks of [`PATCH_TASK`] vertices; `warm` carries the last
/// fitted rotation from one vertex to the next within a task.
fn per_vertex<T: Copy + Default + Send + Sync>(
    n: usize,
    f: impl Fn(&mut Scratch, &mut Option<DQuat>, usize) -> T + Sync,
) -> Vec<T> {
    let mut out = vec![T::default(); n];
    // One scratch per worker's run of tasks (its marks are per-vertex stamps, so reusing it changes nothing), not
    // one per task: a task's scratch is as long as the mesh.
    out.par_chunks_mut(PATCH_TASK).enumerate().for_each_init(
        || Scratch { mark: vec![0; n], patch: Vec::new(), stamp: 0 },
        |scratch, (c, part)| {
            let mut warm = None;
            for (k, o) in part.iter_mut().enumerate() {
                *o = f(scratch, &mut warm, c * PATCH_TASK + k);
            }
        },
    );
    out
}

/// Each weight replaced by the smallest over the vertex and its ring.
fn erode(stencils: &Stencils, weights: &[f64]) -> Vec<f64> {
    (0..weights.len()).map(|i| stencils.ring(i).iter().fold(weights[i], |m, &j| m.min(weights[j as usize]))).collect()
}

/// Scratch space of [`gather_patch`], reused across vertices: a stamp per vertex (the vertices with the current
/// stamp are in the patch) and the patch.
struct Scratch {
    mark: Vec<u32>,
    patch: Vec<u32>,
    stamp: u32,
}

/// The vertices within `rings` edges of vertex `i` (`i` first) into `scratch.patch`.
fn gather_patch(stencils: &Stencils, i: usize, rings: usize, scratch: &mut Scratch) {
    gather_patch_within(stencils, i, rings, None, scratch)
}

/// [`gather_patch`] grown only through vertices whose `rigidity` is above 0 (all with `None`): the rigid part
/// around `i`, which stops at a joint even where the part on its other side is rigid too.
fn gather_patch_within(stencils: &Stencils, i: usize, rings: usize, rigidity: Option<&[f64]>, scratch: &mut Scratch) {
    let Scratch { mark, patch, stamp } = scratch;
    *stamp = stamp.wrapping_add(1);
    if *stamp == 0 {
        mark.fill(0);
        *stamp = 1;
    }
    let stamp = *stamp;
    patch.clear();
    patch.push(i as u32);
    mark[i] = stamp;
    let mut start = 0;
    for _ in 0..rings {
        let end = patch.len();
        for k in start..end {
            for &j in stencils.ring(patch[k] as usize) {
                if mark[j as usize] != stamp && rigidity.is_none_or(|r| r[j as usize] > 0.0) {
                    mark[j as usize] = stamp;
                    patch.push(j);
                }
            }
        }
        start = end;
    }
}

/// A patch fit: rest points, pose points, the patch (its vertex first), optional weights, whether the residual is
/// wanted, a rotation near the answer to start from (replaced by the fitted one); returns the relative residual (0 when not wanted) and the first vertex's target.
type PatchFit = fn(&[DVec3], &[DVec3], &[u32], Option<&[f64]>, bool, &mut Option<DQuat>) -> (f64, DVec3);

/// The best rotation of the rest patch onto the posed patch (about their centroids), each patch vertex weighted by
/// `weights` (all 1 without): the residual relative to the rest patch's RMS radius (when `residual`, else 0), and
/// where that rigid motion puts the patch's first vertex.
///
/// One pass over the patch: the weighted moments of the points relative to the patch's first vertex (so the
/// moments are of the patch's size, whatever the mesh's distance from the origin), centred afterwards, and the
/// residual from them, `Σ w|ã|² + Σ w|b̃|² − 2 tr(R Cᵀ)`. The results agree with the centred three-pass sums to
/// round-off (tested to 1e-9 against them).
fn patch_fit(
    rest: &[DVec3],
    pose: &[DVec3],
    patch: &[u32],
    weights: Option<&[f64]>,
    residual: bool,
    warm: &mut Option<DQuat>,
) -> (f64, DVec3) {
    let i = patch[0] as usize;
    let (r0, p0) = (rest[i], pose[i]);
    let (mut m, mut sa, mut sb, mut saa, mut sbb) = (0.0, DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
    let mut c = DMat3::ZERO;
    for &j in patch {
        let w = weights.map_or(1.0, |w| w[j as usize]);
        let (a, b) = (rest[j as usize] - r0, pose[j as usize] - p0);
        let wb = w * b;
        m += w;
        sa += w * a;
        sb += wb;
        saa += w * a.length_squared();
        sbb += wb.dot(b);
        c += DMat3::from_cols(wb * a.x, wb * a.y, wb * a.z);
    }
    if patch.len() < 3 || m <= 0.0 {
        return (f64::INFINITY, p0);
    }
    let (c0, c1) = (sa / m, sb / m);
    let c = c - DMat3::from_cols(c1 * c0.x, c1 * c0.y, c1 * c0.z) * m;
    let radius2 = saa - m * c0.length_squared();
    if radius2 <= 0.0 {
        return (f64::INFINITY, p0);
    }
    let q = match *warm {
        Some(start) => fit_rotation_near(c, start),
        None => DQuat::from_mat3(&fit_rotation(c)).normalize(),
    };
    *warm = Some(q);
    let rotation = DMat3::from_quat(q);
    let target = rotation * (-c0) + c1 + p0;
    if !residual {
        return (0.0, target);
    }
    let spread2 = sbb - m * c1.length_squared();
    let agreement: f64 = (0..3).map(|k| rotation.col(k).dot(c.col(k))).sum();
    let residual2 = (radius2 + spread2 - 2.0 * agreement).max(0.0);
    ((residual2 / radius2).sqrt(), target)
}

fn smoothstep(lo: f64, hi: f64, x: f64) -> f64 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rest::Rest;
    use crate::settings::{RestSettings, Settings};

    /// The patch fit as first written: centroids, then the centred covariance, then the residual, three passes.
    fn centred_fit(
        rest: &[DVec3],
        pose: &[DVec3],
        patch: &[u32],
        weights: Option<&[f64]>,
        residual: bool,
        _warm: &mut Option<DQuat>,
    ) -> (f64, DVec3) {
        let i = patch[0] as usize;
        let w = |j: u32| weights.map_or(1.0, |w| w[j as usize]);
        let m: f64 = patch.iter().map(|&j| w(j)).sum();
        if patch.len() < 3 || m <= 0.0 {
            return (f64::INFINITY, pose[i]);
        }
        let c0 = patch.iter().map(|&j| w(j) * rest[j as usize]).sum::<DVec3>() / m;
        let c1 = patch.iter().map(|&j| w(j) * pose[j as usize]).sum::<DVec3>() / m;
        let mut c = DMat3::ZERO;
        let mut radius2 = 0.0;
        for &j in patch {
            let (a, b) = (rest[j as usize] - c0, (pose[j as usize] - c1) * w(j));
            c += DMat3::from_cols(b * a.x, b * a.y, b * a.z);
            radius2 += w(j) * a.length_squared();
        }
        if radius2 <= 0.0 {
            return (f64::INFINITY, pose[i]);
        }
        let rotation = fit_rotation(c);
        let target = rotation * (rest[i] - c0) + c1;
        if !residual {
            return (0.0, target);
        }
        let residual2: f64 = patch
            .iter()
            .map(|&j| w(j) * (rotation * (rest[j as usize] - c0) - (pose[j as usize] - c1)).length_squared())
            .sum();
        ((residual2 / radius2).sqrt(), target)
    }

    /// An open tube of `rings` loops of `segments` quads along x, far from the origin (offset), its rest and a pose
    /// bent 90° over the middle third with cache noise of `noise` edges.
    fn bent_tube(rings: usize, segments: usize, noise: f64) -> (Stencils, Vec<DVec3>, Vec<DVec3>) {
        let offset = DVec3::new(120.0, -40.0, 75.0);
        let length = 6.0;
        let rest: Vec<DVec3> = (0..rings * segments)
            .map(|v| {
                let (x, phi) = (
                    length * (v / segments) as f64 / (rings - 1) as f64,
                    std::f64::consts::TAU * (v % segments) as f64 / segments as f64,
                );
                offset + DVec3::new(x, 0.5 * phi.cos(), 0.5 * phi.sin())
            })
            .collect();
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let edge = length / (rings - 1) as f64;
        let pose: Vec<DVec3> = rest
            .iter()
            .map(|&p| {
                let q = p - offset;
                let t = ((q.x - 2.0) / 2.0).clamp(0.0, 1.0);
                let angle = std::f64::consts::FRAC_PI_2 * t * t * (3.0 - 2.0 * t);
                let (s, c) = angle.sin_cos();
                let pivot = DVec3::new(2.0, 0.0, 0.0);
                let r = q - pivot;
                let bent = pivot + DVec3::new(c * r.x - s * r.y, s * r.x + c * r.y, r.z);
                offset + bent + noise * edge * DVec3::new(rand(), rand(), rand())
            })
            .collect();
        let t = patchrelax_meshgen::quad_grid(segments, rings, patchrelax_meshgen::Wrap::Columns).flipped();
        let stencils = Stencils::from_polygons(&t.counts, &t.indices, rest.len()).unwrap();
        (stencils, rest, pose)
    }

    #[test]
    fn one_pass_patch_fits_give_the_centred_fits_hold() {
        for noise in [0.0, 0.1] {
            let (stencils, rest, pose) = bent_tube(60, 16, noise);
            let p = HoldParams::default();
            let rest_lo = HoldRest::new(&stencils, &rest, &p);
            let fast = rigid_hold_fitted(&stencils, &rest, &rest_lo, &pose, &p, patch_fit);
            let slow = rigid_hold_fitted(&stencils, &rest, &rest_lo, &pose, &p, centred_fit);
            let edge = stencils.mean_edge_length(&rest);
            assert!(slow.weights.contains(&1.0) && slow.weights.contains(&0.0), "noise {noise}");
            for i in 0..rest.len() {
                assert!((fast.weights[i] - slow.weights[i]).abs() <= 1e-9, "noise {noise}, vertex {i}: weights");
                let d = (DVec3::from_array(fast.targets[i]) - DVec3::from_array(slow.targets[i])).length();
                assert!(d <= 1e-9 * edge, "noise {noise}, vertex {i}: targets {d:e} apart");
            }
        }
    }

    #[test]
    fn the_rest_side_kept_in_the_rest_gives_the_same_hold() {
        let (stencils, rest, pose) = bent_tube(40, 12, 0.1);
        let prepared = Rest::new(&stencils, &rest, &RestSettings::default()).unwrap();
        let s = Settings::default();
        for _ in 0..2 {
            let held = crate::dispatch::with_hold(&stencils, &prepared, &pose, &s).expect("the tube has rigid parts");
            assert_eq!(held.attachment, Some(rigid_hold(&stencils, prepared.points(), &pose)));
        }
        assert!(prepared.hold_rest.get().is_some());
    }
}
