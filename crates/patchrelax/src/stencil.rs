//! Ordered stencils: the edge star of every vertex (docs/method.md §2).
//!
//! Built once per topology from USD-style polygons (`faceVertexCounts`, `faceVertexIndices`) and reused for every
//! frame and every rest. Each vertex gets its neighbours in winding order (the "ring"), a boundary flag and a frozen
//! flag for stars without a well-defined chart (non-manifold, inconsistent winding, several fans, isolated, A6/A28).

use crate::error::{Error, Result};
use rayon::prelude::*;

const BOUNDARY: u8 = 1;
const FROZEN: u8 = 2;

/// Vertex blocks processed per rayon task while building rings.
const BLOCK: usize = 2048;

/// Topology of a polygon mesh with the ordered edge star of every vertex.
#[derive(Debug, Clone)]
pub struct Stencils {
    point_count: usize,
    ring_offsets: Vec<u32>,
    ring: Vec<u32>,
    flags: Vec<u8>,
    face_offsets: Vec<u32>,
    face_indices: Vec<u32>,
    vertex_face_offsets: Vec<u32>,
    vertex_faces: Vec<u32>,
    skipped_faces: usize,
}

impl Stencils {
    /// Build stencils from USD-style polygon topology.
    ///
    /// Faces with fewer than 3 vertices, indices out of range and counts that do not match the index list are
    /// rejected. A face that repeats a vertex is skipped and its vertices frozen (A28, see
    /// [`Stencils::skipped_faces`]).
    pub fn from_polygons(face_vertex_counts: &[i32], face_vertex_indices: &[i32], point_count: usize) -> Result<Self> {
        if point_count == 0 {
            return Err(Error::EmptyMesh("no points"));
        }
        if face_vertex_counts.is_empty() {
            return Err(Error::EmptyMesh("no faces"));
        }
        if point_count >= u32::MAX as usize || face_vertex_indices.len() >= u32::MAX as usize {
            return Err(Error::EmptyMesh("mesh too large for 32-bit indices"));
        }
        let mut face_offsets = Vec::with_capacity(face_vertex_counts.len() + 1);
        face_offsets.push(0u32);
        let mut total = 0usize;
        for (face, &count) in face_vertex_counts.iter().enumerate() {
            if count < 3 {
                return Err(Error::FaceTooSmall { face, count: count as i64 });
            }
            total += count as usize;
            if total > face_vertex_indices.len() {
                return Err(Error::IndexCountMismatch {
                    expected: face_vertex_counts.iter().map(|&c| c.max(0) as usize).sum(),
                    got: face_vertex_indices.len(),
                });
            }
            face_offsets.push(total as u32);
        }
        if total != face_vertex_indices.len() {
            return Err(Error::IndexCountMismatch { expected: total, got: face_vertex_indices.len() });
        }
        let mut face_indices = Vec::with_capacity(total);
        for face in 0..face_vertex_counts.len() {
            let (lo, hi) = (face_offsets[face] as usize, face_offsets[face + 1] as usize);
            for (corner, &index) in face_vertex_indices[lo..hi].iter().enumerate() {
                if index < 0 || index as usize >= point_count {
                    return Err(Error::IndexOutOfRange { face, corner, index: index as i64, point_count });
                }
                face_indices.push(index as u32);
            }
        }

        // A28: faces repeating a vertex are skipped; their vertices are frozen.
        let face_count = face_vertex_counts.len();
        let repeats: Vec<bool> = (0..face_count)
            .into_par_iter()
            .map(|f| has_repeat(&face_indices[face_offsets[f] as usize..face_offsets[f + 1] as usize]))
            .collect();
        let mut flags = vec![0u8; point_count];
        let mut skipped_faces = 0;
        for f in (0..face_count).filter(|&f| repeats[f]) {
            skipped_faces += 1;
            for &v in &face_indices[face_offsets[f] as usize..face_offsets[f + 1] as usize] {
                flags[v as usize] |= FROZEN;
            }
        }

        // Incident faces per vertex (CSR), in face order.
        let mut vertex_face_offsets = vec![0u32; point_count + 1];
        for f in (0..face_count).filter(|&f| !repeats[f]) {
            for &v in &face_indices[face_offsets[f] as usize..face_offsets[f + 1] as usize] {
                vertex_face_offsets[v as usize + 1] += 1;
            }
        }
        for v in 0..point_count {
            vertex_face_offsets[v + 1] += vertex_face_offsets[v];
        }
        let mut cursor = vertex_face_offsets.clone();
        let mut vertex_faces = vec![0u32; vertex_face_offsets[point_count] as usize];
        for f in (0..face_count).filter(|&f| !repeats[f]) {
            for &v in &face_indices[face_offsets[f] as usize..face_offsets[f + 1] as usize] {
                vertex_faces[cursor[v as usize] as usize] = f as u32;
                cursor[v as usize] += 1;
            }
        }

        let mut stencils = Stencils {
            point_count,
            ring_offsets: Vec::new(),
            ring: Vec::new(),
            flags,
            face_offsets,
            face_indices,
            vertex_face_offsets,
            vertex_faces,
            skipped_faces,
        };
        stencils.build_rings();
        Ok(stencils)
    }

    /// Chain every vertex's face segments into an ordered ring (§2 steps 1–3), in parallel over vertex blocks.
    fn build_rings(&mut self) {
        let n = self.point_count;
        // Slot per vertex: one more than its face count (a boundary fan has one more neighbour than faces).
        let slot = |v: usize| (self.vertex_face_offsets[v + 1] - self.vertex_face_offsets[v]) as usize + 1;
        let mut slot_offsets = vec![0usize; n + 1];
        for v in 0..n {
            slot_offsets[v + 1] = slot_offsets[v] + slot(v);
        }
        let mut slots = vec![0u32; slot_offsets[n]];
        let mut lens = vec![0u32; n];
        let mut block_flags = std::mem::take(&mut self.flags);
        {
            // Split the slot array, lengths and flags into vertex blocks so each task owns its part.
            let mut tasks = Vec::new();
            let (mut slots_rest, mut lens_rest, mut flags_rest) =
                (slots.as_mut_slice(), lens.as_mut_slice(), block_flags.as_mut_slice());
            let mut start = 0;
            while start < n {
                let end = (start + BLOCK).min(n);
                let (s, sr) = slots_rest.split_at_mut(slot_offsets[end] - slot_offsets[start]);
                let (l, lr) = lens_rest.split_at_mut(end - start);
                let (f, fr) = flags_rest.split_at_mut(end - start);
                tasks.push((start, s, l, f));
                (slots_rest, lens_rest, flags_rest) = (sr, lr, fr);
                start = end;
            }
            let this = &*self;
            tasks.into_par_iter().for_each(|(start, s, l, f)| {
                let mut segments = Vec::new();
                let base = slot_offsets[start];
                for (k, v) in (start..start + l.len()).enumerate() {
                    let out = &mut s[slot_offsets[v] - base..slot_offsets[v + 1] - base];
                    if f[k] & FROZEN != 0 {
                        continue;
                    }
                    this.segments(v, &mut segments);
                    match chain(&segments, out) {
                        Some((len, boundary)) => {
                            l[k] = len as u32;
                            if boundary {
                                f[k] |= BOUNDARY;
                            }
                        }
                        None => f[k] |= FROZEN,
                    }
                }
            });
        }
        self.flags = block_flags;
        // Compact into the final CSR.
        let mut ring_offsets = Vec::with_capacity(n + 1);
        ring_offsets.push(0u32);
        let mut ring = Vec::with_capacity(lens.iter().map(|&l| l as usize).sum());
        for v in 0..n {
            ring.extend_from_slice(&slots[slot_offsets[v]..slot_offsets[v] + lens[v] as usize]);
            ring_offsets.push(ring.len() as u32);
        }
        self.ring_offsets = ring_offsets;
        self.ring = ring;
    }

    /// The ring segments `s_f → p_f` of vertex `v`, one per incident face (§2 step 1).
    fn segments(&self, v: usize, out: &mut Vec<(u32, u32)>) {
        out.clear();
        for &f in self.vertex_faces(v) {
            let corners = self.face(f as usize);
            let m = corners.len();
            for (c, &w) in corners.iter().enumerate() {
                if w as usize == v {
                    out.push((corners[(c + 1) % m], corners[(c + m - 1) % m]));
                }
            }
        }
    }

    /// Number of points the topology addresses.
    #[inline]
    pub fn len(&self) -> usize {
        self.point_count
    }

    /// True when the topology has no points (never for a successfully built `Stencils`).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.point_count == 0
    }

    /// Ordered neighbours `j_0 … j_{n−1}` of vertex `i` (empty for frozen vertices).
    #[inline]
    pub fn ring(&self, i: usize) -> &[u32] {
        &self.ring[self.ring_offsets[i] as usize..self.ring_offsets[i + 1] as usize]
    }

    /// The edge-ring distance of every vertex from the nearest of `sources` (breadth first), `u32::MAX` where none
    /// is within `limit` rings.
    pub fn ring_distances(&self, sources: impl IntoIterator<Item = usize>, limit: u32) -> Vec<u32> {
        let mut distance = vec![u32::MAX; self.len()];
        let mut frontier: Vec<usize> = sources.into_iter().collect();
        for &i in &frontier {
            distance[i] = 0;
        }
        let mut d = 0;
        while !frontier.is_empty() && d < limit {
            d += 1;
            let mut next = Vec::new();
            for &i in &frontier {
                for &j in self.ring(i) {
                    if distance[j as usize] == u32::MAX {
                        distance[j as usize] = d;
                        next.push(j as usize);
                    }
                }
            }
            frontier = next;
        }
        distance
    }

    /// Offset of vertex `i`'s ring in the flat spoke numbering used by per-spoke arrays.
    #[inline]
    pub fn ring_offset(&self, i: usize) -> usize {
        self.ring_offsets[i] as usize
    }

    /// Total number of spokes over all rings.
    #[inline]
    pub fn spoke_count(&self) -> usize {
        self.ring.len()
    }

    /// True when vertex `i`'s star is open (its ring starts and ends on boundary spokes).
    #[inline]
    pub fn is_boundary(&self, i: usize) -> bool {
        self.flags[i] & BOUNDARY != 0
    }

    /// True when vertex `i` has no well-defined star and never moves (A6, A27, A28).
    #[inline]
    pub fn is_frozen(&self, i: usize) -> bool {
        self.flags[i] & FROZEN != 0
    }

    /// Number of frozen vertices.
    pub fn frozen_count(&self) -> usize {
        self.flags.iter().filter(|&&f| f & FROZEN != 0).count()
    }

    /// Number of boundary vertices.
    pub fn boundary_count(&self) -> usize {
        self.flags.iter().filter(|&&f| f & BOUNDARY != 0).count()
    }

    /// Number of faces skipped because they repeat a vertex (A28; a warning, not an error).
    pub fn skipped_faces(&self) -> usize {
        self.skipped_faces
    }

    /// Number of faces.
    #[inline]
    pub fn face_count(&self) -> usize {
        self.face_offsets.len() - 1
    }

    /// Vertex indices of face `f` in winding order.
    #[inline]
    pub fn face(&self, f: usize) -> &[u32] {
        &self.face_indices[self.face_offsets[f] as usize..self.face_offsets[f + 1] as usize]
    }

    /// Faces incident to vertex `v` (faces that repeat a vertex are left out).
    #[inline]
    pub fn vertex_faces(&self, v: usize) -> &[u32] {
        &self.vertex_faces[self.vertex_face_offsets[v] as usize..self.vertex_face_offsets[v + 1] as usize]
    }

    /// Every undirected mesh edge once, as `(min, max)` vertex pairs, sorted.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut edges = Vec::with_capacity(self.face_indices.len());
        for f in 0..self.face_count() {
            let corners = self.face(f);
            for (c, &a) in corners.iter().enumerate() {
                let b = corners[(c + 1) % corners.len()];
                if a != b {
                    edges.push((a.min(b), a.max(b)));
                }
            }
        }
        edges.par_sort_unstable();
        edges.dedup();
        edges
    }

    /// Mean length of the mesh's edges on `points`, each undirected edge counted once (the unit of tolerances and
    /// reports). Walks the rings (each edge from its lower-index end, or from its only non-frozen end) instead of
    /// sorting the edge list; meshes with an edge between two frozen vertices take the sorted list of
    /// [`Stencils::edges`].
    pub fn mean_edge_length(&self, points: &[glam::DVec3]) -> f64 {
        let frozen_edge = (0..self.face_count()).any(|f| {
            let c = self.face(f);
            (0..c.len()).any(|k| self.is_frozen(c[k] as usize) && self.is_frozen(c[(k + 1) % c.len()] as usize))
        });
        let (sum, count) = if frozen_edge {
            let edges = self.edges();
            let sum = edges.iter().map(|&(a, b)| (points[a as usize] - points[b as usize]).length()).sum::<f64>();
            (sum, edges.len())
        } else {
            // Fixed blocks summed in order: rayon's adaptive split would make the rounding (and every result
            // scaled by this length) depend on the thread count and on scheduling.
            const BLOCK: usize = 4096;
            let partial: Vec<(f64, usize)> = (0..self.point_count.div_ceil(BLOCK))
                .into_par_iter()
                .map(|block| {
                    let (mut sum, mut count) = (0.0, 0usize);
                    for a in block * BLOCK..((block + 1) * BLOCK).min(self.point_count) {
                        for &b in self.ring(a) {
                            if (a as u32) < b || self.is_frozen(b as usize) {
                                sum += (points[a] - points[b as usize]).length();
                                count += 1;
                            }
                        }
                    }
                    (sum, count)
                })
                .collect();
            partial.iter().fold((0.0, 0), |x, y| (x.0 + y.0, x.1 + y.1))
        };
        if count == 0 { 0.0 } else { sum / count as f64 }
    }

    /// Heap bytes held by this topology.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.ring_offsets.len()
            + self.ring.len()
            + self.face_offsets.len()
            + self.face_indices.len()
            + self.vertex_face_offsets.len()
            + self.vertex_faces.len())
            + self.flags.len()
    }
}

fn has_repeat(corners: &[u32]) -> bool {
    if corners.len() <= 16 {
        corners.iter().enumerate().any(|(k, a)| corners[k + 1..].contains(a))
    } else {
        let mut sorted = corners.to_vec();
        sorted.sort_unstable();
        sorted.windows(2).any(|w| w[0] == w[1])
    }
}

/// Chain segments `(start, end)` into a ring (§2 step 2). Returns `(length, boundary)`, or `None` for an irregular
/// star (§2 step 3): a neighbour that starts or ends two segments, more than one open end, or more than one fan.
fn chain(segments: &[(u32, u32)], out: &mut [u32]) -> Option<(usize, bool)> {
    let n = segments.len();
    if n == 0 {
        return None;
    }
    for (k, &(a, b)) in segments.iter().enumerate() {
        if segments[k + 1..].iter().any(|&(a2, b2)| a2 == a || b2 == b) {
            return None;
        }
    }
    let open: Vec<u32> = segments.iter().map(|s| s.0).filter(|&a| !segments.iter().any(|s| s.1 == a)).collect();
    let (start, boundary) = match open.as_slice() {
        [] => (segments.iter().map(|s| s.0).min()?, false),
        [a] => (*a, true),
        _ => return None,
    };
    let mut len = 0;
    let mut current = start;
    out[len] = current;
    len += 1;
    let mut used = 0;
    while let Some(&(_, next)) = segments.iter().find(|s| s.0 == current) {
        used += 1;
        if next == start {
            break;
        }
        if len >= out.len() || used > n {
            return None;
        }
        out[len] = next;
        len += 1;
        current = next;
    }
    (used == n).then_some((len, boundary))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3×3 vertex grid of 2×2 quads, counter-clockwise, vertex `r*3+c`.
    fn grid() -> (Vec<i32>, Vec<i32>) {
        patchrelax_meshgen::quad_grid(3, 3, patchrelax_meshgen::Wrap::Open).into_parts()
    }

    #[test]
    fn interior_ring_is_counter_clockwise_from_smallest_neighbour() {
        let (c, i) = grid();
        let s = Stencils::from_polygons(&c, &i, 9).unwrap();
        assert_eq!(s.ring(4), &[1, 5, 7, 3]);
        assert!(!s.is_boundary(4));
    }

    #[test]
    fn boundary_ring_starts_and_ends_on_boundary_spokes() {
        let (c, i) = grid();
        let s = Stencils::from_polygons(&c, &i, 9).unwrap();
        assert_eq!(s.ring(1), &[2, 4, 0]);
        assert!(s.is_boundary(1));
        assert_eq!(s.ring(0), &[1, 3]);
        assert_eq!(s.boundary_count(), 8);
    }

    #[test]
    fn ring_is_independent_of_face_order_and_face_rotation() {
        let (c, i) = grid();
        let a = Stencils::from_polygons(&c, &i, 9).unwrap();
        let mut faces: Vec<Vec<i32>> = i.chunks(4).map(|f| f.to_vec()).collect();
        faces.reverse();
        for (k, f) in faces.iter_mut().enumerate() {
            f.rotate_left(k % 4);
        }
        let i2: Vec<i32> = faces.concat();
        let b = Stencils::from_polygons(&c, &i2, 9).unwrap();
        for v in 0..9 {
            assert_eq!(a.ring(v), b.ring(v), "vertex {v}");
        }
    }

    /// The sorted-edge mean, the definition `mean_edge_length` must equal.
    fn sorted_mean(s: &Stencils, p: &[glam::DVec3]) -> f64 {
        let e = s.edges();
        e.iter().map(|&(a, b)| (p[a as usize] - p[b as usize]).length()).sum::<f64>() / e.len() as f64
    }

    #[test]
    fn mean_edge_length_counts_every_edge_once() {
        let points: Vec<glam::DVec3> = (0..9)
            .map(|v| glam::DVec3::new((v % 3) as f64 * (1.0 + 0.3 * v as f64), (v / 3) as f64, 0.1 * v as f64))
            .collect();
        let (c, i) = grid();
        let s = Stencils::from_polygons(&c, &i, 9).unwrap();
        assert!((s.mean_edge_length(&points) - sorted_mean(&s, &points)).abs() < 1e-14);
        // Frozen vertices 1 and 4 share an edge: the ring walk cannot see it, the sorted list can.
        let mut flipped = i.clone();
        flipped[4..8].reverse();
        let s = Stencils::from_polygons(&c, &flipped, 9).unwrap();
        assert!(s.is_frozen(1) && s.is_frozen(4));
        assert!((s.mean_edge_length(&points) - sorted_mean(&s, &points)).abs() < 1e-14);
        // A frozen vertex next to movable ones (vertex 8 isolated by a repeated-vertex face elsewhere).
        let s = Stencils::from_polygons(&[3, 3], &[0, 1, 2, 2, 3, 3], 5).unwrap();
        let p: Vec<glam::DVec3> = (0..5).map(|v| glam::DVec3::new(v as f64, (v * v) as f64, 0.0)).collect();
        assert!((s.mean_edge_length(&p) - sorted_mean(&s, &p)).abs() < 1e-14);
    }

    #[test]
    fn inconsistent_winding_freezes_the_shared_edge() {
        let (c, mut i) = grid();
        i[4..8].reverse(); // flip face 1
        let s = Stencils::from_polygons(&c, &i, 9).unwrap();
        assert!(s.is_frozen(1) && s.is_frozen(4));
        assert!(!s.is_frozen(0));
    }

    #[test]
    fn edge_with_three_faces_freezes_its_vertices() {
        let s = Stencils::from_polygons(&[3, 3, 3], &[0, 1, 2, 1, 0, 3, 0, 1, 4], 5).unwrap();
        assert!(s.is_frozen(0) && s.is_frozen(1));
    }

    #[test]
    fn isolated_vertex_is_frozen_and_repeated_vertex_face_is_skipped() {
        let s = Stencils::from_polygons(&[3, 3], &[0, 1, 2, 2, 3, 3], 5).unwrap();
        assert!(s.is_frozen(4));
        assert_eq!(s.skipped_faces(), 1);
        assert!(s.is_frozen(3) && s.is_frozen(2));
        assert!(!s.is_frozen(0));
    }

    #[test]
    fn bad_topology_is_rejected_with_the_face_named() {
        assert_eq!(
            Stencils::from_polygons(&[3, 2], &[0, 1, 2, 0, 1], 3).unwrap_err(),
            Error::FaceTooSmall { face: 1, count: 2 }
        );
        assert_eq!(
            Stencils::from_polygons(&[3], &[0, 1, 7], 3).unwrap_err(),
            Error::IndexOutOfRange { face: 0, corner: 2, index: 7, point_count: 3 }
        );
        assert!(matches!(
            Stencils::from_polygons(&[3, 3], &[0, 1, 2], 3).unwrap_err(),
            Error::IndexCountMismatch { .. }
        ));
        assert!(matches!(Stencils::from_polygons(&[], &[], 3).unwrap_err(), Error::EmptyMesh(_)));
        assert!(matches!(Stencils::from_polygons(&[3], &[0, 1, 2], 0).unwrap_err(), Error::EmptyMesh(_)));
    }

    #[test]
    fn two_fans_sharing_a_vertex_are_frozen() {
        // Bow tie: two triangles touching at vertex 0 only.
        let s = Stencils::from_polygons(&[3, 3], &[0, 1, 2, 0, 3, 4], 5).unwrap();
        assert!(s.is_frozen(0));
        assert!(!s.is_frozen(1));
    }
}
