//! The stabilisations of §13: each fixes a measured cause of the literal method's divergence and is selected by a
//! `Settings` field, so the talk's method (`Settings::literal()`) reads file by file without them
//! (stencil → decal → weights → frame → displacement → surface → relax).
//!
//! | file | `Settings` field | §13 row it fixes |
//! |---|---|---|
//! | [`anchor`] | `anchor = Tangential` | `frames` at sharp features (suzanne_cc0 pinned) |
//! | [`boundary`] | `boundary_weights = Curled` (mirrored on curled boundary stars) | free boundaries (eye-rim loops drifting as units) |
//! | [`smoothing`] | `rotation_smoothing` | `frames` on coarse, noisy meshes (suzanne_cc0/cc1 free) |
//! | [`tangent`] | `surface_mode = Tangent` | surface mode β = 0.8 and β = 1 on curved meshes |
//! | [`seams`] | `weld_seams` | unwelded patch seams (teapot: patches drift apart, corners swing away) |
//! | [`spokes`] | `transfer = Spokes` | rigging mode: a bent joint's limit inflates with `R v̂` (not a §13 row) |
//! | [`divergence`] | `divergence_guard` | linearly unstable rows (pawn, free base, β 0.7–0.9, K = 1000) |

pub mod anchor;
pub mod boundary;
pub mod divergence;
pub mod seams;
pub mod smoothing;
pub mod spokes;
pub mod tangent;
