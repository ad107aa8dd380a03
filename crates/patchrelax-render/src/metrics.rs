//! Per-face edge-length distortion: mean log2 ratio of posed to rest edge lengths,
//! the usual input for the diverging colour map.

use crate::mesh::MeshRef;
use crate::vecmath::{length, sub};

/// Each edge's `log2(len_pose / len_rest)` is clamped to `±MAX_LOG2_RATIO`, so a
/// collapsed (zero-length) posed edge gives a large finite value instead of `-inf`.
pub const MAX_LOG2_RATIO: f64 = 10.0;

/// Per face (one value per entry of `face_vertex_counts`), the mean over its polygon
/// edges of `log2(len_pose / len_rest)`; an edge whose rest length is zero contributes
/// 0. `rest_points` is indexed like `mesh.points`. A face that cannot be evaluated
/// (fewer than 3 corners, an index out of range in either point array, a non-finite
/// point, or an unlocatable face after a bad count) gets `NaN`, which [`crate::render`]
/// draws in a neutral "no data" grey.
pub fn edge_length_log_ratio(mesh: &MeshRef, rest_points: &[[f64; 3]]) -> Vec<f64> {
    let rest = MeshRef { points: rest_points, ..*mesh };
    mesh.polygons().map(|corners| corners.and_then(|c| face_log_ratio(mesh, &rest, c)).unwrap_or(f64::NAN)).collect()
}

fn face_log_ratio(pose: &MeshRef, rest: &MeshRef, corners: &[i32]) -> Option<f64> {
    if corners.len() < 3 {
        return None;
    }
    let mut sum = 0.0;
    for (k, &a) in corners.iter().enumerate() {
        let b = corners[(k + 1) % corners.len()];
        let len_pose = length(sub(pose.point(a)?, pose.point(b)?));
        let len_rest = length(sub(rest.point(a)?, rest.point(b)?));
        if len_rest > 0.0 {
            sum += (len_pose / len_rest).log2().clamp(-MAX_LOG2_RATIO, MAX_LOG2_RATIO);
        }
    }
    Some(sum / corners.len() as f64)
}
