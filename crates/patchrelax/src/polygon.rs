//! USD-style polygon lists (`faceVertexCounts` + `faceVertexIndices`, docs/method.md §1): a panic-free walk over the
//! faces and the Newell normal of a polygon — the one definition of each, used by the core (the A11 normal
//! fallback, metrics), the USD crate's derived normals, the renderer and the scenes.

use glam::DVec3;

/// One item per entry of `counts`: the face's corner indices, or `None` once a negative count or an index overrun
/// makes the layout unknowable (every later face is `None` too).
pub fn polygons<'a>(counts: &'a [i32], indices: &'a [i32]) -> Polygons<'a> {
    Polygons { counts, indices, face: 0, offset: Some(0) }
}

/// Iterator behind [`polygons`].
#[derive(Clone, Debug)]
pub struct Polygons<'a> {
    counts: &'a [i32],
    indices: &'a [i32],
    face: usize,
    offset: Option<usize>,
}

impl<'a> Iterator for Polygons<'a> {
    type Item = Option<&'a [i32]>;

    fn next(&mut self) -> Option<Self::Item> {
        let &count = self.counts.get(self.face)?;
        self.face += 1;
        let corners = self.offset.and_then(|start| {
            let end = start.checked_add(usize::try_from(count).ok()?)?;
            Some((self.indices.get(start..end)?, end))
        });
        self.offset = corners.map(|(_, end)| end);
        Some(corners.map(|(c, _)| c))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.counts.len() - self.face;
        (left, Some(left))
    }
}

impl ExactSizeIterator for Polygons<'_> {}

/// Newell normal of a polygon given by its corners in winding order: its direction is the polygon's normal (right
/// hand rule) and its length twice its area, so sums over faces are area-weighted vertex normals. Zero for fewer
/// than three corners or a degenerate polygon.
#[inline]
pub fn newell_normal(corners: impl IntoIterator<Item = DVec3, IntoIter: Clone>) -> DVec3 {
    let it = corners.into_iter();
    let mut sum = DVec3::ZERO;
    let mut rest = it.clone();
    let Some(first) = rest.next() else { return sum };
    let mut previous = first;
    for p in rest {
        sum += previous.cross(p);
        previous = p;
    }
    sum + previous.cross(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walk_yields_each_face_and_stops_trusting_the_layout_after_an_overrun() {
        let faces: Vec<_> = polygons(&[3, 4], &[0, 1, 2, 2, 1, 3, 4]).collect();
        assert_eq!(faces, vec![Some(&[0, 1, 2][..]), Some(&[2, 1, 3, 4][..])]);
        let bad: Vec<_> = polygons(&[3, -1, 3], &[0, 1, 2, 3, 4, 5]).collect();
        assert_eq!(bad, vec![Some(&[0, 1, 2][..]), None, None]);
        let short: Vec<_> = polygons(&[3, 5], &[0, 1, 2, 3]).collect();
        assert_eq!(short, vec![Some(&[0, 1, 2][..]), None]);
    }

    #[test]
    fn newell_normal_is_twice_the_vector_area() {
        let square = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        assert!((newell_normal(square) - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-15);
        let tilted = [DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 3.0)];
        assert!((newell_normal(tilted) - DVec3::new(0.0, -6.0, 0.0)).length() < 1e-15);
        assert_eq!(newell_normal([DVec3::X, DVec3::Y]), DVec3::X.cross(DVec3::Y) + DVec3::Y.cross(DVec3::X));
        assert_eq!(newell_normal(std::iter::empty()), DVec3::ZERO);
    }
}
