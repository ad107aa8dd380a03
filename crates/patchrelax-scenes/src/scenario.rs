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
