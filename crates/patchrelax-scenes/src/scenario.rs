//! The `Scenario` data type every generator returns — topology, rest, pose, optional ground truth and the method's
//! settings for it — and the `Size` knob (small for tests, large for the docs).

use glam::DVec3;
use patchrelax::{RestSettings, Settings, Stencils};
use patchrelax_render::{UpAxis, ViewDir};

/// How large a generated mesh is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Size {
    /// A few hundred points: fast enough for debug-mode tests.
    #[default]
    Small,
    /// A few thousand points: for the demo, the docs and the panels.
    Large,
}

impl Size {
    /// `small` or `large` depending on the size.
    pub fn pick<T>(self, small: T, large: T) -> T {
        match self {
            Size::Small => small,
            Size::Large => large,
        }
    }
}

/// The seed [`crate::all_scenarios`] uses.
pub const DEFAULT_SEED: u64 = 2018;

/// One test case of the talk's figures: a mesh, its rest ("baseline patch layout"), the pose to relax, and how.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Short identifier (`edge_flows`, `clumping`, `articulation`, `volume`); also the PNG file stem.
    pub name: String,
    /// One sentence: what the input is and what the method should do.
    pub description: String,
    /// USD `faceVertexCounts`.
    pub counts: Vec<i32>,
    /// USD `faceVertexIndices`.
    pub indices: Vec<i32>,
    /// Rest points (the method's rest / the Delta Mush bind pose).
    pub rest: Vec<DVec3>,
    /// Input points to relax.
    pub pose: Vec<DVec3>,
    /// The shape a perfect relaxation would produce, when one is known. Edge-length error and distance are measured
    /// against it (against `rest` otherwise).
    pub ground_truth: Option<Vec<DVec3>>,
    /// Points whose face orientations define "not inverted" (defaults to the ground truth, else the rest). Used where
    /// the pose is legitimately rotated away from the rest (articulation).
    pub orientation_reference: Option<Vec<DVec3>>,
    /// The method's rest settings for this scenario (shared by the variants).
    pub rest_settings: RestSettings,
    /// The method's settings for this scenario (`settings.iterations == iterations`).
    pub settings: Settings,
    /// Further settings of the method to report next to the main one, each with a row label.
    pub variants: Vec<(String, Settings)>,
    /// Iterations given to the method and to every iterative baseline.
    pub iterations: u32,
    /// Up axis of the points (for rendering).
    pub up_axis: UpAxis,
    /// View direction for the panel.
    pub view: ViewDir,
    /// Joint and rigid regions of a skinned pose (rigging scenes), for the region measures of `compare`.
    pub regions: Option<Regions>,
}

/// Where a skinned pose bends and where it is rigid, from its skin weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Regions {
    /// Vertices in a joint: inside a blend zone (no bone has the whole weight, or a neighbour follows another bone),
    /// or one ring from it. The joint edge error is measured on the edges between two of them.
    pub joint: Vec<bool>,
    /// Vertices three rings or more from any blend zone: a relaxation should leave them where the rig put them.
    pub rigid: Vec<bool>,
    /// The pose without cache noise, when the scene's pose has some: what rigid vertices are measured against.
    pub clean_pose: Option<Vec<DVec3>>,
}

impl Regions {
    /// Regions from per-vertex skin weights (one weight per bone, summing to 1).
    pub fn from_skin<const B: usize>(stencils: &Stencils, skin: &[[f64; B]]) -> Regions {
        let dominant = |w: &[f64; B]| (0..B).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
        let n = skin.len();
        let blend: Vec<bool> = (0..n)
            .map(|i| {
                let own = dominant(&skin[i]);
                skin[i][own] < 1.0 - 1e-9 || stencils.ring(i).iter().any(|&j| dominant(&skin[j as usize]) != own)
            })
            .collect();
        // Ring distance to the blend zone.
        let distance = stencils.ring_distances((0..n).filter(|&i| blend[i]), 3);
        Regions {
            joint: distance.iter().map(|&d| d <= 1).collect(),
            rigid: distance.iter().map(|&d| d >= 3).collect(),
            clean_pose: None,
        }
    }

    /// These regions with the noise-free pose of a noisy scene.
    pub fn with_clean_pose(self, clean: Vec<DVec3>) -> Regions {
        Regions { clean_pose: Some(clean), ..self }
    }

    /// Mean `|l / l_ref − 1|` over the edges between two joint vertices.
    pub fn joint_edge_error(&self, stencils: &Stencils, points: &[DVec3], reference: &[DVec3]) -> f64 {
        let (mut sum, mut count) = (0.0, 0usize);
        for (a, b) in stencils.edges() {
            let (a, b) = (a as usize, b as usize);
            if self.joint[a] && self.joint[b] {
                let l0 = (reference[a] - reference[b]).length();
                if l0 > 0.0 {
                    sum += ((points[a] - points[b]).length() / l0 - 1.0).abs();
                    count += 1;
                }
            }
        }
        sum / count.max(1) as f64
    }

    /// Mean distance of the rigid vertices from where the rig put them (the clean pose, else `pose`), in `unit`s.
    pub fn rigid_moved(&self, points: &[DVec3], pose: &[DVec3], unit: f64) -> f64 {
        let reference = self.clean_pose.as_deref().unwrap_or(pose);
        let (mut sum, mut count) = (0.0, 0usize);
        for i in (0..points.len()).filter(|&i| self.rigid[i]) {
            sum += (points[i] - reference[i]).length() / unit;
            count += 1;
        }
        sum / count.max(1) as f64
    }
}

impl Scenario {
    /// Edge stars of the topology. Panics only if a generator produced invalid topology (a bug).
    pub fn stencils(&self) -> Stencils {
        Stencils::from_polygons(&self.counts, &self.indices, self.rest.len()).expect("generated topology is valid")
    }

    /// Reference of edge-length error and distance: the ground truth, else the rest.
    pub fn reference(&self) -> &[DVec3] {
        self.ground_truth.as_deref().unwrap_or(&self.rest)
    }

    /// Reference of face orientation: `orientation_reference`, else [`Scenario::reference`].
    pub fn orientation(&self) -> &[DVec3] {
        self.orientation_reference.as_deref().unwrap_or(self.reference())
    }
}
