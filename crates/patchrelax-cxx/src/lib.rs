//! C++ bridge over the patchrelax core, through `cxx`.
//!
//! Only data conversion and error mapping live here: flat xyz buffers from C++ become `[f32; 3]` / `[f64; 3]`
//! slices (no copy), the C++ settings struct becomes [`patchrelax::Settings`], and core errors cross as
//! `rust::Error` exceptions whose `what()` is the core's one-line message. The C++-facing API
//! (`patchrelax::Relaxer`) is the header `usd_plugin/include/patchrelax/patchrelax.h`, which wraps the generated
//! bridge header that `build.rs` copies to `<target>/<profile>/cxxbridge/`.

pub mod recipe;

use patchrelax::{Error, Rest, RestSettings, RotationMode, Settings, Stats, Stencils, relax};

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

/// The C++ settings as the core's rest settings and per-run settings.
fn to_settings(s: &ffi::FfiSettings, mask: &[f64]) -> Result<(RestSettings, Settings), Error> {
    let rotation_mode = match s.rotation_mode {
        0 => RotationMode::Frames,
        1 => RotationMode::Fit,
        other => {
            return Err(Error::BadSetting {
                name: "rotationMode",
                value: other as f64,
                reason: "must be 0 (frames) or 1 (fit)",
            });
        }
    };
    let rest =
        RestSettings { rotation_mode, ..if s.literal { RestSettings::literal() } else { RestSettings::default() } };
    let run = Settings {
        iterations: s.iterations,
        alpha: s.alpha,
        surface_blend: s.surface_blend,
        step: s.step,
        pin_boundary: s.pin_boundary,
        tolerance: (s.tolerance >= 0.0 || s.tolerance.is_nan()).then_some(s.tolerance),
        mask: (!mask.is_empty()).then(|| mask.to_vec()),
        ..if s.literal { Settings::literal() } else { Settings::default() }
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

    fn grid() -> (Vec<i32>, Vec<i32>, Vec<f32>) {
        let counts = vec![4; 4];
        let indices = vec![0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7];
        let rest = (0..9).flat_map(|v| [(v % 3) as f32, (v / 3) as f32, 0.0]).collect();
        (counts, indices, rest)
    }

    fn settings(rotation_mode: u8) -> ffi::FfiSettings {
        ffi::FfiSettings {
            iterations: 20,
            alpha: 1.0,
            surface_blend: 0.0,
            step: 0.5,
            pin_boundary: false,
            rotation_mode,
            tolerance: -1.0,
            literal: false,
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
