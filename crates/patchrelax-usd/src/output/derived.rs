//! Data derived from `points` that would go stale when the points move: `extent` and authored normals, through
//! the core's one definition ([`patchrelax::normals`], also used by the Python `relax_prim`).
//!
//! - `extent` is the axis-aligned box of the points, recomputed for every written sample.
//! - Authored normals (`normals` and `primvars:normals`) are **recomputed** for every written sample, matching
//!   their interpolation: `vertex`/`varying` get area-weighted vertex normals, `constant` the normalised
//!   area-weighted mean. `faceVarying` and `uniform` normals **keep their structure**: the authored values (their
//!   default, else their earliest sample, indices expanded) define smoothing groups — corners (faces) whose
//!   authored normals are equal and share a vertex or a face — and each group gets the normal of its own faces, so
//!   hard edges and custom splits survive and equal corners stay equal. When the authored values do not fit the
//!   topology they are recomputed without groups (faceVarying: each corner's vertex normal; uniform: face
//!   normals). `orientation = "leftHanded"` flips them. An indexed `primvars:normals` is written unindexed and its
//!   `:indices` blocked. Normals with an interpolation USD does not define are blocked instead.
//!
//! This is bookkeeping, not relaxation: the core's relax never sees normals.

use crate::input::read::Topology;
pub use patchrelax::normals::{Interpolation, SmoothingGroups, extent};

/// Normals of `points` on `topo` for `interp`, without authored structure (see the module documentation).
pub fn normals(topo: &Topology, points: &[[f32; 3]], interp: Interpolation) -> Vec<[f32; 3]> {
    patchrelax::normals::normals(&topo.counts, &topo.indices, topo.left_handed, points, interp)
}

/// Normals of `points` keeping the authored smoothing `groups` when there are any, else [`normals`].
pub fn normals_keeping(
    topo: &Topology,
    points: &[[f32; 3]],
    interp: Interpolation,
    groups: Option<&SmoothingGroups>,
) -> Vec<[f32; 3]> {
    match groups {
        Some(g) => patchrelax::normals::grouped_normals(&topo.counts, &topo.indices, topo.left_handed, points, g),
        None => normals(topo, points, interp),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrappers_follow_the_topology_orientation() {
        let topo = Topology { counts: vec![4], indices: vec![0, 1, 2, 3], left_handed: true };
        let p = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(normals(&topo, &p, Interpolation::Vertex)[0], [0.0, 0.0, -1.0]);
        let groups = SmoothingGroups::new(&topo.counts, &topo.indices, Interpolation::Uniform, &[[0.0, 0.0, 1.0]]);
        assert_eq!(normals_keeping(&topo, &p, Interpolation::Uniform, groups.as_ref()), vec![[0.0, 0.0, -1.0]]);
    }
}
