//! Measurements of a point set against a reference on the same topology, for tests, the demo, comparison tables and
//! reports (the quantities behind docs/method.md §10's invariants and §11's comparisons).
//!
//! * [`edge_length_error`]: per edge `|l / l_ref − 1|` — mean, rms, max (zero-length reference edges skipped).
//! * [`inverted_faces`]: faces whose Newell normal points against the reference face's (`n · n_ref < 0`).
//! * [`signed_volume`] (divergence theorem over fan triangles, meaningful on closed meshes, see [`is_closed`]) and
//!   [`relative_volume_change`] `(V − V_ref) / V_ref`.
//! * [`displacement`]: max and mean `‖x_i − x_ref,i‖`.
//! * [`span_variation`]: how much the relative spacing of spans changed along edge loops of a quad mesh.
//! * [`Metrics::measure`] bundles them all; every result is `serde::Serialize` (camelCase fields).
//!
//! Points are any [`Point`] type (`points` and `reference` may differ), validated like the method's input (one per
//! mesh point, finite).

use crate::error::Result;
use crate::frame::newell_normal;
use crate::points::{Point, check_points};
use crate::stencil::Stencils;
use glam::DVec3;

/// Relative edge-length error against the reference, over the mesh edges with non-zero reference length.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct EdgeLengthError {
    /// Mean of `|l / l_ref − 1|`.
    pub mean: f64,
    /// Root mean square of `l / l_ref − 1`.
    pub rms: f64,
    /// Max of `|l / l_ref − 1|`.
    pub max: f64,
    /// Number of edges measured.
    pub edges: usize,
}

/// Distance of each point from its reference position.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Displacement {
    /// Max `‖x_i − x_ref,i‖`.
    pub max: f64,
    /// Mean `‖x_i − x_ref,i‖`.
    pub mean: f64,
}

/// Change of relative span spacing along the edge loops of a quad mesh (see [`span_variation`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct SpanVariation {
    /// Mean of `|ln(r / r_ref)|` over all samples (0 when there are none).
    pub mean: f64,
    /// Max of `|ln(r / r_ref)|`.
    pub max: f64,
    /// Number of (vertex, direction) samples.
    pub samples: usize,
}

/// Every metric of a point set against a reference.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Metrics {
    /// Relative edge-length error.
    pub edge_length: EdgeLengthError,
    /// Faces inverted against the reference.
    pub inverted_faces: usize,
    /// True when the topology has no boundary vertices (volumes are meaningful).
    pub closed: bool,
    /// Signed enclosed volume of the points (meaningful only when `closed`).
    pub volume: f64,
    /// Signed enclosed volume of the reference.
    pub reference_volume: f64,
    /// `(V − V_ref) / V_ref`; `None` when the mesh is open or the reference volume is 0.
    pub volume_change: Option<f64>,
    /// Point displacement from the reference.
    pub displacement: Displacement,
    /// Span-spacing change along quad edge loops.
    pub span_variation: SpanVariation,
}

impl Metrics {
    /// Measure `points` against `reference` (both one per mesh point). Fails on a wrong count or non-finite points.
    pub fn measure<P: Point, Q: Point>(stencils: &Stencils, points: &[P], reference: &[Q]) -> Result<Metrics> {
        let x = check_points("points", points, stencils.len())?;
        let r = check_points("reference", reference, stencils.len())?;
        let closed = is_closed(stencils);
        let (volume, reference_volume) = (volume_of(stencils, &x), volume_of(stencils, &r));
        Ok(Metrics {
            edge_length: edge_error(stencils, &x, &r),
            inverted_faces: inverted(stencils, &x, &r),
            closed,
            volume,
            reference_volume,
            volume_change: if closed { volume_change(volume, reference_volume) } else { None },
            displacement: displacement_of(&x, &r),
            span_variation: span_of(stencils, &x, &r),
        })
    }
}

/// Relative edge-length error `|l / l_ref − 1|` over every mesh edge (zero-length reference edges skipped).
pub fn edge_length_error<P: Point, Q: Point>(
    stencils: &Stencils,
    points: &[P],
    reference: &[Q],
) -> Result<EdgeLengthError> {
    let x = check_points("points", points, stencils.len())?;
    let r = check_points("reference", reference, stencils.len())?;
    Ok(edge_error(stencils, &x, &r))
}

/// Number of faces whose Newell normal on `points` points against the one on `reference` (`n · n_ref < 0`);
/// degenerate faces (zero normal on either side) are not counted.
pub fn inverted_faces<P: Point, Q: Point>(stencils: &Stencils, points: &[P], reference: &[Q]) -> Result<usize> {
    let x = check_points("points", points, stencils.len())?;
    let r = check_points("reference", reference, stencils.len())?;
    Ok(inverted(stencils, &x, &r))
}

/// True when the topology has no boundary vertices, i.e. the surface is closed and volumes are meaningful. Frozen
/// (non-manifold) stars carry no boundary flag and are not inspected.
pub fn is_closed(stencils: &Stencils) -> bool {
    stencils.boundary_count() == 0
}

/// Signed enclosed volume `V = (1/6) Σ_faces Σ_fan (p_0 · (p_k × p_{k+1}))`, the divergence theorem over the fan
/// triangles `(c_0, c_k, c_{k+1})` of every face, measured about the points' centroid (exact for any origin on a
/// closed mesh, better conditioned). Positive for outward winding; meaningful only when [`is_closed`].
pub fn signed_volume<P: Point>(stencils: &Stencils, points: &[P]) -> Result<f64> {
    let x = check_points("points", points, stencils.len())?;
    Ok(volume_of(stencils, &x))
}

/// Signed relative volume change `(V − V_ref) / V_ref`; `None` when the mesh is open or `V_ref = 0`.
pub fn relative_volume_change<P: Point, Q: Point>(
    stencils: &Stencils,
    points: &[P],
    reference: &[Q],
) -> Result<Option<f64>> {
    let x = check_points("points", points, stencils.len())?;
    let r = check_points("reference", reference, stencils.len())?;
    Ok(if is_closed(stencils) { volume_change(volume_of(stencils, &x), volume_of(stencils, &r)) } else { None })
}

/// Max and mean distance between corresponding points.
pub fn displacement<P: Point, Q: Point>(stencils: &Stencils, points: &[P], reference: &[Q]) -> Result<Displacement> {
    let x = check_points("points", points, stencils.len())?;
    let r = check_points("reference", reference, stencils.len())?;
    Ok(displacement_of(&x, &r))
}

/// Span variation along the edge loops of a quad mesh.
///
/// For every non-frozen interior vertex of valence 4 with ring `j_0 j_1 j_2 j_3` (§2 order, so `j_0 j_2` and
/// `j_1 j_3` are the two edge-loop directions through it), and each direction `d ∈ {0, 1}`, the ratio of the two
/// opposite spoke lengths `r_d = ‖e_d‖ / ‖e_{d+2}‖` is compared with the same ratio on the reference:
/// one sample `|ln(r_d / r_d,ref)|`. 0 means every vertex kept its relative position between its two loop
/// neighbours (e.g. under any similarity transform, or a uniform scale of one direction), `ln 2` a span ratio
/// doubled. Samples with a zero-length spoke on either side are skipped; other valences are ignored.
pub fn span_variation<P: Point, Q: Point>(stencils: &Stencils, points: &[P], reference: &[Q]) -> Result<SpanVariation> {
    let x = check_points("points", points, stencils.len())?;
    let r = check_points("reference", reference, stencils.len())?;
    Ok(span_of(stencils, &x, &r))
}

fn edge_error(stencils: &Stencils, x: &[DVec3], r: &[DVec3]) -> EdgeLengthError {
    let (mut sum, mut sq, mut max, mut edges) = (0.0, 0.0, 0.0f64, 0usize);
    for (a, b) in stencils.edges() {
        let (a, b) = (a as usize, b as usize);
        let l_ref = (r[a] - r[b]).length();
        if l_ref <= 0.0 {
            continue;
        }
        let e = ((x[a] - x[b]).length() / l_ref - 1.0).abs();
        sum += e;
        sq += e * e;
        max = max.max(e);
        edges += 1;
    }
    if edges == 0 {
        return EdgeLengthError::default();
    }
    EdgeLengthError { mean: sum / edges as f64, rms: (sq / edges as f64).sqrt(), max, edges }
}

fn face_normal(stencils: &Stencils, x: &[DVec3], f: usize) -> DVec3 {
    newell_normal(stencils.face(f).iter().map(|&v| x[v as usize]))
}

fn inverted(stencils: &Stencils, x: &[DVec3], r: &[DVec3]) -> usize {
    (0..stencils.face_count()).filter(|&f| face_normal(stencils, x, f).dot(face_normal(stencils, r, f)) < 0.0).count()
}

fn volume_of(stencils: &Stencils, x: &[DVec3]) -> f64 {
    let origin = x.iter().sum::<DVec3>() / x.len().max(1) as f64;
    let mut six_v = 0.0;
    for f in 0..stencils.face_count() {
        let corners = stencils.face(f);
        let p0 = x[corners[0] as usize] - origin;
        for w in corners[1..].windows(2) {
            six_v += p0.dot((x[w[0] as usize] - origin).cross(x[w[1] as usize] - origin));
        }
    }
    six_v / 6.0
}

fn volume_change(volume: f64, reference: f64) -> Option<f64> {
    (reference != 0.0).then(|| (volume - reference) / reference)
}

fn displacement_of(x: &[DVec3], r: &[DVec3]) -> Displacement {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (a, b) in x.iter().zip(r) {
        let d = (*a - *b).length();
        sum += d;
        max = max.max(d);
    }
    Displacement { max, mean: if x.is_empty() { 0.0 } else { sum / x.len() as f64 } }
}

fn span_of(stencils: &Stencils, x: &[DVec3], r: &[DVec3]) -> SpanVariation {
    let (mut sum, mut max, mut samples) = (0.0, 0.0f64, 0usize);
    for i in 0..stencils.len() {
        let ring = stencils.ring(i);
        if ring.len() != 4 || stencils.is_boundary(i) || stencils.is_frozen(i) {
            continue;
        }
        let spoke = |p: &[DVec3], k: usize| (p[ring[k] as usize] - p[i]).length();
        for d in 0..2 {
            let (a, b, a_ref, b_ref) = (spoke(x, d), spoke(x, d + 2), spoke(r, d), spoke(r, d + 2));
            if a <= 0.0 || b <= 0.0 || a_ref <= 0.0 || b_ref <= 0.0 {
                continue;
            }
            let v = ((a / b) / (a_ref / b_ref)).ln().abs();
            sum += v;
            max = max.max(v);
            samples += 1;
        }
    }
    SpanVariation { mean: if samples == 0 { 0.0 } else { sum / samples as f64 }, max, samples }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::fixtures::{grid, unit_cube, uv_sphere};

    #[test]
    fn unit_cube_has_volume_one_anywhere() {
        let (stencils, cube) = unit_cube();
        assert!(is_closed(&stencils));
        assert!((signed_volume(&stencils, &cube).unwrap() - 1.0).abs() < 1e-15);
        let moved: Vec<DVec3> = cube.iter().map(|p| *p + DVec3::new(100.0, -7.0, 3.0)).collect();
        assert!((signed_volume(&stencils, &moved).unwrap() - 1.0).abs() < 1e-12);
        let doubled: Vec<DVec3> = cube.iter().map(|p| *p * 2.0).collect();
        let change = relative_volume_change(&stencils, &doubled, &cube).unwrap().unwrap();
        assert!((change - 7.0).abs() < 1e-12);
    }

    #[test]
    fn sphere_volume_approaches_four_thirds_pi_and_open_mesh_has_no_volume_change() {
        let (stencils, sphere) = uv_sphere(64, 128);
        let v = signed_volume(&stencils, &sphere).unwrap();
        assert!((v / (4.0 / 3.0 * std::f64::consts::PI) - 1.0).abs() < 2e-3, "{v}");
        let (open, points) = grid(3, 3, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        assert!(!is_closed(&open));
        assert_eq!(relative_volume_change(&open, &points, &points).unwrap(), None);
    }

    #[test]
    fn one_flipped_face_is_counted() {
        let stencils = Stencils::from_polygons(&[3, 3], &[0, 1, 2, 1, 3, 2], 4).unwrap();
        let reference = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let mut points = reference;
        points[3] = [0.2, 0.2, 0.0];
        assert_eq!(inverted_faces(&stencils, &points, &reference).unwrap(), 1);
        assert_eq!(inverted_faces(&stencils, &reference, &reference).unwrap(), 0);
    }

    #[test]
    fn edge_error_of_a_scaled_mesh_is_scale_minus_one() {
        let (stencils, reference) = uv_sphere(6, 9);
        let scaled: Vec<DVec3> = reference.iter().map(|p| *p * 1.5 + DVec3::X).collect();
        let e = edge_length_error(&stencils, &scaled, &reference).unwrap();
        assert_eq!(e.edges, stencils.edges().len());
        for v in [e.mean, e.rms, e.max] {
            assert!((v - 0.5).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn zero_length_reference_edges_are_skipped() {
        let stencils = Stencils::from_polygons(&[3], &[0, 1, 2], 3).unwrap();
        let reference = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        let e = edge_length_error(&stencils, &points, &reference).unwrap();
        // Edges 0–2 (1 → 2) and 1–2 (1 → √5); edge 0–1 has zero reference length.
        assert_eq!(e.edges, 2);
        assert!((e.max - (5f64.sqrt() - 1.0)).abs() < 1e-15);
        assert!((e.mean - 0.5 * (1.0 + 5f64.sqrt() - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn displacement_of_a_translation_is_its_length() {
        let (stencils, reference) = unit_cube();
        let moved: Vec<DVec3> = reference.iter().map(|p| *p + DVec3::new(3.0, 4.0, 0.0)).collect();
        let d = displacement(&stencils, &moved, &reference).unwrap();
        assert!((d.max - 5.0).abs() < 1e-15 && (d.mean - 5.0).abs() < 1e-15);
    }

    #[test]
    fn span_variation_reports_a_doubled_span_ratio() {
        // One interior vertex (4) with ring S, E, N, W. Columns at x = 0, 1, 3: E spoke 2, W spoke 1.
        let (stencils, reference) = grid(3, 3, |c, r| DVec3::new(c as f64, r as f64, 0.0));
        let (_, points) = grid(3, 3, |c, r| DVec3::new([0.0, 1.0, 3.0][c], r as f64, 0.0));
        let s = span_variation(&stencils, &points, &reference).unwrap();
        assert_eq!(s.samples, 2);
        assert!((s.max - 2f64.ln()).abs() < 1e-15 && (s.mean - 0.5 * 2f64.ln()).abs() < 1e-15, "{s:?}");
        // A similarity (and a stretch of one direction) keeps every ratio.
        let stretched: Vec<DVec3> = reference.iter().map(|p| DVec3::new(3.0 * p.x, -0.5 * p.y, 2.0)).collect();
        assert_eq!(span_variation(&stencils, &stretched, &reference).unwrap().max, 0.0);
    }

    #[test]
    fn measure_bundles_every_metric_and_is_zero_against_itself() {
        let (stencils, sphere) = uv_sphere(8, 12);
        let m = Metrics::measure(&stencils, &sphere, &sphere).unwrap();
        assert!(m.closed && m.volume > 0.0 && m.volume == m.reference_volume);
        assert_eq!(m.volume_change, Some(0.0));
        assert_eq!((m.inverted_faces, m.edge_length.max, m.displacement.max, m.span_variation.max), (0, 0.0, 0.0, 0.0));
        assert!(m.span_variation.samples > 0);
        let f32_points: Vec<[f32; 3]> = sphere.iter().map(|p| p.as_vec3().to_array()).collect();
        assert!(Metrics::measure(&stencils, &f32_points, &sphere).unwrap().displacement.max < 1e-6);
        assert!(Metrics::measure(&stencils, &sphere[1..], &sphere).is_err());
    }

    #[test]
    fn no_nan_on_degenerate_input() {
        let (stencils, reference) = uv_sphere(6, 8);
        let collapsed = vec![DVec3::ONE; stencils.len()];
        for (a, b) in [(&collapsed, &reference), (&reference, &collapsed), (&collapsed, &collapsed)] {
            let m = Metrics::measure(&stencils, a, b).unwrap();
            let values = [m.edge_length.mean, m.edge_length.rms, m.edge_length.max, m.volume, m.displacement.mean];
            assert!(values.iter().chain([m.span_variation.mean, m.span_variation.max].iter()).all(|v| v.is_finite()));
            assert!(m.volume_change.is_none_or(f64::is_finite));
        }
    }
}
