//! The scenario generators' mesh vocabulary: polygon topology in USD layout and the cube-sphere (both from
//! `patchrelax-meshgen`, which also builds the scenes' grids and tubes), and the mean edge length by the core's
//! definition.

pub use patchrelax_meshgen::{Topology, cube_sphere};

use glam::DVec3;

/// Mean edge length of a point set on a topology: the core's definition, each undirected edge counted once
/// ([`patchrelax::Stencils::mean_edge_length`]); 0 for a topology the core rejects.
pub fn mean_edge_length(t: &Topology, points: &[DVec3]) -> f64 {
    patchrelax::Stencils::from_polygons(&t.counts, &t.indices, points.len()).map_or(0.0, |s| s.mean_edge_length(points))
}

#[cfg(test)]
mod tests {
    use super::*;
    use patchrelax::Stencils;
    use patchrelax::metrics::{is_closed, signed_volume};

    #[test]
    fn cube_sphere_is_closed_outward_and_near_the_ball_volume() {
        let (t, p) = cube_sphere(6);
        assert_eq!(p.len(), 6 * 36 + 2);
        let s = Stencils::from_polygons(&t.counts, &t.indices, p.len()).unwrap();
        assert!(is_closed(&s));
        let v = signed_volume(&s, &p).unwrap();
        assert!(v > 0.9 * 4.0 / 3.0 * std::f64::consts::PI && v < 4.0 / 3.0 * std::f64::consts::PI, "{v}");
    }
}
