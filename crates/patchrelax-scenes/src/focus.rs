//! Where to look in each scenario: the region of interest its panel shows in a close-up row (the elbow of the
//! articulation, the worst clump of the cloth and of the sphere, the dense border of the edge-flows sheet), with a
//! view direction that sees it. Fixed regions come from the generators' constants; the clumps are found in the
//! data (the most compressed input face against the reference), so they follow the seed.

use crate::scenario::Scenario;
use glam::DVec3;
use patchrelax_render::{MeshRef, ViewDir, edge_length_log_ratio};

/// A region of interest: a ball seen from `view`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Focus {
    /// What the region is, for captions ("elbow", "worst clump", …).
    pub name: &'static str,
    pub center: [f64; 3],
    pub radius: f64,
    pub view: ViewDir,
}

/// The close-up region of `scenario`, or `None` for a scenario without one.
pub fn focus(scenario: &Scenario) -> Option<Focus> {
    match scenario.name.as_str() {
        // The joint sits at the origin (articulation.rs), the second bone runs along +y; the tube's radius is at most
        // 0.45 · 1.12, so this ball holds the bend, the torn outside (+x, −y) and the folded inside.
        "articulation" => Some(Focus { name: "elbow", center: [0.1, -0.1, 0.0], radius: 0.75, view: scenario.view }),
        // The limb's elbow pivots at the origin (limb.rs); the forearm turns towards +y.
        "limb" => Some(Focus { name: "elbow", center: [0.0, 0.15, 0.0], radius: 0.7, view: scenario.view }),
        // The tube's joint pivots at x = 3 (tube.rs, radius 0.5, blend ±1); the second bone turns towards +y.
        "tube" => Some(Focus { name: "joint", center: [3.0, 0.3, 0.0], radius: 0.9, view: scenario.view }),
        // The densest columns run along x = −1 (edge_flows.rs: the sheet spans x in [−1, 1], y in [−0.6, 0.6]).
        "edge_flows" => {
            Some(Focus { name: "dense border", center: [-0.72, 0.0, 0.0], radius: 0.4, view: scenario.view })
        }
        "clumping" => worst_clump(scenario, 0.25).map(|(center, radius)| Focus {
            name: "worst clump",
            center,
            radius,
            view: scenario.view,
        }),
        // On the sphere the clump may face away from the overview's camera: look at it from outside, along the
        // normal (Y up: azimuth from +Z towards +X, elevation towards +Y).
        "volume" => worst_clump(scenario, 0.3).map(|(center, radius)| {
            let d = DVec3::from_array(center).normalize_or(DVec3::Z);
            let view = ViewDir::Orbit {
                azimuth_deg: d.x.atan2(d.z).to_degrees(),
                elevation_deg: d.y.clamp(-1.0, 1.0).asin().to_degrees(),
            };
            Focus { name: "worst clump", center, radius, view }
        }),
        _ => None,
    }
}

/// The input-pose centroid of the face whose edges are most compressed against the reference, and a radius of
/// `fraction` × the input's largest bounding-box side.
fn worst_clump(scenario: &Scenario, fraction: f64) -> Option<([f64; 3], f64)> {
    let pose: Vec<[f64; 3]> = scenario.pose.iter().map(|p| p.to_array()).collect();
    let reference: Vec<[f64; 3]> = scenario.reference().iter().map(|p| p.to_array()).collect();
    let mesh = MeshRef { points: &pose, face_vertex_counts: &scenario.counts, face_vertex_indices: &scenario.indices };
    let ratios = edge_length_log_ratio(&mesh, &reference);
    let (face, _) = ratios.iter().enumerate().filter(|(_, v)| v.is_finite()).min_by(|a, b| a.1.total_cmp(b.1))?;
    let start: usize = scenario.counts[..face].iter().map(|&c| c as usize).sum();
    let corners = &scenario.indices[start..start + scenario.counts[face] as usize];
    let center = corners.iter().map(|&v| scenario.pose[v as usize]).sum::<DVec3>() / corners.len() as f64;
    let (lo, hi) = scenario.pose.iter().fold((DVec3::MAX, DVec3::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    Some((center.to_array(), fraction * (hi - lo).max_element()))
}
