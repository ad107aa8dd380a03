//! Data derived from `points` that would go stale when the points move: `extent` and authored normals.
//!
//! - `extent` is the axis-aligned box of the points, recomputed for every written sample.
//! - Authored normals (`normals` and `primvars:normals`) are **recomputed** for every written sample, matching
//!   their interpolation: `vertex`/`varying` get area-weighted vertex normals (the sum of the Newell normals of
//!   the incident faces, normalised), `faceVarying` gets the vertex normal of each corner's vertex, `uniform` the
//!   face normals, `constant` the normalised area-weighted mean. `orientation = "leftHanded"` flips them. An
//!   indexed `primvars:normals` is written unindexed and its `:indices` blocked. Normals with an interpolation
//!   USD does not define are blocked instead.
//!
//! This is bookkeeping, not relaxation: the core never sees normals.

use crate::read::Topology;
use glam::DVec3;
use patchrelax::polygon::{newell_normal, polygons};

/// Interpolation of a primvar (UsdGeom's tokens).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    Constant,
    Uniform,
    Varying,
    Vertex,
    FaceVarying,
}

impl Interpolation {
    /// Parse a UsdGeom interpolation token.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "constant" => Some(Self::Constant),
            "uniform" => Some(Self::Uniform),
            "varying" => Some(Self::Varying),
            "vertex" => Some(Self::Vertex),
            "faceVarying" => Some(Self::FaceVarying),
            _ => None,
        }
    }

    /// The UsdGeom token.
    pub fn token(self) -> &'static str {
        match self {
            Self::Constant => "constant",
            Self::Uniform => "uniform",
            Self::Varying => "varying",
            Self::Vertex => "vertex",
            Self::FaceVarying => "faceVarying",
        }
    }
}

/// The axis-aligned bounds `[min, max]` of `points` (zero box when empty).
pub fn extent(points: &[[f32; 3]]) -> [[f32; 3]; 2] {
    let Some(first) = points.first() else { return [[0.0; 3]; 2] };
    let (mut lo, mut hi) = (*first, *first);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [lo, hi]
}

/// Normals of `points` on `topo` for `interp` (see the module documentation).
pub fn normals(topo: &Topology, points: &[[f32; 3]], interp: Interpolation) -> Vec<[f32; 3]> {
    let faces = face_normals(topo, points);
    let sign = if topo.left_handed { -1.0 } else { 1.0 };
    let out: Vec<[f64; 3]> = match interp {
        Interpolation::Uniform => faces.iter().map(|n| normalize(*n)).collect(),
        Interpolation::Constant => vec![normalize(faces.iter().fold([0.0; 3], |a, n| add(a, *n)))],
        Interpolation::Vertex | Interpolation::Varying => vertex_normals(topo, points.len(), &faces),
        Interpolation::FaceVarying => {
            let vn = vertex_normals(topo, points.len(), &faces);
            topo.indices
                .iter()
                .map(|&i| usize::try_from(i).ok().and_then(|i| vn.get(i).copied()).unwrap_or([0.0; 3]))
                .collect()
        }
    };
    out.into_iter().map(|n| [(sign * n[0]) as f32, (sign * n[1]) as f32, (sign * n[2]) as f32]).collect()
}

/// Newell normal of every face (the core's polygon walk and Newell normal; length = twice the face area; zero for
/// degenerate faces and for faces whose corners cannot be resolved).
fn face_normals(topo: &Topology, points: &[[f32; 3]]) -> Vec<[f64; 3]> {
    let at = |i: &i32| usize::try_from(*i).ok().and_then(|i| points.get(i)).map(|p| DVec3::from(p.map(f64::from)));
    polygons(&topo.counts, &topo.indices)
        .map(|corners| match corners {
            Some(c) if c.iter().all(|i| at(i).is_some()) => newell_normal(c.iter().filter_map(at)).to_array(),
            _ => [0.0; 3],
        })
        .collect()
}

/// Area-weighted vertex normals from face Newell normals.
fn vertex_normals(topo: &Topology, point_count: usize, faces: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut acc = vec![[0.0f64; 3]; point_count];
    for (corners, face) in polygons(&topo.counts, &topo.indices).zip(faces) {
        for &i in corners.unwrap_or(&[]) {
            if let Some(a) = usize::try_from(i).ok().and_then(|i| acc.get_mut(i)) {
                *a = add(*a, *face);
            }
        }
    }
    acc.into_iter().map(normalize).collect()
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn normalize(n: [f64; 3]) -> [f64; 3] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 && len.is_finite() { [n[0] / len, n[1] / len, n[2] / len] } else { [0.0; 3] }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> (Topology, Vec<[f32; 3]>) {
        let topo = Topology { counts: vec![4], indices: vec![0, 1, 2, 3], left_handed: false };
        (topo, vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    }

    #[test]
    fn counter_clockwise_quad_faces_plus_z() {
        let (topo, p) = quad();
        assert_eq!(normals(&topo, &p, Interpolation::Uniform), vec![[0.0, 0.0, 1.0]]);
        assert_eq!(normals(&topo, &p, Interpolation::Vertex).len(), 4);
        assert_eq!(normals(&topo, &p, Interpolation::FaceVarying)[3], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn left_handed_flips_normals() {
        let (mut topo, p) = quad();
        topo.left_handed = true;
        assert_eq!(normals(&topo, &p, Interpolation::Vertex)[0], [0.0, 0.0, -1.0]);
    }

    #[test]
    fn extent_bounds_points() {
        let (_, p) = quad();
        assert_eq!(extent(&p), [[0.0, 0.0, 0.0], [2.0, 1.0, 0.0]]);
    }
}
