//! The plain data every generator hands out: polygon topology in USD layout and a mesh (topology with `DVec3`
//! points), the point conversions the APIs take (`[f32; 3]`, `[f64; 3]`), and the checks the generators' own tests
//! use (edges, boundary, Euler characteristic, consistent winding, enclosed volume).

use glam::DVec3;
use std::collections::HashMap;

/// Polygon topology in USD layout.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Topology {
    /// Corners per face (`faceVertexCounts`).
    pub counts: Vec<i32>,
    /// Corner vertex indices, face after face (`faceVertexIndices`).
    pub indices: Vec<i32>,
}

impl Topology {
    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.counts.len()
    }

    /// The faces' corner lists, in order.
    pub fn faces(&self) -> impl Iterator<Item = &[i32]> {
        let mut start = 0;
        self.counts.iter().map(move |&n| {
            let face = &self.indices[start..start + n as usize];
            start += n as usize;
            face
        })
    }

    /// Append one face.
    pub fn push(&mut self, face: &[i32]) {
        self.counts.push(face.len() as i32);
        self.indices.extend_from_slice(face);
    }

    /// Every face's winding reversed with its first corner kept (`a b c d` → `a d c b`).
    pub fn flipped(mut self) -> Self {
        let mut start = 0;
        for &n in &self.counts {
            self.indices[start + 1..start + n as usize].reverse();
            start += n as usize;
        }
        self
    }

    /// Every face fanned into triangles from its first corner (`a b c d` → `a b c`, `a c d`), winding kept.
    pub fn triangulated(&self) -> Self {
        self.edited(|_| FaceEdit::Split)
    }

    /// The faces kept, split or dropped as `edit(face number)` says, in order (for irregular meshes made from a
    /// regular one).
    pub fn edited(&self, mut edit: impl FnMut(usize) -> FaceEdit) -> Self {
        let mut out = Topology::default();
        for (f, face) in self.faces().enumerate() {
            match edit(f) {
                FaceEdit::Keep => out.push(face),
                FaceEdit::Split => {
                    for k in 1..face.len() - 1 {
                        out.push(&[face[0], face[k], face[k + 1]]);
                    }
                }
                FaceEdit::Drop => {}
            }
        }
        out
    }

    /// `(counts, indices)`.
    pub fn into_parts(self) -> (Vec<i32>, Vec<i32>) {
        (self.counts, self.indices)
    }

    /// How many faces use each directed edge `(a, b)` (corner `a` followed by corner `b`).
    fn directed_edges(&self) -> HashMap<(i32, i32), usize> {
        let mut uses = HashMap::new();
        for face in self.faces() {
            for (k, &a) in face.iter().enumerate() {
                *uses.entry((a, face[(k + 1) % face.len()])).or_insert(0) += 1;
            }
        }
        uses
    }

    /// The undirected edges `(a, b)`, `a < b`, sorted.
    pub fn edges(&self) -> Vec<(i32, i32)> {
        let mut edges: Vec<(i32, i32)> = self.directed_edges().into_keys().map(|(a, b)| (a.min(b), a.max(b))).collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Number of undirected edges that only one face uses.
    pub fn boundary_edge_count(&self) -> usize {
        let uses = self.directed_edges();
        self.edges()
            .iter()
            .filter(|&&(a, b)| uses.get(&(a, b)).unwrap_or(&0) + uses.get(&(b, a)).unwrap_or(&0) == 1)
            .count()
    }

    /// Whether neighbouring faces wind alike: no directed edge is used twice (two faces sharing an edge run it in
    /// opposite directions).
    pub fn is_consistently_wound(&self) -> bool {
        self.directed_edges().values().all(|&n| n == 1)
    }

    /// Euler characteristic `V − E + F` over `vertices` vertices (2 for a sphere, 0 for a torus or an open tube, 1
    /// for a disc).
    pub fn euler_characteristic(&self, vertices: usize) -> i64 {
        vertices as i64 - self.edges().len() as i64 + self.face_count() as i64
    }
}

/// What [`Topology::edited`] does with one face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaceEdit {
    /// Keep it as it is.
    Keep,
    /// Fan it into triangles from its first corner.
    Split,
    /// Leave it out.
    Drop,
}

/// A polygon mesh: topology in USD layout and one point per vertex.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Corners per face (`faceVertexCounts`).
    pub counts: Vec<i32>,
    /// Corner vertex indices, face after face (`faceVertexIndices`).
    pub indices: Vec<i32>,
    /// Vertex positions.
    pub points: Vec<DVec3>,
}

impl Mesh {
    /// `topology` with `points`.
    pub fn new(topology: Topology, points: Vec<DVec3>) -> Self {
        Mesh { counts: topology.counts, indices: topology.indices, points }
    }

    /// The topology (a copy).
    pub fn topology(&self) -> Topology {
        Topology { counts: self.counts.clone(), indices: self.indices.clone() }
    }

    /// The points as `[f32; 3]`.
    pub fn points_f32(&self) -> Vec<[f32; 3]> {
        to_f32(&self.points)
    }

    /// The points as `[f64; 3]`.
    pub fn points_f64(&self) -> Vec<[f64; 3]> {
        to_f64(&self.points)
    }

    /// Euler characteristic `V − E + F`.
    pub fn euler_characteristic(&self) -> i64 {
        self.topology().euler_characteristic(self.points.len())
    }

    /// Signed enclosed volume, `(1/6) Σ_faces Σ_fan p₀ · (p_k × p_{k+1})`: positive when a closed mesh winds
    /// counter-clockwise seen from outside.
    pub fn signed_volume(&self) -> f64 {
        let p = |v: i32| self.points[v as usize];
        self.topology().triangulated().faces().map(|t| p(t[0]).dot(p(t[1]).cross(p(t[2])))).sum::<f64>() / 6.0
    }
}

/// Points as `[f32; 3]` (each coordinate rounded to the nearest `f32`).
pub fn to_f32(points: &[DVec3]) -> Vec<[f32; 3]> {
    points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()
}

/// Points as `[f64; 3]`.
pub fn to_f64(points: &[DVec3]) -> Vec<[f64; 3]> {
    points.iter().map(|p| p.to_array()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two quads sharing the edge 1–4: `0 1 4 3`, `1 2 5 4`.
    fn two_quads() -> Topology {
        Topology { counts: vec![4, 4], indices: vec![0, 1, 4, 3, 1, 2, 5, 4] }
    }

    #[test]
    fn faces_edges_and_boundary_of_two_quads() {
        let t = two_quads();
        assert_eq!(t.faces().collect::<Vec<_>>(), vec![&[0, 1, 4, 3][..], &[1, 2, 5, 4][..]]);
        assert_eq!(t.edges(), vec![(0, 1), (0, 3), (1, 2), (1, 4), (2, 5), (3, 4), (4, 5)]);
        assert_eq!(t.boundary_edge_count(), 6);
        assert!(t.is_consistently_wound());
        assert_eq!(t.euler_characteristic(6), 1);
    }

    #[test]
    fn flipping_reverses_the_winding_and_keeps_the_first_corner() {
        let flipped = two_quads().flipped();
        assert_eq!(flipped.indices, vec![0, 3, 4, 1, 1, 4, 5, 2]);
        // One face flipped alone disagrees with its neighbour on the shared edge.
        let mut mixed = two_quads();
        mixed.indices[4..].copy_from_slice(&flipped.indices[4..]);
        assert!(!mixed.is_consistently_wound());
    }

    #[test]
    fn triangulating_keeps_edges_winding_and_euler_characteristic() {
        let t = two_quads();
        let tri = t.triangulated();
        assert_eq!(tri.counts, vec![3; 4]);
        assert_eq!(&tri.indices[..6], &[0, 1, 4, 0, 4, 3]);
        assert!(tri.is_consistently_wound());
        assert_eq!(tri.edges().len(), t.edges().len() + 2, "one diagonal per quad");
        assert_eq!(tri.euler_characteristic(6), t.euler_characteristic(6));
    }

    #[test]
    fn editing_keeps_splits_and_drops_faces_in_order() {
        let t = two_quads().edited(|f| if f == 0 { FaceEdit::Split } else { FaceEdit::Drop });
        assert_eq!((t.counts, t.indices), (vec![3, 3], vec![0, 1, 4, 0, 4, 3]));
        assert_eq!(two_quads().edited(|_| FaceEdit::Keep), two_quads());
    }

    #[test]
    fn points_convert_to_f32_and_f64() {
        let m = Mesh::new(two_quads(), vec![DVec3::new(0.1, -2.0, 1e40); 6]);
        assert_eq!(m.points_f64()[0], [0.1, -2.0, 1e40]);
        assert_eq!(m.points_f32()[0], [0.1f32, -2.0, f32::INFINITY]);
    }
}
