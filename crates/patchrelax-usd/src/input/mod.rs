//! The input stage: opening it through the guarded resolver, reading meshes, their rest layouts and posed points.
//!
//! | file | concept |
//! |---|---|
//! | [`resolver`] | the asset resolver every stage opens with: each asset checked before openusd decodes it |
//! | [`read`] | opening the stage, finding meshes, topology, composed `points` per time sample |
//! | [`samples`] | routing `points` reads of layers read hollow to their samples, one at a time |
//! | [`layout`] | the rest layout: rest prim, rest time, rest attribute, current frame; the mask primvar |
//! | [`skel`] | UsdSkel input: a skinned mesh's posed points per animation sample, its rigid prior from the weights |
//! | [`xform`] | local transforms from `xformOpOrder`, placing skinned points in the mesh's space |

pub mod layout;
pub mod read;
pub mod resolver;
pub mod samples;
pub mod skel;
pub mod xform;

#[cfg(test)]
pub(crate) mod test_stage;
