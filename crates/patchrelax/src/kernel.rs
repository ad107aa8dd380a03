//! Block kernels of one iteration (docs/method.md §5–§6, the §13 rotation smoothing, the tangent surface mode and
//! the spoke transfer of `stabilise::spokes`): the same per-vertex formulas as the reference code, evaluated on
//! [`LANES`] vertices of one valence at a time.
//!
//! Positions are f64 and so is the star arithmetic (`Real`; the §10 invariants are tested to 1e-13, which f32 cannot
//! meet): Laplacian `v = Σ w e`, wedge normal, anchor frame, `R = F F̂ᵀ` and its quaternion, the smoothed rotation,
//! the rotated rest offset, with fused multiply-adds. Every lane loop is straight-line code (selects, no branches)
//! over structure-of-arrays data, so the compiler vectorises it across the lanes; each entry point is compiled for
//! AVX-512 and AVX2+FMA (x86-64) and NEON (aarch64) and picked at run time ([`simd_level`]). CPUs without fused
//! multiply-add run the reference loop instead.
//!
//! A lane whose star is near a degenerate case (a spoke shorter than [`SPOKE_MARGIN`] × the longest, a wedge normal
//! or anchor tangent that small) is reported back and recomputed by the exact reference code, so the fast path only
//! decides cases that the reference decides the same way with a wide margin.

// Lane loops index several structure-of-arrays at once (`[component][lane]`); casts to and from `Real` are kept so
// the precision alias can be changed in one place.
#![allow(clippy::needless_range_loop, clippy::unnecessary_cast)]

use crate::plan::{Block, FitBlock, LANES, Real};
use glam::DVec3;
use multiversion::multiversion;

/// Fast-path spoke test: every spoke's length is above this fraction of the longest (the reference degeneracy
/// threshold A26 is 1e-6 of the mean, so this is far inside it).
pub(crate) const SPOKE_MARGIN: Real = 1e-3;
/// Fast-path normal test: `‖Σ e_k × e_{k+1}‖` above this fraction of the longest spoke squared.
pub(crate) const NORMAL_MARGIN: Real = 1e-2;
/// Fast-path tangent test: the anchor spoke's tangential part above this fraction of the longest spoke.
pub(crate) const TANGENT_MARGIN: Real = 1e-2;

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

impl<const K: usize> Scatter<[Real; K]> {
    /// The entries at `ids` (what this pass's task wrote there in an earlier pass) as `[component][lane]`.
    ///
    /// # Safety
    /// As [`Scatter::write_rows`]: no other task writes or reads these entries during this pass.
    #[inline(always)]
    pub unsafe fn read_rows(self, ids: &Lanes<u32>) -> [Lanes<Real>; K] {
        let mut rows = [[0.0 as Real; K]; LANES];
        for l in 0..LANES {
            debug_assert!((ids[l] as usize) < self.len);
            // SAFETY: in bounds and exclusive by the caller's contract.
            rows[l] = unsafe { self.ptr.add(ids[l] as usize).read() };
        }
        transpose(&rows)
    }

    /// Write entry `ids[l]` = `v[·][l]` for every lane, one whole entry per store.
    ///
    /// # Safety
    /// As [`Scatter::write`] for every id (plan indices, checked by `relax_planned`).
    #[inline(always)]
    pub unsafe fn write_rows(self, ids: &Lanes<u32>, v: &[Lanes<Real>; K]) {
        for l in 0..LANES {
            debug_assert!((ids[l] as usize) < self.len);
            let mut row = [0.0 as Real; K];
            for c in 0..K {
                row[c] = v[c][l];
            }
            // SAFETY: by the caller's contract.
            unsafe { self.ptr.add(ids[l] as usize).write(row) };
        }
    }
}

/// `[component][lane]` of per-lane rows.
#[inline(always)]
fn transpose<const K: usize>(rows: &Lanes<[Real; K]>) -> [Lanes<Real>; K] {
    let mut out = [[0.0 as Real; LANES]; K];
    for c in 0..K {
        for l in 0..LANES {
            out[c][l] = rows[l][c];
        }
    }
    out
}

/// The entries of `data` at `ids` as `[component][lane]`: one whole-entry load per lane, transposed in registers
/// (cheaper than a gather per component where gathers are slow, as on AMD Zen: measured on the 100k limb, the
/// defaults' iteration −20 %).
///
/// # Safety
/// Every id is below `data.len()` (plan indices, checked by `relax_planned`).
#[inline(always)]
unsafe fn rows_at<const K: usize>(data: &[[Real; K]], ids: &Lanes<u32>) -> [Lanes<Real>; K] {
    let mut rows = [[0.0 as Real; K]; LANES];
    for l in 0..LANES {
        debug_assert!((ids[l] as usize) < data.len());
        // SAFETY: by the caller's contract.
        rows[l] = unsafe { *data.get_unchecked(ids[l] as usize) };
    }
    transpose(&rows)
}

/// Flat coordinates as points (`[x, y, z]` each).
#[inline(always)]
fn as_points(x: &[f64]) -> &[[f64; 3]] {
    debug_assert!(x.len().is_multiple_of(3));
    // SAFETY: `[f64; 3]` has the layout of three contiguous f64; `x.len() / 3` whole points.
    unsafe { std::slice::from_raw_parts(x.as_ptr().cast::<[f64; 3]>(), x.len() / 3) }
}

impl Scatter<DVec3> {
    /// Write point `i` (one whole point per store).
    ///
    /// # Safety
    /// As [`Scatter::write`]; `i` below the length (plan indices, checked by `relax_planned`).
    #[inline(always)]
    pub unsafe fn write_point(self, i: u32, value: [f64; 3]) {
        debug_assert!((i as usize) < self.len);
        // SAFETY: `DVec3` is `repr(C)` of three f64; in bounds by the caller's contract.
        unsafe { self.ptr.cast::<[f64; 3]>().add(i as usize).write(value) }
    }
}

/// Per-pass constants of the update.
#[derive(Clone, Copy)]
pub(crate) struct Params<'a> {
    /// Current points as flat coordinates (Jacobi: read only; see [`flat`]).
    pub x: &'a [f64],
    /// Input-pose unit normals for the tangent surface mode (empty when β = 0).
    pub input_normals: &'a [DVec3],
    /// Per-vertex mask (`None` = all ones).
    pub mask: Option<&'a [f64]>,
    pub alpha: Real,
    pub step: Real,
    /// Surface blend β (0: 3D only).
    pub beta: Real,
    /// Share `1 − β^k` of the rest offset's normal part that the tangent surface step transfers.
    pub keep: Real,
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
    pub rotation: Scatter<[Real; 4]>,
    pub laplacian: Scatter<[Real; 3]>,
}

/// Read access to the first pass's state.
#[derive(Clone, Copy)]
pub(crate) struct State<'a> {
    pub rotation: &'a [[Real; 4]],
    pub laplacian: &'a [[Real; 3]],
}

/// Longest step of a pass per lane (squared, f64) and the lanes sent to the exact path.
#[derive(Default)]
pub(crate) struct Tally {
    pub longest: Lanes<f64>,
    pub fallback: Vec<u32>,
}

impl Tally {
    /// Longest squared step over all lanes.
    pub fn max_step2(&self) -> f64 {
        self.longest.iter().copied().fold(0.0, f64::max)
    }
}

/// The coordinates of `points` as one flat `[x0, y0, z0, x1, …]` slice (`DVec3` is `repr(C)` of three f64), so lane
/// loops can gather each coordinate with one index computation.
#[inline(always)]
pub(crate) fn flat(points: &[DVec3]) -> &[f64] {
    // SAFETY: `DVec3` is `#[repr(C)] { x: f64, y: f64, z: f64 }` without padding: 3 × len contiguous f64.
    unsafe { std::slice::from_raw_parts(points.as_ptr().cast::<f64>(), 3 * points.len()) }
}

/// Positions of a block's centres, `[component][lane]`.
#[inline(always)]
fn centers<const N: usize>(b: &Block<N>, x: &[f64]) -> [Lanes<f64>; 3] {
    // SAFETY: plan indices are below the point count (checked by `relax_planned`).
    unsafe { rows_at(as_points(x), &b.center) }
}

/// Spokes of a block: centres in f64 and `e[k][component][lane]` in the kernels' precision.
#[inline(always)]
fn gather<const N: usize>(b: &Block<N>, x: &[f64]) -> ([Lanes<f64>; 3], [[Lanes<Real>; 3]; N]) {
    let c = centers(b, x);
    let mut e = [[[0.0 as Real; LANES]; 3]; N];
    for k in 0..N {
        // SAFETY: as in `centers`.
        let p = unsafe { rows_at(as_points(x), &b.ring[k]) };
        for d in 0..3 {
            for l in 0..LANES {
                e[k][d][l] = (p[d][l] - c[d][l]) as Real;
            }
        }
    }
    (c, e)
}

/// Laplacian, pose frame and fast-path flag of one lane.
struct LaneFrame {
    v: [Real; 3],
    t: [Real; 3],
    b: [Real; 3],
    n: [Real; 3],
    ok: bool,
    /// The frame is valid (else `t`, `b`, `n` may be NaN; only reachable on the fast path with α = 0).
    frame_ok: bool,
}

/// `1/√x` to full precision without an f64 square root or division (their vector throughput is the kernels'
/// limit): a single-precision estimate refined by two Newton steps `y ← y (3 − x y²)/2` (relative error
/// ~1e-7 → ~1e-14 → round-off). Not finite for `x = 0`, denormal or beyond the f32 range; the callers' fast-path
/// tests reject such lanes.
#[inline(always)]
fn rsqrt(x: Real) -> Real {
    let y = (1.0f32 / (x as f32).sqrt()) as Real;
    let y = y * (1.5 - 0.5 * x * y * y);
    y * (1.5 - 0.5 * x * y * y)
}

/// `1/x` to full precision without an f64 division: an f32 estimate refined by two Newton steps `y ← y (2 − x y)`.
/// Same range limits as [`rsqrt`].
#[inline(always)]
fn recip(x: Real) -> Real {
    let y = (1.0f32 / x as f32) as Real;
    let y = y * (2.0 - x * y);
    y * (2.0 - x * y)
}

/// `a b + c` fused (one rounding). The block kernels run only where the CPU has fused multiply-add (x86-64 with
/// FMA, aarch64: [`has_fma`]); elsewhere the reference loop runs, so the portable build never calls a software fma.
#[inline(always)]
fn mad(a: Real, b: Real, c: Real) -> Real {
    a.mul_add(b, c)
}

/// `a·b` of two 3-vectors, fused.
#[inline(always)]
fn dot3(a: [Real; 3], b: [Real; 3]) -> Real {
    mad(a[0], b[0], mad(a[1], b[1], a[2] * b[2]))
}

/// `a × b`, fused.
#[inline(always)]
fn cross3(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [mad(a[1], b[2], -(a[2] * b[1])), mad(a[2], b[0], -(a[0] * b[2])), mad(a[0], b[1], -(a[1] * b[0]))]
}

/// True when this CPU has fused multiply-add, which the block kernels need to be fast.
pub(crate) fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(target_arch = "aarch64")]
    {
        true
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    {
        false
    }
}

#[inline(always)]
fn min(a: Real, b: Real) -> Real {
    if a < b { a } else { b }
}

#[inline(always)]
fn max(a: Real, b: Real) -> Real {
    if a > b { a } else { b }
}

/// §5/§6 on lane `l`: `v = Σ w e`, `n = normalize(Σ e_k × e_{k+1})`, `t` = the anchor spoke (ring position 0)
/// projected and normalised, `b = n × t`; `ok` when the star is far from every degenerate case (with
/// `need_frame = false`, as for α = 0, only the spokes are tested).
#[inline(always)]
fn lane_frame<const N: usize>(
    e: &[[Lanes<Real>; 3]; N],
    w: &[Lanes<Real>; N],
    l: usize,
    need_frame: bool,
) -> LaneFrame {
    let (mut min2, mut max2) = (Real::INFINITY, 0.0 as Real);
    let (mut vx, mut vy, mut vz) = (0.0 as Real, 0.0 as Real, 0.0 as Real);
    let (mut nx, mut ny, mut nz) = (0.0 as Real, 0.0 as Real, 0.0 as Real);
    for k in 0..N {
        let a = [e[k][0][l], e[k][1][l], e[k][2][l]];
        let s = dot3(a, a);
        min2 = min(min2, s);
        max2 = max(max2, s);
        let wk = w[k][l];
        vx = mad(wk, a[0], vx);
        vy = mad(wk, a[1], vy);
        vz = mad(wk, a[2], vz);
        let k1 = if k + 1 == N { 0 } else { k + 1 };
        let (bx, by, bz) = (e[k1][0][l], e[k1][1][l], e[k1][2][l]);
        nx = mad(a[1], bz, mad(-a[2], by, nx));
        ny = mad(a[2], bx, mad(-a[0], bz, ny));
        nz = mad(a[0], by, mad(-a[1], bx, nz));
    }
    let n2 = dot3([nx, ny, nz], [nx, ny, nz]);
    let inv_n = rsqrt(n2);
    let (nx, ny, nz) = (nx * inv_n, ny * inv_n, nz * inv_n);
    let (ax, ay, az) = (e[0][0][l], e[0][1][l], e[0][2][l]);
    let d = dot3([ax, ay, az], [nx, ny, nz]);
    let (tx, ty, tz) = (mad(-d, nx, ax), mad(-d, ny, ay), mad(-d, nz, az));
    let t2 = dot3([tx, ty, tz], [tx, ty, tz]);
    let inv_t = rsqrt(t2);
    let (tx, ty, tz) = (tx * inv_t, ty * inv_t, tz * inv_t);
    // The f32 estimate in `rsqrt` bounds the scale: squared spoke lengths within [1e-18, 1e18].
    let spokes_ok = min2 > SPOKE_MARGIN * SPOKE_MARGIN * max2 && max2 < 1e18 && min2 > 1e-18;
    let frame_ok = n2 > NORMAL_MARGIN * NORMAL_MARGIN * max2 * max2 && t2 > TANGENT_MARGIN * TANGENT_MARGIN * max2;
    LaneFrame {
        v: [vx, vy, vz],
        t: [tx, ty, tz],
        b: cross3([nx, ny, nz], [tx, ty, tz]),
        n: [nx, ny, nz],
        ok: spokes_ok & (frame_ok | !need_frame),
        frame_ok,
    }
}

/// Unit quaternion `[x, y, z, w]` of the rotation matrix with rows `r0, r1, r2` (Shepperd's method: the largest of
/// the four diagonal combinations is the square root, written with selects instead of branches).
#[inline(always)]
fn quat_from_rows(r0: [Real; 3], r1: [Real; 3], r2: [Real; 3]) -> [Real; 4] {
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
    // s = 2√r with r = 1 + the chosen diagonal combination (≥ 1 for a rotation): 1/s = ½ r^(−½), s/4 = ½ r r^(−½).
    let r = 1.0 + sa * m00 + sb * m11 + sc * m22;
    let root_inv = rsqrt(r);
    let inv = 0.5 * root_inv;
    let big = 0.5 * r * root_inv;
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
fn rotate(q: [Real; 4], v: [Real; 3]) -> [Real; 3] {
    let (u, qw) = ([q[0], q[1], q[2]], q[3]);
    // t = 2 q⃗ × v; v' = v + w t + q⃗ × t
    let t = cross3(u, v).map(|c| 2.0 * c);
    let ut = cross3(u, t);
    [mad(qw, t[0], v[0] + ut[0]), mad(qw, t[1], v[1] + ut[1]), mad(qw, t[2], v[2] + ut[2])]
}

/// `v̂ = F̂ l` and the tangent surface mode's `F̂ (l_x, l_y, keep·l_z)` of lane `l`.
#[inline(always)]
fn rest_offsets<const N: usize>(b: &Block<N>, l: usize, keep: Real) -> ([Real; 3], [Real; 3]) {
    let (t, n, o) = (&b.rest_t, &b.rest_n, &b.offset);
    let (tx, ty, tz) = (t[0][l], t[1][l], t[2][l]);
    let (nx, ny, nz) = (n[0][l], n[1][l], n[2][l]);
    let [bx, by, bz] = cross3([nx, ny, nz], [tx, ty, tz]);
    let (lx, ly, lz) = (o[0][l], o[1][l], o[2][l]);
    let planar = [mad(lx, tx, ly * bx), mad(lx, ty, ly * by), mad(lx, tz, ly * bz)];
    let full = [mad(lz, nx, planar[0]), mad(lz, ny, planar[1]), mad(lz, nz, planar[2])];
    let lzs = keep * lz;
    (full, [mad(lzs, nx, planar[0]), mad(lzs, ny, planar[1]), mad(lzs, nz, planar[2])])
}

/// Displacement of one lane from its Laplacian `v`, rotated rest offsets `rv` (3D) and `rvs` (surface share), and
/// input normal `n0`: `τ((1 − β)(v − α rv) + β P(v − α rvs))` with `P` the projection onto the input tangent plane.
#[inline(always)]
fn displacement(p: &Params, v: [Real; 3], rv: [Real; 3], rvs: [Real; 3], n0: [Real; 3]) -> [Real; 3] {
    let a = p.alpha;
    let d3: [Real; 3] = std::array::from_fn(|c| mad(-a, rv[c], v[c]));
    let ds: [Real; 3] = std::array::from_fn(|c| mad(-a, rvs[c], v[c]));
    let dn = dot3(ds, n0);
    let st: [Real; 3] = std::array::from_fn(|c| mad(-dn, n0[c], ds[c]));
    let (c3, cs) = (p.step * (1.0 - p.beta), p.step * p.beta);
    std::array::from_fn(|c| mad(c3, d3[c], cs * st[c]))
}

/// Apply the mask and write `y_i = x_i + m_i d_i`. Every lane is written; lanes that did not take the fast path
/// are handed back and overwritten by the exact path later in the same task.
#[inline(always)]
fn write_lanes(
    p: &Params,
    out: &Outputs,
    center: &Lanes<u32>,
    x: &[Lanes<f64>; 3],
    d: &[Lanes<Real>; 3],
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
    for c in 0..3 {
        for l in 0..LANES {
            step[c][l] = d[c][l] as f64 * m[l];
        }
    }
    for l in 0..LANES {
        let s2 = step[0][l] * step[0][l] + step[1][l] * step[1][l] + step[2][l] * step[2][l];
        let s2 = if ok[l] { s2 } else { 0.0 };
        tally.longest[l] = if s2 > tally.longest[l] { s2 } else { tally.longest[l] };
    }
    for l in 0..LANES {
        let y = [x[0][l] + step[0][l], x[1][l] + step[1][l], x[2][l] + step[2][l]];
        // SAFETY: lane `l` of this block is the only writer of vertex `center[l]` in this pass (an exact-path
        // overwrite happens later in the same task).
        unsafe { out.y.write_point(center[l], y) };
    }
    for l in 0..LANES {
        if !ok[l] {
            tally.fallback.push(center[l]);
        }
    }
}

/// One iteration without rotation smoothing: `R_i = F_i F̂_iᵀ` from the pose frame (or none when α = 0), so
/// `R v̂ = F l` with `l` the rest offset in rest-frame coordinates.
#[inline(always)]
fn direct_block<const N: usize>(b: &Block<N>, p: &Params, out: &Outputs, tally: &mut Tally) {
    let (x, e) = gather(b, p.x);
    let n0 = input_normals(b, p);
    let mut d = [[0.0 as Real; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let f = lane_frame(&e, &b.weight, l, p.alpha != 0.0);
        let (lx, ly, lz) = (b.offset[0][l], b.offset[1][l], b.offset[2][l]);
        let planar: [Real; 3] = std::array::from_fn(|c| lx * f.t[c] + ly * f.b[c]);
        let rv: [Real; 3] = std::array::from_fn(|c| if f.frame_ok { planar[c] + lz * f.n[c] } else { 0.0 });
        let lzs = p.keep * lz;
        let rvs: [Real; 3] = std::array::from_fn(|c| if f.frame_ok { planar[c] + lzs * f.n[c] } else { 0.0 });
        let dl = displacement(p, f.v, rv, rvs, [n0[0][l], n0[1][l], n0[2][l]]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
        ok[l] = f.ok;
    }
    write_lanes(p, out, &b.center, &x, &d, &ok, tally);
}

/// Input normals of a block's centres, `[component][lane]` (zero when β = 0: the blend then ignores them).
#[inline(always)]
fn input_normals<const N: usize>(b: &Block<N>, p: &Params) -> [Lanes<Real>; 3] {
    let mut n0 = [[0.0 as Real; LANES]; 3];
    if p.beta != 0.0 {
        for l in 0..LANES {
            let n = p.input_normals[b.center[l] as usize];
            n0[0][l] = n.x as Real;
            n0[1][l] = n.y as Real;
            n0[2][l] = n.z as Real;
        }
    }
    n0
}

/// First pass of a smoothed iteration: each lane's rotation `R_i = F_i F̂_iᵀ` (as a quaternion) and Laplacian.
#[inline(always)]
fn state_block<const N: usize>(b: &Block<N>, x: &[f64], out: &StateOut, fallback: &mut Vec<u32>) {
    let (_, e) = gather(b, x);
    let mut q = [[0.0 as Real; LANES]; 4];
    let mut v = [[0.0 as Real; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let f = lane_frame(&e, &b.weight, l, true);
        let (rt, rn) = (&b.rest_t, &b.rest_n);
        let (tx, ty, tz) = (rt[0][l], rt[1][l], rt[2][l]);
        let (nx, ny, nz) = (rn[0][l], rn[1][l], rn[2][l]);
        let rb = [ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx];
        let (rt, rn) = ([tx, ty, tz], [nx, ny, nz]);
        // Row r of F F̂ᵀ: t_r t̂ᵀ + b_r b̂ᵀ + n_r n̂ᵀ.
        let row =
            |r: usize| -> [Real; 3] { std::array::from_fn(|c| mad(f.t[r], rt[c], mad(f.b[r], rb[c], f.n[r] * rn[c]))) };
        let ql = quat_from_rows(row(0), row(1), row(2));
        for c in 0..4 {
            q[c][l] = ql[c];
        }
        for c in 0..3 {
            v[c][l] = f.v[c];
        }
        ok[l] = f.ok;
    }
    store_state(b, out, &q, &v, &ok, fallback);
}

/// Write a block's rotations and Laplacians. Every lane is written; lanes handed back (`!ok`) are overwritten by the
/// exact path later in the same task.
#[inline(always)]
fn store_state<const N: usize>(
    b: &Block<N>,
    out: &StateOut,
    q: &[Lanes<Real>; 4],
    v: &[Lanes<Real>; 3],
    ok: &Lanes<bool>,
    fallback: &mut Vec<u32>,
) {
    // SAFETY: lane `l` of this block is the only writer of vertex `center[l]` in this pass.
    unsafe {
        out.rotation.write_rows(&b.center, q);
        out.laplacian.write_rows(&b.center, v);
    }
    for l in 0..LANES {
        if !ok[l] {
            fallback.push(b.center[l]);
        }
    }
}

/// Second pass of a smoothed iteration: `Real̄_i` = normalised weighted mean of the neighbours' quaternions, signs
/// aligned to `R_i`; `d = v − α Real̄ v̂`. Lanes without a rotation of their own go to the exact path.
#[inline(always)]
fn smoothed_block<const N: usize>(b: &Block<N>, p: &Params, state: &State, out: &Outputs, tally: &mut Tally) {
    let x = centers(b, p.x);
    // SAFETY (all reads below): plan indices are below the point count, the state's length (`relax_planned`).
    let own = unsafe { rows_at(state.rotation, &b.center) };
    let v = unsafe { rows_at(state.laplacian, &b.center) };
    let nq = unsafe { ring_quats(state.rotation, b) };
    let n0 = input_normals(b, p);
    let mut d = [[0.0 as Real; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let o = [own[0][l], own[1][l], own[2][l], own[3][l]];
        let mut sum = [0.0 as Real; 4];
        for k in 0..N {
            let qk = [nq[k][0][l], nq[k][1][l], nq[k][2][l], nq[k][3][l]];
            let dot = mad(qk[0], o[0], mad(qk[1], o[1], mad(qk[2], o[2], qk[3] * o[3])));
            let w = if dot < 0.0 { -b.weight[k][l] } else { b.weight[k][l] };
            for c in 0..4 {
                sum[c] = mad(w, qk[c], sum[c]);
            }
        }
        let len2 = mad(sum[0], sum[0], mad(sum[1], sum[1], mad(sum[2], sum[2], sum[3] * sum[3])));
        let own2 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3];
        let use_sum = len2 > 1e-12;
        let inv = rsqrt(len2);
        let r: [Real; 4] = std::array::from_fn(|c| if use_sum { sum[c] * inv } else { o[c] });
        let (vh, vhs) = rest_offsets(b, l, p.keep);
        let rv = rotate(r, vh);
        let rvs = rotate(r, vhs);
        let dl = displacement(p, [v[0][l], v[1][l], v[2][l]], rv, rvs, [n0[0][l], n0[1][l], n0[2][l]]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
        ok[l] = own2 > 0.0;
    }
    write_lanes(p, out, &b.center, &x, &d, &ok, tally);
}

/// A lane's Newton iteration stops once a step changes `X` by less than this, squared (the reference stops at 1e-14).
/// The iteration converges quadratically, so the step after a change of 1e-8 changes `X` by ~1e-16 — the same
/// polar factor to round-off, one step earlier than the reference.
const STOP_CHANGE2: Real = 1e-16;

/// The `fit` rotation's covariance of every lane (§5): `C = Σ e_k ê_kᵀ + ℓ̂² n n̂ᵀ`, as `[row][col][lane]`.
#[inline(always)]
fn covariance<const N: usize>(
    e: &[[Lanes<Real>; 3]; N],
    fb: &FitBlock<N>,
    n: &[Lanes<Real>; 3],
    rest_n: &[Lanes<Real>; 3],
) -> [[Lanes<Real>; 3]; 3] {
    let mut c = [[[0.0 as Real; LANES]; 3]; 3];
    for l in 0..LANES {
        for i in 0..3 {
            for j in 0..3 {
                let mut sum = fb.length2[l] * n[i][l] * rest_n[j][l];
                for k in 0..N {
                    sum = mad(e[k][i][l], fb.spoke[k][j][l], sum);
                }
                c[i][j][l] = sum;
            }
        }
    }
    c
}

/// Lanes whose covariance the fast path may fit (`ok`), and `1/‖C‖_F`: the reference takes Horn's method instead
/// where det C ≤ 1e-9 ‖C‖³ (those lanes go to the exact path); `rsqrt`'s f32 estimate bounds the scale (squared norms
/// within the f32 range, see `lane_frame`).
#[inline(always)]
fn covariance_ok(c: &[[Lanes<Real>; 3]; 3]) -> (Lanes<bool>, Lanes<Real>) {
    let mut ok = [false; LANES];
    let mut inv_scale = [0.0 as Real; LANES];
    for l in 0..LANES {
        let m: [[Real; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| c[i][j][l]));
        let mut scale2 = 0.0 as Real;
        for i in 0..3 {
            for j in 0..3 {
                scale2 += m[i][j] * m[i][j];
            }
        }
        let inv = rsqrt(scale2);
        let scale = scale2 * inv;
        ok[l] = scale2 > 1e-30 && scale2 < 1e30 && det3(&m) > 1e-9 * scale * scale * scale;
        inv_scale[l] = inv;
    }
    (ok, inv_scale)
}

/// The `fit` rotation of every lane from scratch, as `[row][col][lane]`: the reference's method lane by lane, the
/// orthogonal polar factor of `C` by Higham's scaled Newton iteration `X ← ½(γX + X⁻ᵀ/γ)` from `X = C/‖C‖`, each lane
/// stopping when a step changes `X` by less than 1e-8 ([`STOP_CHANGE2`]). Lanes not `ok` on entry are skipped; on
/// return `ok` also requires convergence within 30 steps (as the reference, which takes Horn's method otherwise).
#[inline(always)]
fn polar_cold(
    c: &[[Lanes<Real>; 3]; 3],
    ok: &Lanes<bool>,
    inv_scale: &Lanes<Real>,
) -> ([[Lanes<Real>; 3]; 3], Lanes<bool>) {
    let mut x = [[[0.0 as Real; LANES]; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for l in 0..LANES {
                x[i][j][l] = c[i][j][l] * inv_scale[l];
            }
        }
    }
    let mut done = ok.map(|o| !o);
    for _ in 0..30 {
        for l in 0..LANES {
            let m: [[Real; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| x[i][j][l]));
            // X⁻ᵀ = cof(X) / det X.
            let cof = cofactors(&m);
            let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
            let inv_det = recip(det);
            let (mut f_cof, mut f_x) = (0.0 as Real, 0.0 as Real);
            for i in 0..3 {
                for j in 0..3 {
                    f_cof = mad(cof[i][j], cof[i][j], f_cof);
                    f_x = mad(m[i][j], m[i][j], f_x);
                }
            }
            // γ = (‖X⁻ᵀ‖/‖X‖)^½ = r^¼ with r = ‖cof‖² / (det² ‖X‖²); without f64 square roots or divisions:
            // y = r^(−½), γ = y^(−½), 1/γ = γ y.
            let r = f_cof * inv_det * inv_det * recip(f_x);
            let y = rsqrt(r);
            let gamma = rsqrt(y);
            let (half_g, half_inv_g) = (0.5 * gamma, 0.5 * gamma * y * inv_det);
            let mut change = 0.0 as Real;
            let keep = done[l];
            for i in 0..3 {
                for j in 0..3 {
                    let next = mad(half_g, m[i][j], half_inv_g * cof[i][j]);
                    let dv = next - m[i][j];
                    change = mad(dv, dv, change);
                    x[i][j][l] = if keep { m[i][j] } else { next };
                }
            }
            done[l] = keep | (change < STOP_CHANGE2);
        }
        if done.iter().all(|&d| d) {
            break;
        }
    }
    (x, std::array::from_fn(|l| ok[l] & done[l]))
}

/// Newton steps of the warm start ([`polar_warm`]) before a lane counts as not converging.
const WARM_STEPS: usize = 8;

/// The `fit` rotation of every lane from a start near it (the same star's rotation of the previous iteration, unit
/// quaternions `[x, y, z, w]` as `[component][lane]`): Newton's method for the maximum of `tr(Rᵀ C)` over rotations,
/// whose maximiser is the orthogonal polar factor of `C` (det C > 0), the same rotation [`polar_cold`] computes.
/// With `M = R₀ᵀ C = S + [a]×` (`S` symmetric), the step `R ← R₀ exp([ω]×)` solves `(tr S · I − S) ω = 2a`; it
/// converges quadratically, so from the last iteration's rotation it needs fewer steps than the polar iteration from
/// `C/‖C‖` (6–8). A lane stops when a step turns `R` by less than the polar iteration's threshold
/// (`‖ΔR‖²_F ≈ 2|ω|² < `[`STOP_CHANGE2`]). The Hessian `tr S · I − S` is positive definite only near the maximum
/// (at the other critical points of `tr(Rᵀ C)` it is indefinite), so a lane counts as converged (`done`) only when it
/// was at every step: a lane whose start is too far, or that does not settle in [`WARM_STEPS`], is not `done` and
/// the caller falls back to [`polar_cold`]. Lanes not `ok` on entry, or without a start (zero), are not `done`.
#[inline(always)]
fn polar_warm(
    c: &[[Lanes<Real>; 3]; 3],
    ok: &Lanes<bool>,
    start: &[Lanes<Real>; 4],
) -> ([Lanes<Real>; 4], Lanes<bool>) {
    let mut q = *start;
    // `stop`: the lane needs no more steps (converged, or given up: not `ok`, no start, or its Hessian indefinite).
    let mut stop = [false; LANES];
    let mut good = [false; LANES];
    for l in 0..LANES {
        let has = dot4(lane_quat(start, l), lane_quat(start, l)) > 0.5;
        good[l] = ok[l] & has;
        stop[l] = !good[l];
    }
    let mut converged = [false; LANES];
    for _ in 0..WARM_STEPS {
        for l in 0..LANES {
            let (x, y, z, w) = (q[0][l], q[1][l], q[2][l], q[3][l]);
            // R₀ from q (unit).
            let (x2, y2, z2) = (x + x, y + y, z + z);
            let (xx, yy, zz) = (x * x2, y * y2, z * z2);
            let (xy, xz, yz) = (x * y2, x * z2, y * z2);
            let (wx, wy, wz) = (w * x2, w * y2, w * z2);
            let r = [
                [1.0 - (yy + zz), xy - wz, xz + wy],
                [xy + wz, 1.0 - (xx + zz), yz - wx],
                [xz - wy, yz + wx, 1.0 - (xx + yy)],
            ];
            // M = R₀ᵀ C.
            let m: [[Real; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|j| mad(r[0][i], c[0][j][l], mad(r[1][i], c[1][j][l], r[2][i] * c[2][j][l])))
            });
            let tr = m[0][0] + m[1][1] + m[2][2];
            // H = tr S · I − S, g = 2a.
            let (h00, h11, h22) = (tr - m[0][0], tr - m[1][1], tr - m[2][2]);
            let (h01, h02, h12) = (-0.5 * (m[0][1] + m[1][0]), -0.5 * (m[0][2] + m[2][0]), -0.5 * (m[1][2] + m[2][1]));
            let g = [m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]];
            // ω = H⁻¹ g by the adjugate of the symmetric H.
            let a00 = mad(h11, h22, -(h12 * h12));
            let a01 = mad(h02, h12, -(h01 * h22));
            let a02 = mad(h01, h12, -(h02 * h11));
            let a11 = mad(h00, h22, -(h02 * h02));
            let a12 = mad(h01, h02, -(h00 * h12));
            let a22 = mad(h00, h11, -(h01 * h01));
            let det = mad(h00, a00, mad(h01, a01, h02 * a02));
            // Positive definite: leading minors h00, a22 (= h00 h11 − h01²) and det positive, relative to ‖C‖.
            let pd = h00 > 0.0 && a22 > 0.0 && det > 0.0;
            let inv_det = recip(det);
            let omega = [
                mad(a00, g[0], mad(a01, g[1], a02 * g[2])) * inv_det,
                mad(a01, g[0], mad(a11, g[1], a12 * g[2])) * inv_det,
                mad(a02, g[0], mad(a12, g[1], a22 * g[2])) * inv_det,
            ];
            // q ← q ⊗ (ω/2, 1), normalised: a turn by 2 atan(|ω|/2) ≈ |ω| about ω.
            let v = [0.5 * omega[0], 0.5 * omega[1], 0.5 * omega[2]];
            let nx = mad(w, v[0], x + mad(y, v[2], -(z * v[1])));
            let ny = mad(w, v[1], y + mad(z, v[0], -(x * v[2])));
            let nz = mad(w, v[2], z + mad(x, v[1], -(y * v[0])));
            let nw = w - dot3([x, y, z], v);
            let inv = rsqrt(dot4([nx, ny, nz, nw], [nx, ny, nz, nw]));
            let turn2 = 2.0 * dot3(omega, omega);
            let keep = stop[l];
            let next = [nx * inv, ny * inv, nz * inv, nw * inv];
            for k in 0..4 {
                q[k][l] = if keep { q[k][l] } else { next[k] };
            }
            good[l] &= keep | pd;
            converged[l] |= !keep & pd & (turn2 < STOP_CHANGE2);
            stop[l] = keep | !pd | (turn2 < STOP_CHANGE2);
        }
        if stop.iter().all(|&s| s) {
            break;
        }
    }
    (q, std::array::from_fn(|l| good[l] & converged[l]))
}

#[inline(always)]
fn det3(m: &[[Real; 3]; 3]) -> Real {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Cofactor matrix (`cof[i][j]` = signed minor of entry `(i, j)`), so `X⁻ᵀ = cof / det X`.
#[inline(always)]
fn cofactors(m: &[[Real; 3]; 3]) -> [[Real; 3]; 3] {
    [
        [
            m[1][1] * m[2][2] - m[1][2] * m[2][1],
            m[1][2] * m[2][0] - m[1][0] * m[2][2],
            m[1][0] * m[2][1] - m[1][1] * m[2][0],
        ],
        [
            m[0][2] * m[2][1] - m[0][1] * m[2][2],
            m[0][0] * m[2][2] - m[0][2] * m[2][0],
            m[0][1] * m[2][0] - m[0][0] * m[2][1],
        ],
        [
            m[0][1] * m[1][2] - m[0][2] * m[1][1],
            m[0][2] * m[1][0] - m[0][0] * m[1][2],
            m[0][0] * m[1][1] - m[0][1] * m[1][0],
        ],
    ]
}

/// Laplacians, pose normals and fast-path flags of a block's lanes, structure of arrays.
#[inline(always)]
fn laplacians_and_normals<const N: usize>(
    e: &[[Lanes<Real>; 3]; N],
    w: &[Lanes<Real>; N],
) -> ([Lanes<Real>; 3], [Lanes<Real>; 3], Lanes<bool>) {
    let (mut v, mut n, mut ok) = ([[0.0 as Real; LANES]; 3], [[0.0 as Real; LANES]; 3], [false; LANES]);
    for l in 0..LANES {
        let f = lane_frame(e, w, l, true);
        for c in 0..3 {
            v[c][l] = f.v[c];
            n[c][l] = f.n[c];
        }
        ok[l] = f.ok;
    }
    (v, n, ok)
}

/// One iteration with the `fit` rotation and without smoothing: `d = v − α R_fit v̂`.
#[inline(always)]
fn fit_direct_block<const N: usize>(b: &Block<N>, fb: &FitBlock<N>, p: &Params, out: &Outputs, tally: &mut Tally) {
    let (x, e) = gather(b, p.x);
    let (v, n, frame_ok) = laplacians_and_normals(&e, &b.weight);
    let c = covariance(&e, fb, &n, &b.rest_n);
    let (c_ok, inv_scale) = covariance_ok(&c);
    let (r, fit_ok) = polar_cold(&c, &c_ok, &inv_scale);
    let n0 = input_normals(b, p);
    let mut d = [[0.0 as Real; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let (vh, vhs) = rest_offsets(b, l, p.keep);
        let apply = |u: [Real; 3]| -> [Real; 3] {
            std::array::from_fn(|i| r[i][0][l] * u[0] + r[i][1][l] * u[1] + r[i][2][l] * u[2])
        };
        let dl = displacement(p, [v[0][l], v[1][l], v[2][l]], apply(vh), apply(vhs), [n0[0][l], n0[1][l], n0[2][l]]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
        ok[l] = frame_ok[l] & fit_ok[l];
    }
    write_lanes(p, out, &b.center, &x, &d, &ok, tally);
}

/// First pass of a smoothed iteration with the `fit` rotation: each lane's `R_fit` as a quaternion and Laplacian.
/// Each star's rotation starts from the one this pass wrote for it in the previous iteration ([`polar_warm`], read
/// from `out` before it is overwritten: no state besides the pass's own output); lanes without one, or where the
/// warm start does not converge, take the polar iteration from scratch ([`polar_cold`]).
#[inline(always)]
fn fit_state_block<const N: usize>(b: &Block<N>, fb: &FitBlock<N>, x: &[f64], out: &StateOut, fallback: &mut Vec<u32>) {
    let (_, e) = gather(b, x);
    let (v, n, frame_ok) = laplacians_and_normals(&e, &b.weight);
    let c = covariance(&e, fb, &n, &b.rest_n);
    let (c_ok, inv_scale) = covariance_ok(&c);
    // SAFETY: lane `l` is the only reader and writer of vertex `center[l]` in this pass.
    let start = unsafe { out.rotation.read_rows(&b.center) };
    let (mut q, warm) = polar_warm(&c, &c_ok, &start);
    let mut fit_ok = warm;
    if !warm.iter().zip(&c_ok).all(|(&w, &o)| w | !o) {
        let (r, cold_ok) = polar_cold(&c, &c_ok, &inv_scale);
        for l in 0..LANES {
            let row = |i: usize| [r[i][0][l], r[i][1][l], r[i][2][l]];
            let ql = quat_from_rows(row(0), row(1), row(2));
            let take = !warm[l];
            for k in 0..4 {
                q[k][l] = if take { ql[k] } else { q[k][l] };
            }
            fit_ok[l] = warm[l] | cold_ok[l];
        }
    }
    let ok: Lanes<bool> = std::array::from_fn(|l| frame_ok[l] & fit_ok[l]);
    store_state(b, out, &q, &v, &ok, fallback);
}

/// The quaternions of a block's ring neighbours, `[spoke][component][lane]` (plain loops: an `array::from_fn` over the
/// spokes is not inlined into the kernels' target-feature clones, and its gathers then run without them).
///
/// # Safety
/// As [`rows_at`] for every ring id.
#[inline(always)]
unsafe fn ring_quats<const N: usize>(q: &[[Real; 4]], b: &Block<N>) -> [[Lanes<Real>; 4]; N] {
    let mut out = [[[0.0 as Real; LANES]; 4]; N];
    for k in 0..N {
        // SAFETY: by the caller's contract.
        out[k] = unsafe { rows_at(q, &b.ring[k]) };
    }
    out
}

/// Quaternion of lane `l` of a `[component][lane]` array.
#[inline(always)]
fn lane_quat(q: &[Lanes<Real>; 4], l: usize) -> [Real; 4] {
    [q[0][l], q[1][l], q[2][l], q[3][l]]
}

#[inline(always)]
fn dot4(a: [Real; 4], b: [Real; 4]) -> Real {
    mad(a[0], b[0], mad(a[1], b[1], mad(a[2], b[2], a[3] * b[3])))
}

/// Rotation smoothing of the spoke transfer for a block (`stabilise::spokes::smooth_rotations`): each lane's
/// rotation replaced by the normalised transfer-weighted mean of its neighbours' (signs aligned to its own), its own
/// where that mean vanishes, and none where it has none. No lane is handed back.
#[inline(always)]
fn smooth_block<const N: usize>(b: &Block<N>, own: &[[Real; 4]], out: &Scatter<[Real; 4]>) {
    // SAFETY (reads): plan indices are below the point count, the state's length (`relax_planned`).
    let o = unsafe { rows_at(own, &b.center) };
    let nq = unsafe { ring_quats(own, b) };
    let mut r = [[0.0 as Real; LANES]; 4];
    for l in 0..LANES {
        let ol = lane_quat(&o, l);
        let mut sum = [0.0 as Real; 4];
        for k in 0..N {
            let qk = lane_quat(&nq[k], l);
            let w = if dot4(qk, ol) < 0.0 { -b.weight[k][l] } else { b.weight[k][l] };
            for c in 0..4 {
                sum[c] = mad(w, qk[c], sum[c]);
            }
        }
        let len2 = dot4(sum, sum);
        let has = dot4(ol, ol) > 0.0;
        let use_sum = len2 > 1e-12;
        let inv = rsqrt(len2);
        for c in 0..4 {
            let smoothed = if use_sum { sum[c] * inv } else { ol[c] };
            r[c][l] = if has { smoothed } else { 0.0 };
        }
    }
    // SAFETY: lane `l` of this block is the only writer of vertex `center[l]` in this pass.
    unsafe { out.write_rows(&b.center, &r) };
}

/// The spoke transfer's update of a block (`stabilise::spokes::spoke_update`): each rest spoke `ê_k` carried by
/// the normalised blend of its ends' rotations, the far end's share `½ smoothstep(|q_i·q_j|)` (none for a neighbour
/// without a rotation), `d = v − α Σ_k w_k q_k ê_k`. Lanes without a rotation of their own go to the exact path.
#[inline(always)]
fn spoke_block<const N: usize>(
    b: &Block<N>,
    fb: &FitBlock<N>,
    p: &Params,
    rotations: &[[Real; 4]],
    laplacians: &[[Real; 3]],
    out: &Outputs,
    tally: &mut Tally,
) {
    let x = centers(b, p.x);
    // SAFETY (reads): plan indices are below the point count, the state's length (`relax_planned`).
    let own = unsafe { rows_at(rotations, &b.center) };
    let nq = unsafe { ring_quats(rotations, b) };
    let v = unsafe { rows_at(laplacians, &b.center) };
    let n0 = input_normals(b, p);
    let (lo, hi) = crate::stabilise::spokes::SPOKE_AGREEMENT;
    let (lo, inv_width) = (lo as Real, 1.0 / (hi - lo) as Real);
    let mut rv = [[0.0 as Real; LANES]; 3];
    for k in 0..N {
        for l in 0..LANES {
            let (o, qj) = (lane_quat(&own, l), lane_quat(&nq[k], l));
            let agreement = dot4(qj, o);
            let t = max(0.0, min(1.0, (agreement.abs() - lo) * inv_width));
            let share = 0.5 * (t * t * (3.0 - 2.0 * t));
            let far = if agreement < 0.0 { -share } else { share };
            let sum: [Real; 4] = std::array::from_fn(|c| mad(far, qj[c], o[c] * (1.0 - share)));
            let inv = rsqrt(dot4(sum, sum));
            let use_own = dot4(qj, qj) == 0.0 || share == 0.0;
            let q: [Real; 4] = std::array::from_fn(|c| if use_own { o[c] } else { sum[c] * inv });
            let re = rotate(q, [fb.spoke[k][0][l], fb.spoke[k][1][l], fb.spoke[k][2][l]]);
            let w = b.weight[k][l];
            for c in 0..3 {
                rv[c][l] = mad(w, re[c], rv[c][l]);
            }
        }
    }
    let mut d = [[0.0 as Real; LANES]; 3];
    let mut ok = [false; LANES];
    for l in 0..LANES {
        let o = lane_quat(&own, l);
        let rvl = [rv[0][l], rv[1][l], rv[2][l]];
        let normal = rotate(o, [b.rest_n[0][l], b.rest_n[1][l], b.rest_n[2][l]]);
        let dn = (1.0 - p.keep) * dot3(rvl, normal);
        let rvs: [Real; 3] = std::array::from_fn(|c| mad(-dn, normal[c], rvl[c]));
        let dl = displacement(p, [v[0][l], v[1][l], v[2][l]], rvl, rvs, [n0[0][l], n0[1][l], n0[2][l]]);
        for c in 0..3 {
            d[c][l] = dl[c];
        }
        ok[l] = dot4(o, o) > 0.0;
    }
    write_lanes(p, out, &b.center, &x, &d, &ok, tally);
}

/// How many blocks ahead the entry points prefetch the plan's block records (each pass streams them: 228 B per
/// vertex at valence 4 for the spoke transfer's passes, more than the state they gather).
const PREFETCH_BLOCKS: usize = 2;

/// Ask the CPU to bring `*r` into the cache (a hint: no effect on results; a no-op off x86-64).
#[inline(always)]
fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        let p = (r as *const T).cast::<i8>();
        for offset in (0..std::mem::size_of::<T>()).step_by(64) {
            // SAFETY: `_mm_prefetch` (SSE, part of x86-64) only hints; the address is inside `*r`.
            unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.add(offset)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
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
            for (i, b) in blocks.iter().enumerate() {
                if let Some(ahead) = blocks.get(i + PREFETCH_BLOCKS) {
                    prefetch(ahead);
                }
                $body(b, $($arg),*);
            }
        }
    };
}

entry!(direct_blocks, direct_block, (p: &Params, out: &Outputs, tally: &mut Tally));
entry!(state_blocks, state_block, (x: &[f64], out: &StateOut, fallback: &mut Vec<u32>));
entry!(smoothed_blocks, smoothed_block, (p: &Params, state: &State, out: &Outputs, tally: &mut Tally));
entry!(smooth_blocks, smooth_block, (own: &[[Real; 4]], out: &Scatter<[Real; 4]>));

/// Entry points of the `fit` kernels: blocks zipped with their `fit` rest data.
macro_rules! fit_entry {
    ($name:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        #[multiversion(targets(
            "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
            "x86_64+avx2+fma",
            "aarch64+neon"
        ))]
        pub(crate) fn $name<const N: usize>(blocks: &[Block<N>], fits: &[FitBlock<N>], $($arg: $ty),*) {
            for (i, (b, f)) in blocks.iter().zip(fits).enumerate() {
                if let (Some(ahead), Some(fit_ahead)) = (blocks.get(i + PREFETCH_BLOCKS), fits.get(i + PREFETCH_BLOCKS)) {
                    prefetch(ahead);
                    prefetch(fit_ahead);
                }
                $body(b, f, $($arg),*);
            }
        }
    };
}

fit_entry!(fit_direct_blocks, fit_direct_block, (p: &Params, out: &Outputs, tally: &mut Tally));
fit_entry!(fit_state_blocks, fit_state_block, (x: &[f64], out: &StateOut, fallback: &mut Vec<u32>));
fit_entry!(
    spoke_blocks,
    spoke_block,
    (p: &Params, rotations: &[[Real; 4]], laplacians: &[[Real; 3]], out: &Outputs, tally: &mut Tally)
);

/// The instruction set the block kernels run with on this CPU (what the run-time dispatch picks).
pub fn simd_level() -> &'static str {
    if !has_fma() {
        return "none (no fused multiply-add: the reference loop runs)";
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx2")
        {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return "avx2+fma";
        }
        "fma (portable vectors)"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        if cfg!(target_arch = "aarch64") { "neon" } else { "portable" }
    }
}
