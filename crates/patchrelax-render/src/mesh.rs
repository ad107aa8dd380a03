//! `MeshRef`, a borrowed USD-style polygon mesh, with validation, bounds and a
//! panic-free walk over its polygons.

use patchrelax::polygon::Polygons;
use std::fmt;

/// A borrowed polygon mesh in USD layout: `face_vertex_counts[f]` consecutive entries
/// of `face_vertex_indices` are the corners of face `f` (triangles, quads, n-gons).
#[derive(Clone, Copy, Debug)]
pub struct MeshRef<'a> {
    pub points: &'a [[f64; 3]],
    pub face_vertex_counts: &'a [i32],
    pub face_vertex_indices: &'a [i32],
}

/// The first structural problem [`MeshRef::validate`] finds.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// No points or no faces.
    Empty,
    /// A face has a negative vertex count.
    NegativeCount { face: usize, count: i32 },
    /// A face has fewer than 3 vertices.
    TooFewVertices { face: usize, count: i32 },
    /// The counts need more indices than `face_vertex_indices` holds.
    IndicesOverrun { face: usize, needed: usize, available: usize },
    /// `face_vertex_indices` holds more entries than the counts use.
    TrailingIndices { used: usize, available: usize },
    /// A face refers to a point that does not exist.
    IndexOutOfRange { face: usize, index: i32, points: usize },
    /// A point has a NaN or infinite coordinate.
    NonFinitePoint { point: usize },
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::Empty => write!(f, "mesh has no points or no faces"),
            MeshError::NegativeCount { face, count } => {
                write!(f, "face {face} has negative vertex count {count}")
            }
            MeshError::TooFewVertices { face, count } => {
                write!(f, "face {face} has only {count} vertices")
            }
            MeshError::IndicesOverrun { face, needed, available } => {
                write!(f, "face {face} needs {needed} indices but only {available} are given")
            }
            MeshError::TrailingIndices { used, available } => {
                write!(f, "face counts use {used} of {available} indices")
            }
            MeshError::IndexOutOfRange { face, index, points } => {
                write!(f, "face {face} uses index {index} of {points} points")
            }
            MeshError::NonFinitePoint { point } => {
                write!(f, "point {point} has a non-finite coordinate")
            }
        }
    }
}

impl std::error::Error for MeshError {}

impl<'a> MeshRef<'a> {
    /// Checks the whole mesh and reports the first problem found. Rendering does not
    /// require this: it skips what it cannot draw (see the crate docs).
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.points.is_empty() || self.face_vertex_counts.is_empty() {
            return Err(MeshError::Empty);
        }
        if let Some(point) = self.points.iter().position(|p| !crate::vecmath::is_finite(*p)) {
            return Err(MeshError::NonFinitePoint { point });
        }
        let mut used = 0usize;
        for (face, &count) in self.face_vertex_counts.iter().enumerate() {
            let n = usize::try_from(count).map_err(|_| MeshError::NegativeCount { face, count })?;
            if n < 3 {
                return Err(MeshError::TooFewVertices { face, count });
            }
            let available = self.face_vertex_indices.len();
            let end = used.saturating_add(n);
            let Some(corners) = self.face_vertex_indices.get(used..end) else {
                return Err(MeshError::IndicesOverrun { face, needed: end, available });
            };
            if let Some(&index) = corners.iter().find(|&&i| self.resolve(i).is_none()) {
                return Err(MeshError::IndexOutOfRange { face, index, points: self.points.len() });
            }
            used = end;
        }
        if used != self.face_vertex_indices.len() {
            return Err(MeshError::TrailingIndices { used, available: self.face_vertex_indices.len() });
        }
        Ok(())
    }

    /// Axis-aligned bounds of the finite points, or `None` if there are none.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut finite = self.points.iter().filter(|p| crate::vecmath::is_finite(**p));
        let first = *finite.next()?;
        Some(finite.fold((first, first), |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        }))
    }

    /// `index` as a position in `points`, if it is in range.
    pub(crate) fn resolve(&self, index: i32) -> Option<usize> {
        usize::try_from(index).ok().filter(|&i| i < self.points.len())
    }

    /// The point at `index`, if it is in range and finite.
    pub(crate) fn point(&self, index: i32) -> Option<[f64; 3]> {
        let p = self.points[self.resolve(index)?];
        crate::vecmath::is_finite(p).then_some(p)
    }

    /// One item per entry of `face_vertex_counts`: the face's corner indices, or
    /// `None` once a negative count or an index overrun makes the layout unknowable
    /// (the core's polygon walk).
    pub(crate) fn polygons(&self) -> Polygons<'a> {
        patchrelax::polygon::polygons(self.face_vertex_counts, self.face_vertex_indices)
    }
}
