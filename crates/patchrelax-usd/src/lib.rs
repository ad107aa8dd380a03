//! # patchrelax-usd — patch-based surface relaxation for USD stages
//!
//! Opens a composed stage with the pure-Rust `openusd` crate, packs each selected Mesh's topology, posed points
//! (every stage time sample) and rest points into plain arrays, calls the [`patchrelax`] core, and writes the
//! relaxed points as a **new** layer of `over`s (`.usdc` or `.usda`); the input files are never touched.
//!
//! | file | concept |
//! |---|---|
//! | [`read`] | opening the stage, finding meshes, topology, composed `points` per time sample |
//! | [`samples`] | reading `points` one time sample at a time from large crate layers read hollow |
//! | [`schema`] | `PatchRelaxAPI` settings with the schema's fallbacks, command-line overrides |
//! | [`skel`] | UsdSkel input: a skinned mesh's posed points per animation sample, its rigid prior from the weights |
//! | [`xform`] | local transforms from `xformOpOrder`, placing skinned points in the mesh's space |
//! | [`layout`] | the rest layout: rest prim, rest time, rest attribute, current frame; the mask primvar |
//! | [`derived`] | `extent` and normals recomputed from the relaxed points |
//! | [`write`] | the output layer |
//! | [`crate_repair`] | `.usdc` output: openusd's crate writer plus the repair of its two defects, verified |
//! | [`clips`] | chunked output as value clips: the chunk plan, the clip layers' times, the top layer (assemble) |
//! | [`preview`] | the preview root layer sublayering output over input |
//! | [`process`] | the relax job tying it together, frames in parallel; also in memory |
//! | [`recipe`] | a relax job as a JSON file (`NAME.patchrelax`) that USD's file-format plugin opens |
//! | [`report`] | the job report (`--report`) |
//! | [`scene`] | authoring small input scenes (demo, bench, tests) |
//! | [`info`] | a summary of a stage's meshes and settings (`patchrelax info`) |
//! | [`atomic`] | temporary-file-then-rename output |
//! | [`error`] | errors naming file, prim, attribute, time |

pub mod atomic;
pub mod clips;
mod crate_bytes;
pub mod crate_repair;
pub mod derived;
pub mod error;
pub mod guard;
pub mod info;
pub mod layout;
pub mod nesting;
pub mod preview;
pub mod process;
pub mod read;
pub mod recipe;
pub mod report;
pub mod samples;
pub mod scene;
pub mod schema;
pub mod skel;
pub mod text_strings;
pub mod write;
pub mod xform;

/// The openusd version this crate is built on, for callers authoring their own scenes.
pub use openusd;

pub use error::{Error, Result};
pub use process::{InMemory, Job, Progress, relax_in_memory, run};
pub use report::Report;
pub use schema::{Layout, Overrides, PrimSettings, RestOverride};
