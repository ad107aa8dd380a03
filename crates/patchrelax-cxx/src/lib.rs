//! C++ bridge over the patchrelax core, through `cxx`.
//!
//! Only data conversion and error mapping live here: flat xyz buffers from C++ become `[f32; 3]` / `[f64; 3]`
//! slices (no copy), the C++ settings struct becomes [`patchrelax::Settings`], and core errors cross as
//! `rust::Error` exceptions whose `what()` is the core's one-line message. The C++-facing API
//! (`patchrelax::Relaxer`) is the header `usd_plugin/include/patchrelax/patchrelax.h`, which wraps the generated
//! bridge header that `build.rs` copies to `<target>/<profile>/cxxbridge/`.

pub mod recipe;

use patchrelax::{
    Acceleration, BoundaryWeights, Error, MaskMode, Rest, RestSettings, RotationMode, Settings, Stats, Stencils,
    Transfer, relax,
};

#[cxx::bridge(namespace = "patchrelax::ffi")]
mod ffi {
    /// Settings as C++ passes them (see `patchrelax::Settings` in patchrelax.h).
    struct FfiSettings {
        iterations: u32,
        alpha: f64,
        surface_blend: f64,
        step: f64,
        pin_boundary: bool,
        /// 0 = frames, 1 = fit.
        rotation_mode: u8,
        /// Negative = no early stop.
        tolerance: f64,
        /// The method exactly as the talk describes it (`patchrelax::Settings::literal()`) instead of the stabilised
        /// defaults.
        literal: bool,
        // --- beyond the talk ---
        /// 0 = off, 1 = nesterov, 2 = auto (nesterov when alpha > 0, the default).
        acceleration: u8,
        /// What the mask means: 0 = blend (the fraction of the effect), 1 = step (scales each iteration's step).
        mask_mode: u8,
        /// Fold-free steps in degrees, (0, 180]; 0 = off.
        max_face_turn: f64,
        /// Pass-band of shape-preserving smoothing, [0, 0.1]; 0 = off.
        pass_band: f64,
        /// Taubin pairs applied to the rest before its precompute; 0 = off.
        layout_prefilter: u32,
        /// 0 = curled, 1 = mirrored, 2 = halfdisk, 255 = the mode's default (curled; halfdisk with `literal`).
        boundary_weights: u8,
        /// 0 = off, 1 = on, 255 = the mode's default (on; off with `literal`); likewise the next two.
        rotation_smoothing: u8,
        weld_seams: u8,
        divergence_guard: u8,
        /// 0 = spokes, 1 = offset, 255 = the mode's default (spokes; offset with `literal`).
        transfer: u8,
        /// 0 = off, 1 = on, 255 = the mode's default (on; off with `literal`).
        hold_rigid: u8,
    }

    /// What one relaxation did (mirror of `patchrelax::Stats`).
    #[derive(Debug)]
    struct FfiStats {
        iterations: u32,
        last_step: f64,
        converged: bool,
        frozen_vertices: usize,
        skipped_updates: u64,
        diverged: bool,
    }

    extern "Rust" {
        type RustRelaxer;
        fn new_relaxer_f32(counts: &[i32], indices: &[i32], rest_xyz: &[f32]) -> Result<Box<RustRelaxer>>;
        fn new_relaxer_f64(counts: &[i32], indices: &[i32], rest_xyz: &[f64]) -> Result<Box<RustRelaxer>>;
        fn point_count(self: &RustRelaxer) -> usize;
        fn relax_f32(
            self: &mut RustRelaxer,
            points_xyz: &mut [f32],
            settings: &FfiSettings,
            mask: &[f64],
        ) -> Result<FfiStats>;
        fn relax_f64(
            self: &mut RustRelaxer,
            points_xyz: &mut [f64],
            settings: &FfiSettings,
            mask: &[f64],
        ) -> Result<FfiStats>;
    }
}

/// Topology, rest points and the rest precompute of the last rest settings (the `Rest` knows what it was built
/// with); it is rebuilt only when a call asks for other rest settings (rotation mode, literal), so one relaxer serves
/// many frames.
pub struct RustRelaxer {
    stencils: Stencils,
    rest_points: Vec<[f64; 3]>,
    rest: Rest,
}

/// A buffer length that is not a whole number of xyz triples.
fn not_triples(what: &'static str, len: usize) -> Error {
    Error::BadSetting { name: what, value: len as f64, reason: "buffer length must be a multiple of 3 (xyz triples)" }
}

fn triples<'a, T>(what: &'static str, xyz: &'a [T]) -> Result<&'a [[T; 3]], Error> {
    match xyz.as_chunks::<3>() {
        (points, []) => Ok(points),
        _ => Err(not_triples(what, xyz.len())),
    }
}

fn triples_mut<'a, T>(what: &'static str, xyz: &'a mut [T]) -> Result<&'a mut [[T; 3]], Error> {
    let len = xyz.len();
    match xyz.as_chunks_mut::<3>() {
        (points, []) => Ok(points),
        _ => Err(not_triples(what, len)),
    }
}

impl RustRelaxer {
    /// Build stencils and the default rest precompute.
    pub fn new(counts: &[i32], indices: &[i32], rest_points: Vec<[f64; 3]>) -> Result<Self, Error> {
        let stencils = Stencils::from_polygons(counts, indices, rest_points.len())?;
        let rest = Rest::new(&stencils, &rest_points, &RestSettings::default())?;
        Ok(RustRelaxer { stencils, rest_points, rest })
    }

    /// Number of mesh points.
    pub fn point_count(&self) -> usize {
        self.stencils.len()
    }

    /// Relax `points` in place with `settings` against a rest built with `rest_settings`, rebuilding the rest
    /// precompute first if it was built with others.
    pub fn relax<P: patchrelax::Point>(
        &mut self,
        points: &mut [P],
        rest_settings: &RestSettings,
        settings: &Settings,
    ) -> Result<Stats, Error> {
        if self.rest.settings() != *rest_settings {
            self.rest = Rest::new(&self.stencils, &self.rest_points, rest_settings)?;
        }
        relax(&self.stencils, &self.rest, points, settings)
    }

    fn relax_f32(&mut self, xyz: &mut [f32], s: &ffi::FfiSettings, mask: &[f64]) -> Result<ffi::FfiStats, Error> {
        let (rest_settings, settings) = to_settings(s, mask)?;
        self.relax(triples_mut("points", xyz)?, &rest_settings, &settings).map(to_stats)
    }

    fn relax_f64(&mut self, xyz: &mut [f64], s: &ffi::FfiSettings, mask: &[f64]) -> Result<ffi::FfiStats, Error> {
        let (rest_settings, settings) = to_settings(s, mask)?;
        self.relax(triples_mut("points", xyz)?, &rest_settings, &settings).map(to_stats)
    }
}

/// The FFI value of a setting that is "the mode's default" when unset (`std::optional` in patchrelax.h).
const MODE_DEFAULT: u8 = 255;

/// A C++ enum or optional-enum code (`MODE_DEFAULT`: `None`) as the core's value; out of range is a setting error.
fn code<T: Copy>(name: &'static str, code: u8, values: &[T], reason: &'static str) -> Result<Option<T>, Error> {
    match code {
        MODE_DEFAULT => Ok(None),
        c => required(name, c, values, reason).map(Some),
    }
}

/// A C++ enum code as the core's value; out of range is a setting error.
fn required<T: Copy>(name: &'static str, code: u8, values: &[T], reason: &'static str) -> Result<T, Error> {
    values.get(code as usize).copied().ok_or(Error::BadSetting { name, value: code as f64, reason })
}

/// The C++ settings as the core's rest settings and per-run settings.
fn to_settings(s: &ffi::FfiSettings, mask: &[f64]) -> Result<(RestSettings, Settings), Error> {
    let rotation_mode = required(
        "rotationMode",
        s.rotation_mode,
        &[RotationMode::Frames, RotationMode::Fit],
        "must be 0 (frames) or 1 (fit)",
    )?;
    let acceleration = required(
        "acceleration",
        s.acceleration,
        &[Acceleration::Off, Acceleration::Nesterov, Acceleration::Auto],
        "must be 0 (off), 1 (nesterov) or 2 (auto)",
    )?;
    let mask_mode =
        required("maskMode", s.mask_mode, &[MaskMode::Blend, MaskMode::Step], "must be 0 (blend) or 1 (step)")?;
    let boundary_weights = code(
        "boundaryWeights",
        s.boundary_weights,
        &[BoundaryWeights::Curled, BoundaryWeights::Mirrored, BoundaryWeights::HalfDisk],
        "must be 0 (curled), 1 (mirrored), 2 (halfdisk) or unset",
    )?;
    let switch = |name, c| code(name, c, &[false, true], "must be false, true or unset");
    let rotation_smoothing = switch("rotationSmoothing", s.rotation_smoothing)?;
    let weld_seams = switch("weldSeams", s.weld_seams)?;
    let divergence_guard = switch("divergenceGuard", s.divergence_guard)?;
    let hold_rigid = switch("holdRigid", s.hold_rigid)?;
    let transfer =
        code("transfer", s.transfer, &[Transfer::Spokes, Transfer::Offset], "must be 0 (spokes), 1 (offset) or unset")?;
    let base_rest = if s.literal { RestSettings::literal() } else { RestSettings::default() };
    let rest = RestSettings {
        rotation_mode,
        layout_prefilter: s.layout_prefilter,
        boundary_weights: boundary_weights.unwrap_or(base_rest.boundary_weights),
        ..base_rest
    };
    let base = if s.literal { Settings::literal() } else { Settings::default() };
    let run = Settings {
        iterations: s.iterations,
        alpha: s.alpha,
        surface_blend: s.surface_blend,
        step: s.step,
        pin_boundary: s.pin_boundary,
        tolerance: (s.tolerance >= 0.0 || s.tolerance.is_nan()).then_some(s.tolerance),
        mask: (!mask.is_empty()).then(|| mask.to_vec()),
        mask_mode,
        // `auto` is the mode's default: plain iterations for the talk's method.
        acceleration: if s.literal && acceleration == Acceleration::Auto { Acceleration::Off } else { acceleration },
        // 0 is "off"; anything else (negative, NaN) reaches the core's range check.
        max_face_turn: (s.max_face_turn != 0.0).then_some(s.max_face_turn),
        pass_band: s.pass_band,
        rotation_smoothing: rotation_smoothing.unwrap_or(base.rotation_smoothing),
        weld_seams: weld_seams.unwrap_or(base.weld_seams),
        divergence_guard: divergence_guard.unwrap_or(base.divergence_guard),
        transfer: transfer.unwrap_or(base.transfer),
        hold_rigid: hold_rigid.unwrap_or(base.hold_rigid),
        ..base
    };
    Ok((rest, run))
}

fn to_stats(s: Stats) -> ffi::FfiStats {
    ffi::FfiStats {
        iterations: s.iterations,
        last_step: s.last_step,
        converged: s.converged,
        frozen_vertices: s.frozen_vertices,
        skipped_updates: s.skipped_updates,
        diverged: s.diverged,
    }
}

fn new_relaxer_f32(counts: &[i32], indices: &[i32], rest_xyz: &[f32]) -> Result<Box<RustRelaxer>, Error> {
    let rest = triples("rest", rest_xyz)?.iter().map(|p| p.map(f64::from)).collect();
    RustRelaxer::new(counts, indices, rest).map(Box::new)
}

fn new_relaxer_f64(counts: &[i32], indices: &[i32], rest_xyz: &[f64]) -> Result<Box<RustRelaxer>, Error> {
    RustRelaxer::new(counts, indices, triples("rest", rest_xyz)?.to_vec()).map(Box::new)
}

#[cfg(test)]
mod tests {
    use super::*;
    use patchrelax::Anchor;

    fn grid() -> (Vec<i32>, Vec<i32>, Vec<f32>) {
        let counts = vec![4; 4];
        let indices = vec![0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7];
        let rest = (0..9).flat_map(|v| [(v % 3) as f32, (v / 3) as f32, 0.0]).collect();
        (counts, indices, rest)
    }

    /// The C++ header's defaults (patchrelax.h `Settings`) with `rotation_mode`.
    fn settings(rotation_mode: u8) -> ffi::FfiSettings {
        ffi::FfiSettings {
            iterations: 200,
            alpha: 1.0,
            surface_blend: 0.0,
            step: 0.5,
            pin_boundary: false,
            rotation_mode,
            tolerance: 0.001,
            literal: false,
            acceleration: 2,
            mask_mode: 0,
            max_face_turn: 0.0,
            pass_band: 0.0,
            layout_prefilter: 0,
            boundary_weights: MODE_DEFAULT,
            rotation_smoothing: MODE_DEFAULT,
            weld_seams: MODE_DEFAULT,
            divergence_guard: MODE_DEFAULT,
            transfer: MODE_DEFAULT,
            hold_rigid: MODE_DEFAULT,
        }
    }

    #[test]
    fn matches_core_and_rebuilds_rest_on_mode_change() {
        let (counts, indices, rest) = grid();
        let mut relaxer = new_relaxer_f32(&counts, &indices, &rest).unwrap();
        let pose: Vec<f32> = rest.iter().enumerate().map(|(k, &c)| c + 0.1 * ((k * 7 % 5) as f32)).collect();
        for mode in [1u8, 0, 1] {
            let mut ours = pose.clone();
            relaxer.relax_f32(&mut ours, &settings(mode), &[]).unwrap();
            let (rest_settings, core_settings) = to_settings(&settings(mode), &[]).unwrap();
            let st = Stencils::from_polygons(&counts, &indices, 9).unwrap();
            let rest3: Vec<[f32; 3]> = triples("rest", &rest).unwrap().to_vec();
            let prepared = Rest::new(&st, &rest3, &rest_settings).unwrap();
            let mut core: Vec<[f32; 3]> = triples("pose", &pose).unwrap().to_vec();
            relax(&st, &prepared, &mut core, &core_settings).unwrap();
            assert_eq!(ours, core.concat());
        }
    }

    #[test]
    fn unset_options_are_the_modes_defaults_and_set_ones_reach_the_core() {
        assert_eq!(to_settings(&settings(0), &[]).unwrap(), (RestSettings::default(), Settings::default()));
        // The talk's method with its iteration rule (20 iterations, every one run): `auto` is plain there.
        let literal = ffi::FfiSettings { literal: true, iterations: 20, tolerance: -1.0, ..settings(0) };
        assert_eq!(to_settings(&literal, &[]).unwrap(), (RestSettings::literal(), Settings::literal()));
        let all = ffi::FfiSettings {
            acceleration: 1,
            mask_mode: 1,
            max_face_turn: 45.0,
            pass_band: 0.1,
            layout_prefilter: 3,
            boundary_weights: 1,
            rotation_smoothing: 0,
            weld_seams: 0,
            divergence_guard: 1,
            ..literal
        };
        let (r, s) = to_settings(&all, &[]).unwrap();
        assert_eq!((r.layout_prefilter, r.boundary_weights, r.anchor), (3, BoundaryWeights::Mirrored, Anchor::First));
        assert_eq!((s.acceleration, s.max_face_turn, s.pass_band), (Acceleration::Nesterov, Some(45.0), 0.1));
        assert_eq!(s.mask_mode, MaskMode::Step);
        // Set switches win over the literal base; the others keep it.
        assert_eq!((s.rotation_smoothing, s.weld_seams, s.divergence_guard), (false, false, true));
        assert_eq!(s.surface_mode, Settings::literal().surface_mode);
        for bad in
            [ffi::FfiSettings { acceleration: 3, ..settings(0) }, ffi::FfiSettings { weld_seams: 2, ..settings(0) }]
        {
            assert!(to_settings(&bad, &[]).is_err());
        }
        let msg = to_settings(&ffi::FfiSettings { boundary_weights: 3, ..settings(0) }, &[]).unwrap_err().to_string();
        assert!(msg.contains("boundaryWeights"), "{msg}");
    }

    #[test]
    fn errors_carry_the_core_message() {
        let (counts, indices, rest) = grid();
        let mut relaxer = new_relaxer_f32(&counts, &indices, &rest).unwrap();
        let err = relaxer.relax_f32(&mut [0.0; 6], &settings(0), &[]).unwrap_err();
        assert_eq!(err.to_string(), "pose has 2 points but the topology has 9");
        assert!(relaxer.relax_f32(&mut [0.0; 7], &settings(0), &[]).is_err());
        assert!(relaxer.relax_f32(&mut rest.clone(), &settings(2), &[]).is_err());
        let bad = new_relaxer_f32(&[4], &[0, 1, 2], &rest).err().unwrap();
        assert_eq!(bad.to_string(), "faceVertexCounts sum to 4 but faceVertexIndices has 3 entries");
    }
}
