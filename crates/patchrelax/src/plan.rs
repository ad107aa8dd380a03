//! The compiled per-vertex plan of a rest (docs/method.md §8 precompute, in the form the fast kernels read).
//!
//! `Rest::new` sorts every vertex into one of two paths:
//! - **blocks**: interior, non-frozen stars with a rest chart and frame and a valence in
//!   [`MIN_VALENCE`]`..=`[`MAX_VALENCE`], [`LANES`] vertices of one valence per block, structure of arrays: each
//!   ring rotated so the anchor spoke comes first (the cyclic wedge normal does not depend on the ring's start), the
//!   transfer weights in the same order, the rest frame's tangent and normal and the rest offset `F̂ᵀ v̂`, in the
//!   kernels' precision `Real` (f64), and each block's rest spokes ([`FitPlan`]: the `fit` rotation's covariance and
//!   the spoke transfer's carried spokes).
//!   Blocks are filled in vertex order, so the lanes of a block (and their neighbours) sit close in memory.
//! - **exact**: everything else (boundary stars with their mirrored weights, irregular valences, stars without a
//!   rest frame, the last partial block of each valence); these run the reference per-vertex code.
//!
//! The plan depends only on the topology and the rest data, never on per-run settings. It is compiled from the
//! rest's arrays ([`RestArrays`]), so the plan knows nothing of `Rest` (which owns it).

use crate::stencil::Stencils;
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

/// Precision of the block kernels' star arithmetic (`kernel`), and of the plan's arrays.
pub(crate) type Real = f64;

/// Vertices per block (one SIMD lane each).
pub(crate) const LANES: usize = 8;
/// Smallest valence with a block kernel.
pub(crate) const MIN_VALENCE: usize = 3;
/// Largest valence with a block kernel.
pub(crate) const MAX_VALENCE: usize = 8;

/// `LANES` interior vertices of valence `N`, structure of arrays (`[component][lane]`).
#[derive(Debug, Clone)]
pub(crate) struct Block<const N: usize> {
    /// Centre vertex of each lane.
    pub center: [u32; LANES],
    /// Ring neighbours, anchor spoke first.
    pub ring: [[u32; LANES]; N],
    /// Transfer weights in the same (rotated) ring order.
    pub weight: [[Real; LANES]; N],
    /// Rest frame tangent `t̂`.
    pub rest_t: [[Real; LANES]; 3],
    /// Rest frame normal `n̂` (`b̂ = n̂ × t̂`).
    pub rest_n: [[Real; LANES]; 3],
    /// Rest offset in rest-frame coordinates `F̂ᵀ v̂`.
    pub offset: [[Real; LANES]; 3],
}

/// The `fit` rotation's rest data of one block, aligned with it (`[spoke][component][lane]`).
#[derive(Debug, Clone)]
pub(crate) struct FitBlock<const N: usize> {
    /// Rest spokes `ê_k` in the block's (rotated) ring order.
    pub spoke: [[[Real; LANES]; 3]; N],
    /// `ℓ̂²`, the squared mean rest spoke length: the weight of the normal term `ℓ̂² n n̂ᵀ` of the covariance (§5).
    pub length2: [Real; LANES],
}

/// Rest spokes of every block (the `fit` rotation and the spoke transfer, whose star rotation is the same best fit),
/// one vector per valence aligned with [`Plan`]'s.
#[derive(Debug, Clone, Default)]
pub(crate) struct FitPlan {
    pub v3: Vec<FitBlock<3>>,
    pub v4: Vec<FitBlock<4>>,
    pub v5: Vec<FitBlock<5>>,
    pub v6: Vec<FitBlock<6>>,
    pub v7: Vec<FitBlock<7>>,
    pub v8: Vec<FitBlock<8>>,
}

/// Blocks of every valence plus the vertices of the exact path.
#[derive(Debug, Clone, Default)]
pub(crate) struct Plan {
    pub v3: Vec<Block<3>>,
    pub v4: Vec<Block<4>>,
    pub v5: Vec<Block<5>>,
    pub v6: Vec<Block<6>>,
    pub v7: Vec<Block<7>>,
    pub v8: Vec<Block<8>>,
    /// Vertices handled by the reference per-vertex code, ascending.
    pub exact: Vec<u32>,
    /// Point count of the topology the plan was compiled for (every index in it is below).
    pub point_count: usize,
    /// Rest spokes of the blocks (the `fit` rotation, the spoke transfer).
    pub fit: FitPlan,
}

/// The rest data a plan is compiled from (`Rest`'s arrays, borrowed).
pub(crate) struct RestArrays<'a> {
    /// Transfer weights, one per spoke in the stencils' flat spoke order.
    pub weights: &'a [f64],
    /// Anchor spoke position within each ring.
    pub anchor: &'a [u16],
    /// Rest frames as unit quaternions.
    pub frames: &'a [DQuat],
    /// Rest offsets `F̂ᵀ v̂`.
    pub offset: &'a [DVec3],
    /// Per-vertex flags (0: the star has a rest chart and frame).
    pub flags: &'a [u8],
    /// Per vertex, where its literal half-disk weights start, or `u32::MAX` when it has none besides its transfer
    /// weights (stars with two sets run the exact path).
    pub half_disk_start: &'a [u32],
    /// The rest points.
    pub points: &'a [DVec3],
}

impl RestArrays<'_> {
    fn transfer_weights(&self, stencils: &Stencils, i: usize) -> &[f64] {
        &self.weights[stencils.ring_offset(i)..stencils.ring_offset(i + 1)]
    }
}

impl Plan {
    /// Compile the plan of the rest data `rest` on `stencils`.
    pub(crate) fn new(stencils: &Stencils, rest: &RestArrays) -> Plan {
        let fast = |i: usize| {
            !stencils.is_frozen(i)
                && !stencils.is_boundary(i)
                && rest.flags[i] == 0
                && rest.half_disk_start[i] == u32::MAX
                && (MIN_VALENCE..=MAX_VALENCE).contains(&stencils.ring(i).len())
        };
        // Sort the vertices by valence in vertex order (sequential, cheap); the last partial block of each valence
        // goes to the exact path. Then build the blocks in parallel, each vector allocated once.
        let mut by_valence: [Vec<u32>; MAX_VALENCE + 1] = Default::default();
        let mut exact = Vec::new();
        for i in 0..stencils.len() {
            if fast(i) {
                by_valence[stencils.ring(i).len()].push(i as u32);
            } else {
                exact.push(i as u32);
            }
        }
        for ids in &mut by_valence {
            let full = ids.len() / LANES * LANES;
            exact.extend_from_slice(&ids[full..]);
            ids.truncate(full);
        }
        exact.sort_unstable();
        fn blocks<const N: usize>(stencils: &Stencils, rest: &RestArrays, ids: &[u32]) -> Vec<Block<N>> {
            ids.par_chunks(LANES).map(|lanes| block(stencils, rest, lanes)).collect()
        }
        let mut plan = Plan {
            v3: blocks(stencils, rest, &by_valence[3]),
            v4: blocks(stencils, rest, &by_valence[4]),
            v5: blocks(stencils, rest, &by_valence[5]),
            v6: blocks(stencils, rest, &by_valence[6]),
            v7: blocks(stencils, rest, &by_valence[7]),
            v8: blocks(stencils, rest, &by_valence[8]),
            exact,
            point_count: stencils.len(),
            fit: FitPlan::default(),
        };
        let p = rest.points;
        fn fits<const N: usize>(blocks: &[Block<N>], p: &[DVec3]) -> Vec<FitBlock<N>> {
            blocks.par_iter().map(|b| fit_block(b, p)).collect()
        }
        plan.fit = FitPlan {
            v3: fits(&plan.v3, p),
            v4: fits(&plan.v4, p),
            v5: fits(&plan.v5, p),
            v6: fits(&plan.v6, p),
            v7: fits(&plan.v7, p),
            v8: fits(&plan.v8, p),
        };
        plan
    }

    /// Vertices compiled into blocks (the rest run the exact path).
    pub fn block_vertices(&self) -> usize {
        LANES * (self.v3.len() + self.v4.len() + self.v5.len() + self.v6.len() + self.v7.len() + self.v8.len())
    }

    /// Heap bytes held by the plan.
    pub fn heap_bytes(&self) -> usize {
        fn bytes<T>(v: &[T]) -> usize {
            std::mem::size_of_val(v)
        }
        bytes(&self.v3)
            + bytes(&self.v4)
            + bytes(&self.v5)
            + bytes(&self.v6)
            + bytes(&self.v7)
            + bytes(&self.v8)
            + bytes(&self.exact)
            + bytes(&self.fit.v3)
            + bytes(&self.fit.v4)
            + bytes(&self.fit.v5)
            + bytes(&self.fit.v6)
            + bytes(&self.fit.v7)
            + bytes(&self.fit.v8)
    }
}

/// One block of valence `N` from `LANES` vertex ids.
fn block<const N: usize>(stencils: &Stencils, rest: &RestArrays, ids: &[u32]) -> Block<N> {
    let mut b = Block {
        center: [0; LANES],
        ring: [[0; LANES]; N],
        weight: [[0.0; LANES]; N],
        rest_t: [[0.0; LANES]; 3],
        rest_n: [[0.0; LANES]; 3],
        offset: [[0.0; LANES]; 3],
    };
    for (l, &i) in ids.iter().enumerate() {
        let i = i as usize;
        let ring = stencils.ring(i);
        let w = rest.transfer_weights(stencils, i);
        let a = rest.anchor[i] as usize;
        b.center[l] = i as u32;
        for k in 0..N {
            b.ring[k][l] = ring[(a + k) % N];
            b.weight[k][l] = w[(a + k) % N] as Real;
        }
        let f = DMat3::from_quat(rest.frames[i]);
        let o = rest.offset[i];
        for c in 0..3 {
            b.rest_t[c][l] = f.x_axis[c] as Real;
            b.rest_n[c][l] = f.z_axis[c] as Real;
            b.offset[c][l] = o[c] as Real;
        }
    }
    b
}

/// The `fit` rest data of one block: rest spokes in the block's ring order and `ℓ̂²` (mean over all spokes, as the
/// reference covariance).
fn fit_block<const N: usize>(b: &Block<N>, rest_points: &[DVec3]) -> FitBlock<N> {
    let mut f = FitBlock { spoke: [[[0.0; LANES]; 3]; N], length2: [0.0; LANES] };
    for l in 0..LANES {
        let c = rest_points[b.center[l] as usize];
        let mut length = 0.0;
        for k in 0..N {
            let e = rest_points[b.ring[k][l] as usize] - c;
            length += e.length();
            for d in 0..3 {
                f.spoke[k][d][l] = e[d] as Real;
            }
        }
        let mean = length / N as f64;
        f.length2[l] = (mean * mean) as Real;
    }
    f
}
