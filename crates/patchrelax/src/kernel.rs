//! Block kernels of one iteration (ALGORITHM.md §5–§6, the §13 rotation smoothing and the tangent surface mode):
//! the same per-vertex formulas as the reference code, evaluated on [`LANES`] vertices of one valence at a time.
//!
//! Positions stay f64; each star's spokes `e_k = x_j − x_i` are formed in f64 and then measured in R (weights,
//! Laplacian `v = Σ w e`, wedge normal, anchor frame, `R = F F̂ᵀ` and its quaternion, the smoothed rotation, the
//! rotated rest offset). The displacement is added back to the f64 position. Every lane loop is straight-line code
//! (selects, no branches) over structure-of-arrays data, so the compiler vectorises it across the lanes; each entry
//! point is compiled for AVX-512, AVX2+FMA and NEON besides the portable baseline and picked at run time.
//!
//! A lane whose star is near a degenerate case (a spoke shorter than [`SPOKE_MARGIN`] × the longest, a wedge normal
//! or anchor tangent that small) is reported back and recomputed by the exact reference code, so the fast path only
//! decides cases that the reference decides the same way with a wide margin.

// Lane loops index several structure-of-arrays at once (`[component][lane]`); casts to and from `R` are kept so
// the precision alias can be changed in one place.
#![allow(clippy::needless_range_loop, clippy::unnecessary_cast)]

use crate::plan::{Block, LANES};
use glam::DVec3;
use multiversion::multiversion;

/// Precision of the star arithmetic.
pub(crate) type R = f64;

/// Fast-path spoke test: every spoke's length is above this fraction of the longest (the reference degeneracy
/// threshold A26 is 1e-6 of the mean, so this is far inside it).
pub(crate) const SPOKE_MARGIN: R = 1e-3;
/// Fast-path normal test: `‖Σ e_k × e_{k+1}‖` above this fraction of the longest spoke squared.
pub(crate) const NORMAL_MARGIN: R = 1e-2;
/// Fast-path tangent test: the anchor spoke's tangential part above this fraction of the longest spoke.
pub(crate) const TANGENT_MARGIN: R = 1e-2;

type Lanes<T> = [T; LANES];

/// A per-vertex output array written through a raw pointer by several rayon tasks at once.
///
/// Safety contract: every vertex index is written by exactly one task per pass (each vertex belongs to one block
/// lane or to the exact list), and nothing reads the array while a pass writes it.
#[derive(Clone, Copy)]
pub(crate) struct Scatter<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: see the type's contract; `T` values are moved across threads only by these disjoint writes.
unsafe impl<T: Send> Send for Scatter<T> {}
unsafe impl<T: Send> Sync for Scatter<T> {}

impl<T> Scatter<T> {
    pub fn new(data: &mut [T]) -> Self {
        Scatter { ptr: data.as_mut_ptr(), len: data.len() }
    }

    /// Write `value` at `i`.
    ///
    /// # Safety
    /// No other task writes or reads index `i` during this pass (the type's contract).
    #[inline(always)]
    pub unsafe fn write(self, i: usize, value: T) {
        assert!(i < self.len, "scatter index {i} out of range {}", self.len);
        // SAFETY: in bounds (checked above); exclusive by the caller's contract.
        unsafe { self.ptr.add(i).write(value) }
    }
}

/// Per-pass constants of the update.
#[derive(Clone, Copy)]
pub(crate) struct Params<'a> {
    /// Current points (Jacobi: read only).
    pub x: &'a [DVec3],
    /// Input-pose unit normals for the tangent surface mode (empty when β = 0).
    pub input_normals: &'a [DVec3],
    /// Per-vertex mask (`None` = all ones).
    pub mask: Option<&'a [f64]>,
    pub alpha: R,
    pub step: R,
    /// Surface blend β (0: 3D only).
    pub beta: R,
    /// Share `1 − β^k` of the rest offset's normal part that the tangent surface step transfers.
    pub keep: R,
}

/// Outputs of the update passes.
#[derive(Clone, Copy)]
pub(crate) struct Outputs {
    pub y: Scatter<DVec3>,
}

/// Outputs of the first pass of a smoothed iteration: each vertex's rotation `R_i` as a quaternion `[x, y, z, w]`
/// (all zero when it has none) and its Laplacian `v_i`.
#[derive(Clone, Copy)]
pub(crate) struct StateOut {
    pub rotation: Scatter<[R; 4]>,
    pub laplacian: Scatter<[R; 3]>,
}

/// Read access to the first pass's state.
#[derive(Clone, Copy)]
pub(crate) struct State<'a> {
    pub rotation: &'a [[R; 4]],
    pub laplacian: &'a [[R; 3]],
}

/// Longest step of a pass (squared, f64) and the lanes sent to the exact path.
#[derive(Default)]
pub(crate) struct Tally {
    pub max_step2: f64,
    pub fallback: Vec<u32>,
}

/// Positions of a block's centres, `[component][lane]`.
#[inline(always)]
fn centers<const N: usize>(b: &Block<N>, x: &[DVec3]) -> [Lanes<f64>; 3] {
    let mut c = [[0.0; LANES]; 3];
    for l in 0..LANES {
        // SAFETY: plan indices are < the point count, which `relax_planned` checked against `x`.
        let p = unsafe { x.get_unchecked(b.center[l] as usize) };
        c[0][l] = p.x;
        c[1][l] = p.y;
        c[2][l] = p.z;
    }
    c
}

/// Spokes of a block: centres in f64 and `e[k][component][lane]` in the kernels' precision.
#[inline(always)]
fn gather<const N: usize>(b: &Block<N>, x: &[DVec3]) -> ([Lanes<f64>; 3], [[Lanes<R>; 3]; N]) {
    let c = centers(b, x);
    let mut e = [[[0.0 as R; LANES]; 3]; N];
    for k in 0..N {
        for l in 0..LANES {
            // SAFETY: as in `centers`.
            let p = unsafe { x.get_unchecked(b.ring[k][l] as usize) };
            e[k][0][l] = (p.x - c[0][l]) as R;
            e[k][1][l] = (p.y - c[1][l]) as R;
            e[k][2][l] = (p.z - c[2][l]) as R;
        }
    }
    (c, e)
}

/// Laplacian, pose frame and fast-path flag of every lane.
struct Frames {
    v: [Lanes<R>; 3],
    t: [Lanes<R>; 3],
    b: [Lanes<R>; 3],
    n: [Lanes<R>; 3],
    ok: Lanes<bool>,
}

#[inline(always)]
fn min(a: R, b: R) -> R {
    if a < b { a } else { b }
}

#[inline(always)]
fn max(a: R, b: R) -> R {
    if a > b { a } else { b }
}

/// §5/§6 on every lane: `v = Σ w e`, `n = normalize(Σ e_k × e_{k+1})`, `t` = the anchor spoke (ring position 0)
/// projected and normalised, `b = n × t`; `ok` when the star is far from every degenerate case (with
/// `need_frame = false`, as for α = 0, only the spokes are tested).
#[inline(always)]
fn frames<const N: usize>(e: &[[Lanes<R>; 3]; N], w: &[Lanes<R>; N], need_frame: bool) -> Frames {
    let mut f = Frames {
        v: [[0.0; LANES]; 3],
        t: [[0.0; LANES]; 3],
        b: [[0.0; LANES]; 3],
        n: [[0.0; LANES]; 3],
        ok: [false; LANES],
    };
    for l in 0..LANES {
        let (mut min2, mut max2) = (R::INFINITY, 0.0 as R);
        let (mut vx, mut vy, mut vz) = (0.0 as R, 0.0 as R, 0.0 as R);
        let (mut nx, mut ny, mut nz) = (0.0 as R, 0.0 as R, 0.0 as R);
        for k in 0..N {
            let (ax, ay, az) = (e[k][0][l], e[k][1][l], e[k][2][l]);
            let s = ax * ax + ay * ay + az * az;
            min2 = min(min2, s);
            max2 = max(max2, s);
            let wk = w[k][l];
            vx += wk * ax;
            vy += wk * ay;
            vz += wk * az;
            let k1 = if k + 1 == N { 0 } else { k + 1 };
            let (bx, by, bz) = (e[k1][0][l], e[k1][1][l], e[k1][2][l]);
            nx += ay * bz - az * by;
            ny += az * bx - ax * bz;
            nz += ax * by - ay * bx;
        }
        let n2 = nx * nx + ny * ny + nz * nz;
        let inv_n = 1.0 / n2.sqrt();
        let (nx, ny, nz) = (nx * inv_n, ny * inv_n, nz * inv_n);
        let (ax, ay, az) = (e[0][0][l], e[0][1][l], e[0][2][l]);
        let d = ax * nx + ay * ny + az * nz;
        let (tx, ty, tz) = (ax - d * nx, ay - d * ny, az - d * nz);
        let t2 = tx * tx + ty * ty + tz * tz;
        let inv_t = 1.0 / t2.sqrt();
        let (tx, ty, tz) = (tx * inv_t, ty * inv_t, tz * inv_t);
        let spokes_ok = min2 > SPOKE_MARGIN * SPOKE_MARGIN * max2;
        let frame_ok = n2 > NORMAL_MARGIN * NORMAL_MARGIN * max2 * max2 && t2 > TANGENT_MARGIN * TANGENT_MARGIN * max2;
        f.ok[l] = spokes_ok & (frame_ok | !need_frame);
        f.v[0][l] = vx;
        f.v[1][l] = vy;
        f.v[2][l] = vz;
        f.n[0][l] = nx;
        f.n[1][l] = ny;
        f.n[2][l] = nz;
        f.t[0][l] = tx;
        f.t[1][l] = ty;
        f.t[2][l] = tz;
        f.b[0][l] = ny * tz - nz * ty;
        f.b[1][l] = nz * tx - nx * tz;
        f.b[2][l] = nx * ty - ny * tx;
    }
    f
}

/// Unit quaternion `[x, y, z, w]` of the rotation matrix with rows `r0, r1, r2` (Shepperd's method: the largest of
/// the four diagonal combinations is the square root, written with selects instead of branches).
#[inline(always)]
fn quat_from_rows(r0: [R; 3], r1: [R; 3], r2: [R; 3]) -> [R; 4] {
    let (m00, m01, m02) = (r0[0], r0[1], r0[2]);
    let (m10, m11, m12) = (r1[0], r1[1], r1[2]);
    let (m20, m21, m22) = (r2[0], r2[1], r2[2]);
    let trace = m00 + m11 + m22;
    let case_x = m00 > m11 && m00 > m22 && m00 > trace;
    let case_y = !case_x && m11 > m22 && m11 > trace;
    let case_z = !case_x && !case_y && m22 > trace;
    let sa = if case_x {
        1.0
    } else if case_y || case_z {
        -1.0
    } else {
        1.0
    };
    let sb = if case_y {
        1.0
    } else if case_x || case_z {
        -1.0
    } else {
        1.0
    };
    let sc = if case_z {
        1.0
    } else if case_x || case_y {
        -1.0
    } else {
        1.0
    };
    let s = 2.0 * (1.0 + sa * m00 + sb * m11 + sc * m22).sqrt();
    let inv = 1.0 / s;
    let big = 0.25 * s;
    let (p1, p2, p3) = ((m21 - m12) * inv, (m02 - m20) * inv, (m10 - m01) * inv);
    let (s1, s2, s3) = ((m01 + m10) * inv, (m02 + m20) * inv, (m12 + m21) * inv);
    let case_w = !case_x && !case_y && !case_z;
    let w = if case_w {
        big
    } else if case_x {
        p1
    } else if case_y {
        p2
    } else {
        p3
    };
    let qx = if case_x {
        big
    } else if case_w {
        p1
    } else if case_y {
        s1
    } else {
        s2
    };
    let qy = if case_y {
        big
    } else if case_w {
        p2
    } else if case_x {
        s1
    } else {
        s3
    };
    let qz = if case_z {
        big
    } else if case_w {
        p3
    } else if case_x {
        s2
    } else {
        s3
    };
    [qx, qy, qz, w]
}

/// Rotate `v` by the unit quaternion `q = [x, y, z, w]`.
#[inline(always)]
fn rotate(q: [R; 4], v: [R; 3]) -> [R; 3] {
    let (qx, qy, qz, qw) = (q[0], q[1], q[2], q[3]);
    // t = 2 q⃗ × v; v' = v + w t + q⃗ × t
    let tx = 2.0 * (qy * v[2] - qz * v[1]);
    let ty = 2.0 * (qz * v[0] - qx * v[2]);
    let tz = 2.0 * (qx * v[1] - qy * v[0]);
    [v[0] + qw * tx + (qy * tz - qz * ty), v[1] + qw * ty + (qz * tx - qx * tz), v[2] + qw * tz + (qx * ty - qy * tx)]
}

/// `v̂ = F̂ l` and the tangent surface mode's `F̂ (l_x, l_y, keep·l_z)` of lane `l`.
#[inline(always)]
fn rest_offsets<const N: usize>(b: &Block<N>, l: usize, keep: R) -> ([R; 3], [R; 3]) {
    let (t, n, o) = (&b.rest_t, &b.rest_n, &b.offset);
    let (tx, ty, tz) = (t[0][l], t[1][l], t[2][l]);
    let (nx, ny, nz) = (n[0][l], n[1][l], n[2][l]);
    let (bx, by, bz) = (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx);
    let (lx, ly, lz) = (o[0][l], o[1][l], o[2][l]);
    let planar = [lx * tx + ly * bx, lx * ty + ly * by, lx * tz + ly * bz];
    let full = [planar[0] + lz * nx, planar[1] + lz * ny, planar[2] + lz * nz];
    let lzs = keep * lz;
    (full, [planar[0] + lzs * nx, planar[1] + lzs * ny, planar[2] + lzs * nz])
}

/// Displacement of one lane from its Laplacian `v`, rotated rest offsets `rv` (3D) and `rvs` (surface share), and
/// input normal `n0`: `τ((1 − β)(v − α rv) + β P(v − α rvs))` with `P` the projection onto the input tangent plane.
#[inline(always)]
fn displacement(p: &Params, v: [R; 3], rv: [R; 3], rvs: [R; 3], n0: [R; 3]) -> [R; 3] {
    let a = p.alpha;
    let d3 = [v[0] - a * rv[0], v[1] - a * rv[1], v[2] - a * rv[2]];
    let ds = [v[0] - a * rvs[0], v[1] - a * rvs[1], v[2] - a * rvs[2]];
    let dn = ds[0] * n0[0] + ds[1] * n0[1] + ds[2] * n0[2];
    let st = [ds[0] - dn * n0[0], ds[1] - dn * n0[1], ds[2] - dn * n0[2]];
    let (c3, cs) = (p.step * (1.0 - p.beta), p.step * p.beta);
    [c3 * d3[0] + cs * st[0], c3 * d3[1] + cs * st[1], c3 * d3[2] + cs * st[2]]
}

/// Input normal of vertex `i` in R (zero when β = 0, which the blend then ignores).
#[inline(always)]
fn input_normal(p: &Params, i: u32) -> [R; 3] {
    if p.beta == 0.0 {
        return [0.0; 3];
    }
    let n = p.input_normals[i as usize];
    [n.x as R, n.y as R, n.z as R]
}

/// Apply the mask and write `y_i = x_i + m_i d_i` for the lanes that took the fast path; hand the others back.
#[inline(always)]
fn write_lanes(
    p: &Params,
    out: &Outputs,
    center: &Lanes<u32>,
    x: &[Lanes<f64>; 3],
    d: &[Lanes<R>; 3],
    ok: &Lanes<bool>,
    tally: &mut Tally,
) {
    let mut m = [1.0f64; LANES];
    if let Some(mask) = p.mask {
        for l in 0..LANES {
            m[l] = mask[center[l] as usize];
        }
    }
    let mut step = [[0.0f64; LANES]; 3];
    let mut longest = tally.max_step2;
    for l in 0..LANES {
        let s: [f64; 3] = std::array::from_fn(|c| d[c][l] as f64 * m[l]);
        let s2 = if ok[l] { s[0] * s[0] + s[1] * s[1] + s[2] * s[2] } else { 0.0 };
        longest = if s2 > longest { s2 } else { longest };
        for c in 0..3 {
            step[c][l] = s[c];
        }
    }
    tally.max_step2 = longest;
    for l in 0..LANES {
        let i = center[l];
        if !ok[l] {
            tally.fallback.push(i);
            continue;
        }
        let y = DVec3::new(x[0][l] + step[0][l], x[1][l] + step[1][l], x[2][l] + step[2][l]);
        // SAFETY: lane `l` of this block is the only writer of vertex `i` in this pass.
        unsafe { out.y.write(i as usize, y) };
    }
}

/// One iteration without rotation smoothing: `R_i = F_i F̂_iᵀ` from the pose frame (or none when α = 0), so
/// `R v̂ = F l` with `l` the rest offset in rest-frame coordinates.
#[inline(always)]
fn direct_block<const N: usize>(b: &Block<N>, p: &Params, out: &Outputs, tally: &mut Tally) {
    let (x, e) = gather(b, p.x);
    let f = frames(&e, &b.weight, p.alpha != 0.0);
    let mut d = [[0.0 as R; LANES]; 3];
    let n0: Lanes<[R; 3]> = std::array::from_fn(|l| input_normal(p, b.center[l]));
    for l in 0..LANES {
        let (lx, ly, lz) = (b.offset[0][l], b.offset[1][l], b.offset[2][l]);
        let planar: [R; 3] = std::array::from_fn(|c| lx * f.t[c][l] + ly * f.b[c][l]);
        let rv: [R; 3] = std::array::from_fn(|c| planar[c] + lz * f.n[c][l]);
        let lzs = p.keep * lz;
        let rvs: [R; 3] = std::array::from_fn(|c| planar[c] + lzs * f.n[c][l]);
        let v = [f.v[0][l], f.v[1][l], f.v[2][l]];
        let dl = displacement(p, v, rv, rvs, n0[l]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
    }
    write_lanes(p, out, &b.center, &x, &d, &f.ok, tally);
}

/// First pass of a smoothed iteration: each lane's rotation `R_i = F_i F̂_iᵀ` (as a quaternion) and Laplacian.
#[inline(always)]
fn state_block<const N: usize>(b: &Block<N>, x: &[DVec3], out: &StateOut, fallback: &mut Vec<u32>) {
    let (_, e) = gather(b, x);
    let f = frames(&e, &b.weight, true);
    let mut q = [[0.0 as R; 4]; LANES];
    for (l, ql) in q.iter_mut().enumerate() {
        let (rt, rn) = (&b.rest_t, &b.rest_n);
        let (tx, ty, tz) = (rt[0][l], rt[1][l], rt[2][l]);
        let (nx, ny, nz) = (rn[0][l], rn[1][l], rn[2][l]);
        let rb = [ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx];
        let (rt, rn) = ([tx, ty, tz], [nx, ny, nz]);
        // Row r of F F̂ᵀ: t_r t̂ᵀ + b_r b̂ᵀ + n_r n̂ᵀ.
        let row =
            |r: usize| -> [R; 3] { std::array::from_fn(|c| f.t[r][l] * rt[c] + f.b[r][l] * rb[c] + f.n[r][l] * rn[c]) };
        *ql = quat_from_rows(row(0), row(1), row(2));
    }
    for l in 0..LANES {
        let i = b.center[l];
        if !f.ok[l] {
            fallback.push(i);
            continue;
        }
        // SAFETY: lane `l` of this block is the only writer of vertex `i` in this pass.
        unsafe {
            out.rotation.write(i as usize, q[l]);
            out.laplacian.write(i as usize, [f.v[0][l], f.v[1][l], f.v[2][l]]);
        }
    }
}

/// Second pass of a smoothed iteration: `R̄_i` = normalised weighted mean of the neighbours' quaternions, signs
/// aligned to `R_i`; `d = v − α R̄ v̂`. Lanes without a rotation of their own go to the exact path.
#[inline(always)]
fn smoothed_block<const N: usize>(b: &Block<N>, p: &Params, state: &State, out: &Outputs, tally: &mut Tally) {
    let x = centers(b, p.x);
    let mut own = [[0.0 as R; LANES]; 4];
    let mut nq = [[[0.0 as R; LANES]; 4]; N];
    let mut v = [[0.0 as R; LANES]; 3];
    for l in 0..LANES {
        let i = b.center[l] as usize;
        let q = state.rotation[i];
        let lap = state.laplacian[i];
        for c in 0..4 {
            own[c][l] = q[c];
        }
        for c in 0..3 {
            v[c][l] = lap[c];
        }
    }
    for k in 0..N {
        for l in 0..LANES {
            // SAFETY: plan indices are < the point count (checked by `relax_planned`), the state's length.
            let qk = unsafe { state.rotation.get_unchecked(b.ring[k][l] as usize) };
            for c in 0..4 {
                nq[k][c][l] = qk[c];
            }
        }
    }
    let n0: Lanes<[R; 3]> = std::array::from_fn(|l| input_normal(p, b.center[l]));
    let mut d = [[0.0 as R; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let o = [own[0][l], own[1][l], own[2][l], own[3][l]];
        let mut sum = [0.0 as R; 4];
        for k in 0..N {
            let qk = [nq[k][0][l], nq[k][1][l], nq[k][2][l], nq[k][3][l]];
            let dot = qk[0] * o[0] + qk[1] * o[1] + qk[2] * o[2] + qk[3] * o[3];
            let w = if dot < 0.0 { -b.weight[k][l] } else { b.weight[k][l] };
            for c in 0..4 {
                sum[c] += w * qk[c];
            }
        }
        let len2 = sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2] + sum[3] * sum[3];
        let own2 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3];
        let use_sum = len2 > 1e-12;
        let inv = 1.0 / len2.sqrt();
        let r: [R; 4] = std::array::from_fn(|c| if use_sum { sum[c] * inv } else { o[c] });
        let (vh, vhs) = rest_offsets(b, l, p.keep);
        let rv = rotate(r, vh);
        let rvs = rotate(r, vhs);
        let dl = displacement(p, [v[0][l], v[1][l], v[2][l]], rv, rvs, n0[l]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
        ok[l] = own2 > 0.0;
    }
    write_lanes(p, out, &b.center, &x, &d, &ok, tally);
}

/// Entry points, one per kernel, generic over the valence and compiled per CPU feature level.
macro_rules! entry {
    ($name:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        #[multiversion(targets(
            "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
            "x86_64+avx2+fma",
            "aarch64+neon"
        ))]
        pub(crate) fn $name<const N: usize>(blocks: &[Block<N>], $($arg: $ty),*) {
            for b in blocks {
                $body(b, $($arg),*);
            }
        }
    };
}

entry!(direct_blocks, direct_block, (p: &Params, out: &Outputs, tally: &mut Tally));
entry!(state_blocks, state_block, (x: &[DVec3], out: &StateOut, fallback: &mut Vec<u32>));
entry!(smoothed_blocks, smoothed_block, (p: &Params, state: &State, out: &Outputs, tally: &mut Tally));

/// The instruction set the block kernels run with on this CPU (what the run-time dispatch picks).
pub fn simd_level() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return "avx2+fma";
        }
    }
    #[cfg(target_arch = "aarch64")]
    {
        if std::arch::is_aarch64_feature_detected!("neon") {
            return "neon";
        }
    }
    "portable"
}
