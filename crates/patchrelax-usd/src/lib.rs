//! # patchrelax-usd — patch-based surface relaxation for USD stages
//!
//! Opens a composed stage with the pure-Rust `openusd` crate, packs each selected Mesh's topology, posed points
//! (every stage time sample) and rest points into plain arrays, calls the [`patchrelax`] core, and writes the
//! relaxed points as a **new** layer of `over`s (`.usdc` or `.usda`); the input files are never touched.
//!
//! | module | concept |
//! |---|---|
//! | [`input`] | the input stage: guarded resolver, reading meshes, rest layouts, sample routing, UsdSkel, xforms |
//! | [`usdc`] | the crate (`.usdc`) format: type table, guard checks, positioned and per-sample reads, writer repair |
//! | [`usda`] | the text (`.usda`) format: nesting checks, exact metadata strings |
//! | [`output`] | the output layer, value clips, preview, report, all-or-nothing files |
//! | [`job`] | the relax job tying it together, frames in parallel; also in memory |
//! | [`schema`] | `PatchRelaxAPI` settings with the schema's fallbacks, command-line overrides |
//! | [`recipe`] | a relax job as a JSON file (`NAME.patchrelax`) that USD's file-format plugin opens |
//! | [`authoring`] | authoring small input scenes (demo, bench, tests) |
//! | [`info`] | a summary of a stage's meshes and settings (`patchrelax info`) |
//! | [`panics`] | panics of the USD reader turned into errors |
//! | [`error`] | errors naming file, prim, attribute, time |

pub mod authoring;
pub mod error;
pub mod info;
pub mod input;
pub mod job;
pub mod output;
pub mod panics;
pub mod recipe;
pub mod schema;
pub mod usda;
pub mod usdc;

/// The openusd version this crate is built on, for callers authoring their own scenes.
pub use openusd;

pub use error::{Error, Result};
pub use job::{InMemory, Job, Progress, relax_in_memory, run};
pub use output::report::Report;
pub use schema::{Layout, Overrides, PrimSettings, RestOverride};
