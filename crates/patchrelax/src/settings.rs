//! Parameters of the relaxation (docs/method.md §1, §12) and their validation.

pub mod table;

use crate::error::{Error, Result};

/// How the per-vertex rotation `R_i` that carries the rest offset onto the pose is estimated (§5, A10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotationMode {
    /// `R_i = F_i F̂_iᵀ` from orthonormal frames (normal + anchor spoke tangent). The talk's reading.
    #[default]
    Frames,
    /// Best-fit rotation (Kabsch with a normal regulariser) of the pose spokes onto the rest spokes. About 3× slower
    /// than `Frames`; restores heavily folded poses better (no single spoke decides `R`).
    Fit,
}

/// Which spoke defines the frame tangent and the decal chart's x-axis (A9, §13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Anchor {
    /// The first non-degenerate rest spoke in ring order (the literal §5).
    First,
    /// The first rest spoke in ring order whose tangential fraction `‖ê − (ê·n̂)n̂‖ / ‖ê‖` is at least 0.99 of the
    /// largest (§13 lead 1): a spoke nearly parallel to the normal cannot swing the frame, and on smooth stars, where
    /// every spoke is nearly tangential, the literal first spoke is kept (`stabilise::anchor`).
    #[default]
    Tangential,
}

/// How the surface-constrained (volume control) target of §7 is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceMode {
    /// The surface share moves each vertex within the tangent plane it had in the input pose (the 3D step without
    /// its component along the input vertex normal), so it cannot shrink the surface to first order; it transfers the
    /// rest offset's tangential part and a share `1 − β^20` of its normal part. The normal direction keeps its 3D
    /// restoring force through the `(1 − β)` share. Stable on every row of the §13 table (see the crate README).
    #[default]
    Tangent,
    /// §7 literally: the displacement recomputed in the pose decal chart and lifted onto the star's wedge
    /// triangles. Neutral along the normal, so on curved meshes the surface drifts with K (§13).
    Lift,
}

/// Weights of boundary stars (§4, A1, A18, §13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoundaryWeights {
    /// The rest-layout transfer of a boundary star uses weights computed on its half-disk chart mirrored across the
    /// boundary (folded back onto the real spokes), which couples boundary loops to the interior; the smoothing
    /// share `(1 − α)` keeps the literal half-disk weights, so boundaries still slide at α = 0.
    Mirrored,
    /// The half-disk chart's own weights for everything (§4 literally; inward spokes get ~0 weight, A1).
    HalfDisk,
    /// Mirrored weights only on *curled* boundary stars, whose half-disk rest offset `|v̂|` is more than
    /// [`crate::stabilise::boundary::CURL`] of their mean spoke (the eye rims that drift, §13: ≈ 0.45); half-disk
    /// weights elsewhere, e.g. on a flat border, where `v̂ ≈ 0` gives the drift nothing to act on and the half-disk
    /// weights converge faster (clumping K = 100 edge error 0.108 → 0.090, the literal method's).
    #[default]
    Curled,
}

/// What the rest precompute depends on: owned by [`crate::Rest`] (built with it, fixed for its lifetime), so a
/// relaxation cannot run with settings its rest was not made for. `RestSettings::default()` is the stable
/// production configuration; [`RestSettings::literal`] is §3–§8 exactly as the talk describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct RestSettings {
    /// Rotation estimate (default frames).
    pub rotation_mode: RotationMode,
    /// Anchor spoke rule (default tangential; literal: first).
    pub anchor: Anchor,
    /// Boundary star weights (default curled; literal: half-disk).
    pub boundary_weights: BoundaryWeights,
    // --- shape-preserving modeling mode (`shape.rs`) ---
    /// Layout prefilter (default 0 = off): the number of Taubin λ|μ pairs (uniform Laplacian, λ ½, μ −0.53,
    /// boundary vertices kept) the rest points are filtered with before the weights, frames and offsets are
    /// computed. In modeling mode the rest is the noisy input itself and span-aware weights would keep its jitter as
    /// intended spacing; the filtered layout keeps the graded spacing and drops the jitter. About the iteration count.
    pub layout_prefilter: u32,
}

impl RestSettings {
    /// The rest part of the method exactly as docs/method.md §3–§8 has it (first-spoke anchor, half-disk weights).
    pub fn literal() -> Self {
        RestSettings { anchor: Anchor::First, boundary_weights: BoundaryWeights::HalfDisk, ..RestSettings::default() }
    }
}

/// Acceleration of the Jacobi fixed-point iteration (`accelerate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Acceleration {
    /// Nesterov where the iteration has a limit to reach (α > 0: rigging and cleanup, with the rigid hold), plain
    /// iterations at α = 0, where the iteration count is the amount of smoothing.
    #[default]
    Auto,
    /// Plain Jacobi iterations (§8 as the talk describes it).
    Off,
    /// Nesterov momentum with gradient and residual restart.
    Nesterov,
}

impl Acceleration {
    /// True when a run with these settings uses momentum.
    pub fn momentum(s: &Settings) -> bool {
        match s.acceleration {
            Acceleration::Auto => s.alpha > 0.0,
            Acceleration::Off => false,
            Acceleration::Nesterov => true,
        }
    }
}

/// How the rest layout is carried onto the pose in the transfer term `α R v̂` of the displacement (§6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    /// Each rest spoke is carried by the mean rotation of its two ends, `Σ_k w_k ½(R_i ⊕ R_j) ê_k` (as rigid as
    /// possible per edge): a bent joint keeps its edge lengths instead of inflating, so the iteration has a limit
    /// worth reaching (`stabilise::spokes`). Equal to `R v̂` wherever neighbouring rotations agree.
    #[default]
    Spokes,
    /// The whole rest offset by one rotation, `R_i v̂_i` (§6 literally; with rotation smoothing, `R̄_i v̂_i`).
    Offset,
}

/// What the per-vertex mask `m_i` means (`Settings::mask`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaskMode {
    /// A painted value is that fraction of the effect, as Maya deltaMush and Blender Corrective Smooth weights are:
    /// the relaxation runs with the vertices of mask 0 held in place (pins) and the others free, and its result is
    /// blended per vertex, `output = input + m_i (relaxed − input)`. A painted 0.5 on a noisy Suzanne: 50 % of the
    /// full effect at 10, 40 and 100 iterations (`tests/mask_mode.rs`).
    #[default]
    Blend,
    /// The mask scales each iteration's step, `y_i = x_i + m_i (x_new − x_i)` (A22): a fractional mask slows the
    /// iteration, so a painted 0.5 gives nearly the whole effect once it has run (the same Suzanne: 91 % at 10
    /// iterations, 98 % at 40 and 100).
    Step,
}

/// The names of a settings enum, one table serving every front end (schema reader, CLI, C++ and Python): the
/// lower-case words used in USD attributes, JSON and keyword arguments.
pub trait Named: Sized + Copy + 'static {
    /// Every value with its name.
    const NAMES: &'static [(&'static str, Self)];

    /// The value's name.
    fn name(self) -> &'static str
    where
        Self: PartialEq,
    {
        Self::NAMES.iter().find(|(_, v)| *v == self).map_or("", |(n, _)| n)
    }

    /// The value named `name`, if any.
    fn parse(name: &str) -> Option<Self> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }

    /// The accepted names, quoted and comma-separated (for error messages).
    fn choices() -> String {
        Self::NAMES.iter().map(|(n, _)| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
    }
}

impl Named for RotationMode {
    const NAMES: &'static [(&'static str, Self)] = &[("frames", RotationMode::Frames), ("fit", RotationMode::Fit)];
}

impl Named for Anchor {
    const NAMES: &'static [(&'static str, Self)] = &[("tangential", Anchor::Tangential), ("first", Anchor::First)];
}

impl Named for SurfaceMode {
    const NAMES: &'static [(&'static str, Self)] = &[("tangent", SurfaceMode::Tangent), ("lift", SurfaceMode::Lift)];
}

impl Named for Acceleration {
    const NAMES: &'static [(&'static str, Self)] =
        &[("auto", Acceleration::Auto), ("off", Acceleration::Off), ("nesterov", Acceleration::Nesterov)];
}

impl Named for Transfer {
    const NAMES: &'static [(&'static str, Self)] = &[("spokes", Transfer::Spokes), ("offset", Transfer::Offset)];
}

impl Named for MaskMode {
    const NAMES: &'static [(&'static str, Self)] = &[("blend", MaskMode::Blend), ("step", MaskMode::Step)];
}

impl Named for BoundaryWeights {
    const NAMES: &'static [(&'static str, Self)] = &[
        ("curled", BoundaryWeights::Curled),
        ("mirrored", BoundaryWeights::Mirrored),
        ("halfdisk", BoundaryWeights::HalfDisk),
    ];
}

/// The per-run settings of one relaxation (everything the rest precompute does not depend on).
/// `Settings::default()` is the stable production configuration; [`Settings::literal`] is §3–§8 exactly as the
/// talk describes it (with a rest built from [`RestSettings::literal`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct Settings {
    /// Number of Jacobi iterations `K`, the cap when a tolerance is set (default [`DEFAULT_ITERATIONS`]).
    pub iterations: u32,
    /// Rest-layout blend `α ∈ [0, 1]`: 0 = span-aware smoothing, 1 = transfer the rest layout (default 1).
    pub alpha: f64,
    /// Surface blend `β ∈ [0, 1]`: 0 = pure 3D update, 1 = pure surface-constrained update (default 0).
    pub surface_blend: f64,
    /// Step `τ ∈ (0, 0.9]` (default ½, the talk's value; see [`MAX_STEP`]).
    pub step: f64,
    /// Keep boundary vertices where they are (default false).
    pub pin_boundary: bool,
    /// Surface-constrained target (default tangent; literal: lift).
    pub surface_mode: SurfaceMode,
    /// Rotation smoothing (default on; literal: off): each vertex transfers its rest offset with the mean of its
    /// neighbours' rotations `R_j` instead of its own `R_i`, which removes the noise feedback through a single star's
    /// frame (§13).
    pub rotation_smoothing: bool,
    /// Stop early when the longest step of an iteration is at most `tolerance` × mean edge length (default
    /// [`DEFAULT_TOLERANCE`]; `None` runs every iteration).
    pub tolerance: Option<f64>,
    /// Optional per-vertex mask `m_i ∈ [0, 1]`: the fraction of the effect at each vertex (see `mask_mode`).
    pub mask: Option<Vec<f64>>,
    /// What the mask means (default blend: `output = input + m_i (relaxed − input)`; step: it scales each
    /// iteration's step, A22). A mask of only 0s and 1s gives the same result either way.
    pub mask_mode: MaskMode,
    /// Boundary vertices that coincide in the rest (unwelded patch seams) move as one (default on; literal: off;
    /// `stabilise::seams`). No effect with `pin_boundary`.
    pub weld_seams: bool,
    /// Stop a diverging run and return its last good iterate (default on; literal: off; `stabilise::divergence`):
    /// [`crate::Stats::diverged`] tells when it happened.
    pub divergence_guard: bool,
    // Faster convergence and fold-free steps (beyond the talk): `accelerate.rs`, `fold.rs`.
    /// Acceleration of the Jacobi iteration (default auto: Nesterov when α > 0; literal: off). `Nesterov`
    /// extrapolates each iteration along the last one's motion, restarting whenever a step turns against it or the
    /// longest step grows (see `accelerate`). With the rigid hold and the spoke transfer the iteration has a limit
    /// that keeps the pose, and momentum reaches it in fewer iterations (the skinned limb: 200 instead of more than
    /// 1000 to come within 2 % of it); at α = 0 the iteration count is the amount of smoothing, so auto runs plain.
    pub acceleration: Acceleration,
    /// Fold-free steps (default off): no face may turn more than this many degrees, in (0, 180], from its
    /// orientation in the input pose (90: not against it); the steps of a violating face's vertices are halved, then
    /// cancelled (see `fold`). It keeps the input's own folds too, so it suits poses whose folds the relaxation would
    /// create (a bent joint), not poses with folds to remove (clumped cloth). 45 keeps the articulation scenario at
    /// the input's inverted-face count.
    pub max_face_turn: Option<f64>,
    // --- shape-preserving modeling mode (`shape.rs`) ---
    /// Pass-band `k_PB ∈ [0, MAX_PASS_BAND]` of span-aware λ|μ smoothing (default 0 = off): when > 0 each iteration is the
    /// step with `τ` followed by the same step with the inflating `μ = 1 / (k_PB − 1/τ)`, which keeps the volume and
    /// detail that plain smoothing (α = 0) melts away. 0.1 is Taubin's usual value.
    pub pass_band: f64,
    // --- rigging mode: a limit that keeps the pose ---
    /// How the rest layout is carried onto the pose (default spokes; literal: offset).
    pub transfer: Transfer,
    /// Hold rigid parts (default on; literal: off; `hold`): where a patch of the pose is a rigid motion of the rest
    /// (the residual of the best rotation over a few rings is small), its vertices are attached to that rigid motion
    /// of the rest, so they stay where the rig put them (cache noise removed) and the joints between them relax
    /// with them as boundary conditions. Active with α > 0 when the pose differs from the rest and no
    /// [`Settings::attachment`] is given.
    pub hold_rigid: bool,
    /// Explicit attachment (default none): after each iteration `y_i ← y_i + a_i (t_i − y_i)` ([`Attachment`]).
    /// `relax` fills it from [`Settings::hold_rigid`] when it is `None`; a host may give its own (soft pins). Not
    /// serialised.
    #[serde(skip)]
    pub attachment: Option<Attachment>,
}

/// Per-vertex attachment of the iteration to target points (`Settings::attachment`): after each iteration
/// `y_i ← y_i + a_i (t_i − y_i)`, so a vertex with `a_i = 1` is at its target after every iteration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Attachment {
    /// `a_i ∈ [0, 1]`.
    pub weights: Vec<f64>,
    /// `t_i`.
    pub targets: Vec<[f64; 3]>,
}

/// Default iteration cap `K`: with the rigid hold and the spoke transfer the iteration has a limit, which the
/// tolerance stop reaches (measured on the skinned limb: joint edge error 0.20 at K = 20, 0.15 at 100, 0.12 at 1000
/// against 0.22 for the input and the best peer).
pub const DEFAULT_ITERATIONS: u32 = 200;
/// Default stopping tolerance, in mean rest edge lengths of the longest single-vertex step.
pub const DEFAULT_TOLERANCE: f64 = 1e-3;

/// Largest accepted pass band. A λ|μ pair amplifies the modes inside the pass band slightly (Taubin's filter is
/// above 1 there), so long runs grow the shape: Suzanne's bounding box after 1000 pairs is 1.015× at 0.05, 1.19× at
/// 0.1, 2.7× at 0.2, and at 0.9 it grew 110× in 100 (the range was [0, 1) before). Taubin's usual values are
/// 0.01–0.1.
pub const MAX_PASS_BAND: f64 = 0.1;

/// Largest accepted step `τ`. At τ = 1 the Jacobi step replaces each vertex by its target, which leaves the
/// highest-frequency mode of the weighted Laplacian (the checkerboard of a quad mesh, Jacobi eigenvalue −1) undamped;
/// the rotation and weight asymmetries then tip it over: measured from σ = 0.05 noise, every §13 mesh ends 17–59 mean
/// edges away after 1000 iterations at τ = 1 and within 0.13 at τ = 0.9.
pub const MAX_STEP: f64 = 0.9;

impl Default for Settings {
    fn default() -> Self {
        Settings {
            iterations: DEFAULT_ITERATIONS,
            alpha: 1.0,
            surface_blend: 0.0,
            step: 0.5,
            pin_boundary: false,
            surface_mode: SurfaceMode::Tangent,
            rotation_smoothing: true,
            tolerance: Some(DEFAULT_TOLERANCE),
            mask: None,
            mask_mode: MaskMode::Blend,
            weld_seams: true,
            divergence_guard: true,
            acceleration: Acceleration::Auto,
            max_face_turn: None,
            pass_band: 0.0,
            transfer: Transfer::Spokes,
            hold_rigid: true,
            attachment: None,
        }
    }
}

impl Settings {
    /// The per-run part of the method exactly as docs/method.md §3–§8 states it (reference behaviour, not
    /// stabilised); use it with a rest built with [`RestSettings::literal`].
    pub fn literal() -> Self {
        Settings {
            surface_mode: SurfaceMode::Lift,
            rotation_smoothing: false,
            weld_seams: false,
            divergence_guard: false,
            iterations: 20,
            tolerance: None,
            acceleration: Acceleration::Off,
            transfer: Transfer::Offset,
            hold_rigid: false,
            ..Settings::default()
        }
    }

    /// Check ranges; `point_count` validates the mask length.
    pub fn validate(&self, point_count: usize) -> Result<()> {
        let finite = |name, value: f64| {
            if value.is_finite() { Ok(()) } else { Err(Error::BadSetting { name, value, reason: "must be finite" }) }
        };
        finite("alpha", self.alpha)?;
        finite("surfaceBlend", self.surface_blend)?;
        finite("step", self.step)?;
        finite("passBand", self.pass_band)?;
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(Error::BadSetting { name: "alpha", value: self.alpha, reason: "must lie in [0, 1]" });
        }
        if !(0.0..=1.0).contains(&self.surface_blend) {
            return Err(Error::BadSetting {
                name: "surfaceBlend",
                value: self.surface_blend,
                reason: "must lie in [0, 1]",
            });
        }
        if self.step <= 0.0 || self.step > MAX_STEP {
            return Err(Error::BadSetting { name: "step", value: self.step, reason: "must lie in (0, 0.9]" });
        }
        if !(0.0..=MAX_PASS_BAND).contains(&self.pass_band) {
            return Err(Error::BadSetting { name: "passBand", value: self.pass_band, reason: "must lie in [0, 0.1]" });
        }
        if let Some(t) = self.tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(Error::BadSetting { name: "tolerance", value: t, reason: "must be finite and >= 0" });
        }
        if let Some(t) = self.max_face_turn.filter(|t| !(t.is_finite() && *t > 0.0 && *t <= 180.0)) {
            return Err(Error::BadSetting { name: "maxFaceTurn", value: t, reason: "must lie in (0, 180] degrees" });
        }
        if let Some(mask) = &self.mask {
            if mask.len() != point_count {
                return Err(Error::PointCountMismatch { what: "mask", expected: point_count, got: mask.len() });
            }
            if let Some((vertex, &value)) = mask.iter().enumerate().find(|(_, m)| !(0.0..=1.0).contains(*m)) {
                return Err(Error::BadMask { vertex, value });
            }
        }
        if let Some(a) = &self.attachment {
            for (what, len) in [("attachment weights", a.weights.len()), ("attachment targets", a.targets.len())] {
                if len != point_count {
                    return Err(Error::PointCountMismatch { what, expected: point_count, got: len });
                }
            }
            if let Some((vertex, &value)) = a.weights.iter().enumerate().find(|(_, m)| !(0.0..=1.0).contains(*m)) {
                return Err(Error::BadAttachment { vertex, value });
            }
            if let Some(vertex) = a.targets.iter().position(|t| !t.iter().all(|c| c.is_finite())) {
                return Err(Error::BadAttachment { vertex, value: f64::NAN });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each name parses back to its value and equals the serde spelling (JSON, layer metadata).
    fn names_round_trip<T: Named + PartialEq + std::fmt::Debug + serde::Serialize>() {
        for &(name, value) in T::NAMES {
            assert_eq!(T::parse(name), Some(value));
            assert_eq!(value.name(), name);
            assert_eq!(serde_json::to_value(value).unwrap(), serde_json::Value::from(name));
        }
        assert_eq!(T::parse("no such mode"), None);
        assert!(T::choices().starts_with('"'));
    }

    #[test]
    fn one_name_table_per_enum_matches_serde() {
        names_round_trip::<RotationMode>();
        names_round_trip::<Anchor>();
        names_round_trip::<SurfaceMode>();
        names_round_trip::<BoundaryWeights>();
        names_round_trip::<Acceleration>();
        names_round_trip::<Transfer>();
        names_round_trip::<MaskMode>();
    }

    #[test]
    fn the_step_range_ends_at_the_largest_stable_step() {
        let with_step = |step| Settings { step, ..Settings::default() }.validate(0);
        assert!(with_step(MAX_STEP).is_ok() && with_step(0.01).is_ok());
        for bad in [1.0, 0.9000001, 0.0, -0.5] {
            let message = with_step(bad).unwrap_err().to_string();
            assert!(message.contains("(0, 0.9]"), "{bad}: {message}");
        }
    }

    #[test]
    fn literal_rest_settings_are_the_talks() {
        let r = RestSettings::literal();
        assert_eq!(
            (r.rotation_mode, r.anchor, r.boundary_weights),
            (RotationMode::Frames, Anchor::First, BoundaryWeights::HalfDisk)
        );
        let json: RestSettings = serde_json::from_str(r#"{"rotationMode": "fit", "iterations": 3}"#).unwrap();
        assert_eq!(json, RestSettings { rotation_mode: RotationMode::Fit, ..RestSettings::default() });
    }
}
