//! # patchrelax — Patch-based Surface Relaxation
//!
//! A pure-Rust implementation of de Goes, Sheffler, Comet, Martinez, Kutt, *Patch-based Surface Relaxation*
//! (SIGGRAPH 2018 Talks), following the method as written down in `docs/method.md`. No USD, no I/O: plain data in,
//! plain data out, f64 inside.
//!
//! | file | part of the method |
//! |---|---|
//! | [`stencil`] | §2 ordered edge stars, boundary flags, frozen irregular stars |
//! | [`polygon`] | §1 the polygon walk and the Newell normal (the one copy, also used by the USD crate and the renderer) |
//! | [`normals`] | extent and normals of relaxed points (vertex, face-corner with the authored smoothing groups, face) |
//! | [`star`] | §1 spokes of one star measured on a point set |
//! | [`decal`] | §3 decal map (length-preserving, angle-normalised polar chart) |
//! | [`weights`] | §4 span-aware weights `w = |c̲|(f̄ − f̲)` and their fallbacks |
//! | [`frame`] | §5 orthonormal frames, `R_i`, the `fit` rotation |
//! | [`rest`] | §8 rest precompute: weights, anchors, rest offsets in rest frames |
//! | [`displacement`] | §6 3D displacement `d = v − α R v̂`, blended with §7 |
//! | [`update`] | the per-vertex update: the displacement with the §13 stabilisations the settings select |
//! | [`surface`] | §7 surface-constrained lift |
//! | `plan` | §8 precompute compiled for the block kernels: interior stars in blocks of one valence |
//! | `kernel` | §5–§6 and §13 on blocks of vertices (f64 star arithmetic with FMA, SIMD across vertices, run-time dispatch) |
//! | [`relax`](mod@relax) | §8 Jacobi loop (block kernels, exact path for the other vertices) |
//! | [`stats`] | what one relaxation did ([`Stats`]), a leaf of the loops |
//! | `mask` | beyond the talk: the mask's meaning (step or blend) around either loop |
//! | [`reference`](mod@reference) | §8 the scalar f64 loop: the reference the block kernels are tested against |
//! | [`settings`] | §1/§12 parameters |
//! | [`accelerate`] | beyond the talk: Nesterov momentum with restart on the §8 fixed-point iteration |
//! | [`fold`] | beyond the talk: fold-free steps, no face turns against its input orientation |
//! | [`hold`] | rigging mode (beyond the talk): rigid parts of the pose held, so the iteration has a limit that keeps the pose |
//! | [`shape`] | shape-preserving modeling mode: span-aware λ\|μ smoothing (`pass_band`) |
//! | [`stabilise`] | §13 the stabilisations of the defaults (tangential anchor, mirrored boundary weights, rotation smoothing, tangent surface mode), each with the row it fixes |
//!
//! ```
//! use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
//! // One quad split into a 3×3 grid of points; pose = rest shifted: relaxing with α = 1 keeps it, and the first
//! // iteration already meets the default tolerance.
//! let counts = [4, 4, 4, 4];
//! let indices = [0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7];
//! let rest: Vec<[f32; 3]> = (0..9).map(|v| [(v % 3) as f32, (v / 3) as f32, 0.0]).collect();
//! let stencils = Stencils::from_polygons(&counts, &indices, rest.len()).unwrap();
//! let settings = Settings::default();
//! let prepared = Rest::new(&stencils, &rest, &RestSettings::default()).unwrap();
//! let mut pose: Vec<[f32; 3]> = rest.iter().map(|p| [p[0] + 1.0, p[1], p[2]]).collect();
//! let stats = relax(&stencils, &prepared, &mut pose, &settings).unwrap();
//! assert!(stats.converged && stats.iterations == 1);
//! assert!((pose[4][0] - 2.0).abs() < 1e-6);
//! ```

pub mod accelerate;
pub mod baselines;
pub mod clock;
pub mod decal;
mod dispatch;
pub mod displacement;
pub mod error;
pub mod fold;
pub mod frame;
pub mod hold;
mod kernel;
mod layout;
mod mask;
pub mod metrics;
pub mod normals;
mod plan;
pub mod points;
pub mod polygon;
pub mod reference;
pub mod relax;
pub mod rest;
pub mod settings;
pub mod shape;
pub mod stabilise;
pub mod star;
pub mod stats;
pub mod stencil;
pub mod surface;
pub mod update;
pub mod weights;

pub use error::{Error, Result};
pub use kernel::simd_level;
pub use points::Point;
pub use relax::{has_block_kernels, relax};
pub use rest::Rest;
pub use settings::{
    Acceleration, Anchor, Attachment, BoundaryWeights, MaskMode, Named, RestSettings, RotationMode, Settings,
    SurfaceMode, Transfer,
};
pub use stats::Stats;
pub use stencil::Stencils;
