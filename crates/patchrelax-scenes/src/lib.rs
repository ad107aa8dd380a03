//! # patchrelax-scenes — the talk's figures as reproducible comparisons
//!
//! Deterministic scenario generators for the four claims of de Goes et al. 2018 (Figs. 1–4), a comparison of the
//! method against the docs/method.md §11 baselines on each, and side-by-side rendered panels.
//!
//! | file | what |
//! |---|---|
//! | [`scenario`] | the [`Scenario`] data type and [`Size`] |
//! | [`edge_flows`](mod@edge_flows) | Fig. 1: graded edge loops kept by span-aware smoothing (modeling mode) |
//! | [`clumping`](mod@clumping) | Fig. 2: clumped, inverted cloth restored to its rest spacing |
//! | [`articulation`](mod@articulation) | Fig. 3: a skinned elbow with a hard weight step |
//! | [`tube`](mod@tube) | the demo's skinned tube as a rigging scene (joint and rigid regions) |
//! | [`volume`](mod@volume) | Fig. 4: a clumped sphere, surface blend 0.8 vs 0 |
//! | [`shape`](mod@shape) | the shape-preserving modeling mode's rows (pass-band λ\|μ, layout prefilter) |
//! | [`compare`](mod@compare) | run every method, measure, [`ComparisonTable`] |
//! | [`table`] | aligned text and the computed verdict line |
//! | [`doc`] | `docs/comparison.md` with computed reading guides, and its panels |
//! | [`focus`](mod@focus) | each scenario's region of interest (elbow, worst clump, dense border) |
//! | [`panel`] | overview and close-up rows of input / Laplacian / Delta Mush / Corrective Smooth / patchrelax, PNG output |
//! | [`mesh`], [`rng`] | quad-mesh builders, SplitMix64 |
//!
//! ```
//! use patchrelax_scenes::{Size, compare, edge_flows};
//! let scenario = edge_flows(Size::Small, 1);
//! let table = compare(&scenario);
//! assert!(table.to_text().contains("patchrelax"));
//! ```

pub mod articulation;
pub mod clumping;
pub mod compare;
pub mod convergence_doc;
pub mod doc;
pub mod edge_flows;
pub mod focus;
pub mod limb;
pub mod mesh;
pub mod panel;
pub mod rng;
pub mod scenario;
pub mod shape;
pub mod table;
pub mod tube;
pub mod volume;

pub use articulation::articulation;
pub use clumping::clumping;
pub use compare::{ComparisonTable, MethodResult, compare};
pub use edge_flows::edge_flows;
pub use focus::{Focus, focus};
pub use limb::limb;
pub use panel::{comparison_panel, write_panel, write_panels};
pub use scenario::{DEFAULT_SEED, Regions, Scenario, Size};
pub use volume::volume;

/// The talk's four scenarios, in figure order, the skinned limb and the demo's tube (rigging mode), with
/// [`DEFAULT_SEED`].
pub fn all_scenarios(size: Size) -> Vec<Scenario> {
    vec![
        edge_flows(size, DEFAULT_SEED),
        clumping(size, DEFAULT_SEED),
        articulation(size, DEFAULT_SEED),
        volume(size, DEFAULT_SEED),
        limb(size, DEFAULT_SEED, false),
        tube::tube(size, DEFAULT_SEED, false),
    ]
}
