//! Data derived from points that goes stale when they move: the `extent` box and normals, for every caller that
//! writes relaxed points (the USD crate, the Python `patchrelax.usd.relax_prim`): one definition of each.
//!
//! - [`extent`]: the axis-aligned box of the points.
//! - [`normals`]: normals recomputed for an interpolation: `vertex`/`varying` area-weighted vertex normals (the
//!   sum of the Newell normals of the incident faces, normalised), `faceVarying` the vertex normal of each
//!   corner's vertex, `uniform` the face normals, `constant` the normalised area-weighted mean.
//! - [`SmoothingGroups`] + [`grouped_normals`]: normals that keep the **structure** of authored `faceVarying` or
//!   `uniform` normals (hard edges, custom splits). The authored values define the groups: two face-corners are in
//!   one group when their authored normals are equal (bit for bit) and they share a vertex or a face, closed
//!   transitively (for `uniform`: two faces with equal normals sharing a vertex). Each group gets the normalised
//!   sum of the Newell normals of its corners' faces. So corners that were equal stay equal (they are in one
//!   group and get one value), and corners that differed are in different groups, each averaging only its own
//!   faces: a flat-shaded face keeps one normal, its own face normal; a smooth fan gets the vertex normal of the
//!   fan only.
//!
//! `left_handed` (USD `orientation = "leftHanded"`) flips every normal.

use crate::polygon::{newell_normal, polygons};
use glam::DVec3;
use std::collections::HashMap;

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

    /// How many values this interpolation has on a mesh.
    pub fn value_count(self, counts: &[i32], indices: &[i32], point_count: usize) -> usize {
        match self {
            Self::Constant => 1,
            Self::Uniform => counts.len(),
            Self::Vertex | Self::Varying => point_count,
            Self::FaceVarying => indices.len(),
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

/// Normals of `points` on the polygon mesh `counts`/`indices` for `interp` (see the module documentation).
pub fn normals(
    counts: &[i32],
    indices: &[i32],
    left_handed: bool,
    points: &[[f32; 3]],
    interp: Interpolation,
) -> Vec<[f32; 3]> {
    let faces = face_normals(counts, indices, points);
    let out: Vec<[f64; 3]> = match interp {
        Interpolation::Uniform => faces.iter().map(|n| normalize(*n)).collect(),
        Interpolation::Constant => vec![normalize(faces.iter().fold([0.0; 3], |a, n| add(a, *n)))],
        Interpolation::Vertex | Interpolation::Varying => vertex_normals(counts, indices, points.len(), &faces),
        Interpolation::FaceVarying => {
            let vn = vertex_normals(counts, indices, points.len(), &faces);
            indices
                .iter()
                .map(|&i| usize::try_from(i).ok().and_then(|i| vn.get(i).copied()).unwrap_or([0.0; 3]))
                .collect()
        }
    };
    signed(out, left_handed)
}

/// The smoothing groups of authored `faceVarying` or `uniform` normals (see the module documentation): one group
/// index per authored value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SmoothingGroups {
    interpolation: Interpolation,
    /// Group of each face-corner (`faceVarying`) or face (`uniform`).
    group: Vec<usize>,
    groups: usize,
}

impl SmoothingGroups {
    /// Groups of the `authored` normals (expanded: one per face-corner for `faceVarying`, one per face for
    /// `uniform`). `None` for other interpolations, when the count does not fit the topology, or when the polygon
    /// layout is broken (the caller then recomputes with [`normals`]).
    pub fn new(counts: &[i32], indices: &[i32], interp: Interpolation, authored: &[[f32; 3]]) -> Option<Self> {
        let faces: Vec<&[i32]> = polygons(counts, indices).collect::<Option<_>>()?;
        let key = |n: &[f32; 3]| n.map(|x| (x + 0.0).to_bits()); // -0 and +0 are equal
        let mut sets = UnionFind::new(authored.len());
        match interp {
            Interpolation::FaceVarying => {
                if authored.len() != indices.len() {
                    return None;
                }
                let mut at_vertex: HashMap<(i32, [u32; 3]), usize> = HashMap::new();
                let mut corner = 0;
                for face in &faces {
                    let mut in_face: HashMap<[u32; 3], usize> = HashMap::new();
                    for &v in face.iter() {
                        let n = &authored[corner];
                        if n.iter().all(|x| x.is_finite()) {
                            let k = key(n);
                            sets.union(corner, *in_face.entry(k).or_insert(corner));
                            sets.union(corner, *at_vertex.entry((v, k)).or_insert(corner));
                        }
                        corner += 1;
                    }
                }
            }
            Interpolation::Uniform => {
                if authored.len() != counts.len() {
                    return None;
                }
                let mut at_vertex: HashMap<(i32, [u32; 3]), usize> = HashMap::new();
                for (f, face) in faces.iter().enumerate() {
                    let n = &authored[f];
                    if !n.iter().all(|x| x.is_finite()) {
                        continue;
                    }
                    for &v in face.iter() {
                        sets.union(f, *at_vertex.entry((v, key(n))).or_insert(f));
                    }
                }
            }
            _ => return None,
        }
        let mut ids: HashMap<usize, usize> = HashMap::new();
        let group: Vec<usize> = (0..authored.len())
            .map(|i| {
                let root = sets.find(i);
                let next = ids.len();
                *ids.entry(root).or_insert(next)
            })
            .collect();
        Some(SmoothingGroups { interpolation: interp, group, groups: ids.len() })
    }

    /// The interpolation the groups were built for.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// Number of groups.
    pub fn len(&self) -> usize {
        self.groups
    }

    /// Whether there are no groups (no faces).
    pub fn is_empty(&self) -> bool {
        self.groups == 0
    }

    /// Group of each authored value.
    pub fn groups(&self) -> &[usize] {
        &self.group
    }
}

/// Normals of `points` keeping the authored structure `groups` (built on the same topology; see the module
/// documentation): one value per face-corner (`faceVarying`) or face (`uniform`).
pub fn grouped_normals(
    counts: &[i32],
    indices: &[i32],
    left_handed: bool,
    points: &[[f32; 3]],
    groups: &SmoothingGroups,
) -> Vec<[f32; 3]> {
    let faces = face_normals(counts, indices, points);
    let mut acc = vec![[0.0f64; 3]; groups.groups];
    match groups.interpolation {
        Interpolation::Uniform => {
            for (g, n) in groups.group.iter().zip(&faces) {
                acc[*g] = add(acc[*g], *n);
            }
        }
        _ => {
            // Each face counts once in each group its corners belong to.
            let (mut corner, mut seen) = (0, Vec::<usize>::new());
            for (corners, n) in polygons(counts, indices).zip(&faces) {
                let k = corners.map_or(0, <[i32]>::len);
                seen.clear();
                seen.extend(groups.group.get(corner..corner + k).unwrap_or(&[]));
                seen.sort_unstable();
                seen.dedup();
                for &g in &seen {
                    acc[g] = add(acc[g], *n);
                }
                corner += k;
            }
        }
    }
    let acc: Vec<[f64; 3]> = acc.into_iter().map(normalize).collect();
    signed(groups.group.iter().map(|&g| acc[g]).collect(), left_handed)
}

/// Disjoint sets with path halving.
struct UnionFind(Vec<usize>);

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind((0..n).collect())
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

fn signed(normals: Vec<[f64; 3]>, left_handed: bool) -> Vec<[f32; 3]> {
    let sign = if left_handed { -1.0 } else { 1.0 };
    normals.into_iter().map(|n| [(sign * n[0]) as f32, (sign * n[1]) as f32, (sign * n[2]) as f32]).collect()
}

/// Newell normal of every face (the polygon walk and Newell normal of [`crate::polygon`]; length = twice the face
/// area; zero for degenerate faces and for faces whose corners cannot be resolved).
fn face_normals(counts: &[i32], indices: &[i32], points: &[[f32; 3]]) -> Vec<[f64; 3]> {
    let at = |i: &i32| usize::try_from(*i).ok().and_then(|i| points.get(i)).map(|p| DVec3::from(p.map(f64::from)));
    polygons(counts, indices)
        .map(|corners| match corners {
            Some(c) if c.iter().all(|i| at(i).is_some()) => newell_normal(c.iter().filter_map(at)).to_array(),
            _ => [0.0; 3],
        })
        .collect()
}

/// Area-weighted vertex normals from face Newell normals.
fn vertex_normals(counts: &[i32], indices: &[i32], point_count: usize, faces: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut acc = vec![[0.0f64; 3]; point_count];
    for (corners, face) in polygons(counts, indices).zip(faces) {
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

    /// Two quads sharing the edge 1–4, folded along it: a hard edge when shaded flat.
    fn folded() -> (Vec<i32>, Vec<i32>, Vec<[f32; 3]>) {
        let p =
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.5], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.5]];
        (vec![4, 4], vec![0, 1, 4, 3, 1, 2, 5, 4], p)
    }

    #[test]
    fn counter_clockwise_quad_faces_plus_z_and_left_handed_flips() {
        let p = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(normals(&[4], &[0, 1, 2, 3], false, &p, Interpolation::Uniform), vec![[0.0, 0.0, 1.0]]);
        assert_eq!(normals(&[4], &[0, 1, 2, 3], false, &p, Interpolation::FaceVarying)[3], [0.0, 0.0, 1.0]);
        assert_eq!(normals(&[4], &[0, 1, 2, 3], true, &p, Interpolation::Vertex)[0], [0.0, 0.0, -1.0]);
        assert_eq!(extent(&p), [[0.0, 0.0, 0.0], [2.0, 1.0, 0.0]]);
    }

    #[test]
    fn flat_shaded_corners_keep_one_normal_per_face() {
        let (counts, indices, mut p) = folded();
        let flat = normals(&counts, &indices, false, &p, Interpolation::Uniform);
        let authored: Vec<[f32; 3]> = [0, 0, 0, 0, 1, 1, 1, 1].iter().map(|&f| flat[f]).collect();
        let groups = SmoothingGroups::new(&counts, &indices, Interpolation::FaceVarying, &authored).unwrap();
        assert_eq!(groups.len(), 2);
        p[4][2] += 0.3; // move a vertex on the hard edge
        let out = grouped_normals(&counts, &indices, false, &p, &groups);
        let faces = normals(&counts, &indices, false, &p, Interpolation::Uniform);
        assert!(out[..4].iter().all(|n| *n == faces[0]) && out[4..].iter().all(|n| *n == faces[1]), "{out:?}");
        assert_ne!(out[1], out[4], "the hard edge stays split");
        // The smooth recompute would have merged the corners on the shared edge.
        let smooth = normals(&counts, &indices, false, &p, Interpolation::FaceVarying);
        assert_eq!(smooth[1], smooth[4]);
    }

    #[test]
    fn smooth_corners_stay_smooth_and_split_fans_average_only_their_faces() {
        let (counts, indices, p) = folded();
        // Smooth on vertex 1 (both corners carry its vertex normal), split on vertex 4 (each corner its own face's
        // normal, like the corners at the vertices only one face touches).
        let mut authored = normals(&counts, &indices, false, &p, Interpolation::FaceVarying);
        let faces = normals(&counts, &indices, false, &p, Interpolation::Uniform);
        authored[2] = faces[0];
        authored[7] = faces[1];
        let groups = SmoothingGroups::new(&counts, &indices, Interpolation::FaceVarying, &authored).unwrap();
        assert_eq!(groups.len(), 3);
        let out = grouped_normals(&counts, &indices, false, &p, &groups);
        let vn = normals(&counts, &indices, false, &p, Interpolation::Vertex);
        assert_eq!(out[1], out[4]);
        assert_eq!(out[1], vn[1], "the smooth fan: each face counted once");
        assert_eq!(out[2], faces[0]);
        assert_eq!(out[7], faces[1]);
        assert_ne!(out[2], out[7]);
    }

    #[test]
    fn uniform_groups_join_equal_neighbours_only() {
        let (counts, indices, p) = folded();
        let equal = SmoothingGroups::new(&counts, &indices, Interpolation::Uniform, &[[0.0, 0.0, 1.0]; 2]).unwrap();
        assert_eq!(equal.len(), 1);
        let out = grouped_normals(&counts, &indices, false, &p, &equal);
        assert_eq!(out[0], out[1]);
        let split =
            SmoothingGroups::new(&counts, &indices, Interpolation::Uniform, &[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]);
        assert_eq!(split.unwrap().len(), 2);
        assert!(SmoothingGroups::new(&counts, &indices, Interpolation::Uniform, &[[0.0; 3]; 3]).is_none());
        assert!(SmoothingGroups::new(&counts, &indices, Interpolation::Vertex, &[[0.0; 3]; 6]).is_none());
    }
}
