//! The output: the relaxed layer, its value clips, the preview root, the report, all written all-or-nothing.
//!
//! | file | concept |
//! |---|---|
//! | [`write`](mod@write) | the output layer of `over`s (`.usdc` through [`crate::usdc::repair`], or `.usda`) |
//! | [`derived`] | `extent` and normals recomputed from the relaxed points |
//! | [`clips`] | chunked output as value clips: the chunk plan, the clip layers' times, the top layer (assemble) |
//! | [`preview`] | the preview root layer sublayering output over input |
//! | [`report`] | the job report |
//! | [`atomic`] | temporary-file-then-rename output |

pub mod atomic;
pub mod clips;
pub mod derived;
pub mod preview;
pub mod report;
pub mod write;
