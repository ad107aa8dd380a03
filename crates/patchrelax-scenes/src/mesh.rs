//! The scenario generators' mesh vocabulary: polygon topology in USD layout and the cube-sphere (both from
//! `patchrelax-meshgen`, which also builds the scenes' grids and tubes and tests them: closed, outward, counts), and
//! the mean edge length by the core's definition.

pub use patchrelax_meshgen::{Topology, cube_sphere};

use glam::DVec3;

/// Mean edge length of a point set on a topology: the core's definition, each undirected edge counted once
/// ([`patchrelax::Stencils::mean_edge_length`]); 0 for a topology the core rejects.
pub fn mean_edge_length(t: &Topology, points: &[DVec3]) -> f64 {
    patchrelax::Stencils::from_polygons(&t.counts, &t.indices, points.len()).map_or(0.0, |s| s.mean_edge_length(points))
}
