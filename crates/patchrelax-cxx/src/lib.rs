//! C++ bridge over the patchrelax core, through `cxx`.
//!
//! Only data conversion and error mapping live here: flat xyz buffers from C++ become `[f32; 3]` / `[f64; 3]`
//! slices (no copy), the C++ settings struct becomes [`patchrelax::Settings`], and core errors cross as
//! `rust::Error` exceptions whose `what()` is the core's one-line message. The C++-facing API
//! (`patchrelax::Relaxer`) is the header `usd_plugin/include/patchrelax/patchrelax.h`, which wraps the generated
//! bridge header that `build.rs` copies to `<target>/<profile>/cxxbridge/`.

pub mod recipe;

use patchrelax::settings::table::{self, Value as Given};
use patchrelax::{
    Acceleration, Anchor, BoundaryWeights, Error, MaskMode, Named, Rest, RestSettings, RotationMode, Settings, Stats,
    Stencils, SurfaceMode, Transfer, relax,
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
        /// Enum codes are the positions of the names in the core's `Named::NAMES`: 0 = frames, 1 = fit.
        rotation_mode: u8,
        /// 0 = off (no early stop).
        tolerance: f64,
        /// The method exactly as the talk describes it (`patchrelax::Settings::literal()`) instead of the stabilised
        /// defaults.
        literal: bool,
        // --- beyond the talk ---
        /// 0 = auto (nesterov when alpha > 0, the default; off with `literal`), 1 = off, 2 = nesterov.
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
        /// 0 = tangential, 1 = first, 255 = the mode's default (tangential; first with `literal`).
        anchor: u8,
        /// 0 = tangent, 1 = lift, 255 = the mode's default (tangent; lift with `literal`).
        surface_mode: u8,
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

/// The value of a C++ enum code: the position of its name in the core's table (`Named::NAMES`, the order of the
/// enumerators in patchrelax.h, which a test checks); out of range is a setting error naming `name`.
fn named<T: Named>(name: &'static str, code: u8) -> Result<Given, Error> {
    let reason = "must be the code of an enumerator in patchrelax.h";
    T::NAMES.get(code as usize).map(|(n, _)| Given::Name(n)).ok_or(Error::BadSetting {
        name,
        value: code as f64,
        reason,
    })
}

/// An optional C++ enum code (`MODE_DEFAULT`: `None`, the mode's default).
fn optional<T: Named>(name: &'static str, code: u8) -> Result<Option<(&'static str, Given)>, Error> {
    match code {
        MODE_DEFAULT => Ok(None),
        c => named::<T>(name, c).map(|v| Some((name, v))),
    }
}

/// An optional C++ bool (0, 1 or `MODE_DEFAULT`).
fn switch(name: &'static str, code: u8) -> Result<Option<(&'static str, Given)>, Error> {
    match code {
        MODE_DEFAULT => Ok(None),
        0 | 1 => Ok(Some((name, Given::Bool(code == 1)))),
        c => Err(Error::BadSetting { name, value: c as f64, reason: "must be false, true or unset" }),
    }
}

/// The C++ settings as the core's rest settings and per-run settings, resolved on the mode's base as every front
/// end resolves them (`patchrelax::settings::table::resolve`; 0 is off for `tolerance` and `max_face_turn`).
fn to_settings(s: &ffi::FfiSettings, mask: &[f64]) -> Result<(RestSettings, Settings), Error> {
    let mut given = vec![
        ("iterations", Given::Count(s.iterations)),
        ("alpha", Given::Number(s.alpha)),
        ("surfaceBlend", Given::Number(s.surface_blend)),
        ("step", Given::Number(s.step)),
        ("pinBoundary", Given::Bool(s.pin_boundary)),
        ("rotationMode", named::<RotationMode>("rotationMode", s.rotation_mode)?),
        ("tolerance", Given::Number(s.tolerance)),
        ("acceleration", named::<Acceleration>("acceleration", s.acceleration)?),
        ("maskMode", named::<MaskMode>("maskMode", s.mask_mode)?),
        ("maxFaceTurn", Given::Number(s.max_face_turn)),
        ("passBand", Given::Number(s.pass_band)),
        ("layoutPrefilter", Given::Count(s.layout_prefilter)),
    ];
    given.extend(optional::<BoundaryWeights>("boundaryWeights", s.boundary_weights)?);
    given.extend(switch("rotationSmoothing", s.rotation_smoothing)?);
    given.extend(switch("weldSeams", s.weld_seams)?);
    given.extend(switch("divergenceGuard", s.divergence_guard)?);
    given.extend(optional::<Transfer>("transfer", s.transfer)?);
    given.extend(switch("holdRigid", s.hold_rigid)?);
    given.extend(optional::<Anchor>("anchor", s.anchor)?);
    given.extend(optional::<SurfaceMode>("surfaceMode", s.surface_mode)?);
    let (rest, run) = table::resolve(s.literal, given).expect("values of the settings' types");
    Ok((rest, Settings { mask: (!mask.is_empty()).then(|| mask.to_vec()), ..run }))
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

    /// 3 × 3 vertices of unit spacing, 4 counter-clockwise quads; the rest as flat xyz.
    fn grid() -> (Vec<i32>, Vec<i32>, Vec<f32>) {
        let m = patchrelax_meshgen::grid(3, 3, |c, r| glam::DVec3::new(c as f64, r as f64, 0.0));
        let rest = m.points_f32().concat();
        (m.counts, m.indices, rest)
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
            acceleration: 0,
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
            anchor: MODE_DEFAULT,
            surface_mode: MODE_DEFAULT,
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
        let literal = ffi::FfiSettings { literal: true, iterations: 20, tolerance: 0.0, ..settings(0) };
        assert_eq!(to_settings(&literal, &[]).unwrap(), (RestSettings::literal(), Settings::literal()));
        let all = ffi::FfiSettings {
            acceleration: 2,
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

    /// The members of the C++ `struct Settings` in patchrelax.h: name and default (`None`: an unset optional).
    fn header_members(header: &str) -> Vec<(String, Option<String>)> {
        let body = header.split("struct Settings {").nth(1).unwrap().split("};").next().unwrap();
        body.lines()
            .map(|l| l.split("//").next().unwrap().trim())
            .filter(|l| l.ends_with(';'))
            .map(|l| {
                let (decl, default) = match l.trim_end_matches(';').split_once('=') {
                    Some((d, v)) => (d.trim(), Some(v.trim().to_owned())),
                    None => (l.trim_end_matches(';').trim(), None),
                };
                (decl.rsplit(' ').next().unwrap().to_owned(), default)
            })
            .collect()
    }

    /// A default as the header writes it, in the table's (schema.usda) spelling.
    fn usda_of(default: &str) -> String {
        match default {
            "true" => "1".to_owned(),
            "false" => "0".to_owned(),
            d if d.contains("::") => format!("\"{}\"", d.rsplit("::").next().unwrap().to_lowercase()),
            d => format!("{}", d.parse::<f64>().unwrap()),
        }
    }

    #[test]
    fn the_header_and_the_bridge_offer_every_setting_of_the_table() {
        use patchrelax::settings::table::{MODE_DEFAULTS, TABLE, front};
        let header = include_str!("../../../usd_plugin/include/patchrelax/patchrelax.h");
        let members = header_members(header);
        let bridge = include_str!("lib.rs");
        let ffi = bridge.split("struct FfiSettings {").nth(1).unwrap().split('}').next().unwrap();
        let ffi_fields: Vec<&str> = ffi
            .lines()
            .map(str::trim)
            .filter(|l| !l.starts_with("//"))
            .filter_map(|l| l.split_once(':').map(|(n, _)| n))
            .collect();
        let rows: Vec<_> = TABLE.iter().filter(|r| r.in_front(front::CXX)).collect();
        for row in &rows {
            let (_, default) = members
                .iter()
                .find(|(n, _)| *n == row.snake)
                .unwrap_or_else(|| panic!("patchrelax.h's Settings lacks {} (the table's {})", row.snake, row.name));
            assert!(ffi_fields.contains(&row.snake), "FfiSettings lacks {}", row.snake);
            match default {
                Some(d) => assert_eq!(usda_of(d), row.fallback, "the header's default of {}", row.snake),
                None => assert!(MODE_DEFAULTS.contains(&row.name), "{} has no default in patchrelax.h", row.snake),
            }
        }
        // Nothing beyond the table but the mask (per-vertex data, not a setting).
        for (name, _) in &members {
            assert!(name == "mask" || rows.iter().any(|r| r.snake == name), "{name} is not in the table");
        }
        assert_eq!(ffi_fields.len(), rows.len(), "{ffi_fields:?}");
        // The enumerators are the core's names, in their order (the codes cross the bridge as positions).
        fn enumerators(header: &str, name: &str) -> Vec<String> {
            let body = header.split(&format!("enum class {name} ")).nth(1).unwrap().split("};").next().unwrap();
            let body = body.split_once('{').unwrap().1;
            body.lines()
                .filter_map(|l| l.split("//").next().unwrap().split_once('='))
                .enumerate()
                .map(|(k, (n, v))| {
                    assert_eq!(v.trim().trim_end_matches(',').parse::<usize>().unwrap(), k, "{name}::{n}");
                    n.trim().to_lowercase()
                })
                .collect()
        }
        fn names<T: Named>() -> Vec<String> {
            T::NAMES.iter().map(|(n, _)| n.to_string()).collect()
        }
        assert_eq!(enumerators(header, "RotationMode"), names::<RotationMode>());
        assert_eq!(enumerators(header, "Acceleration"), names::<Acceleration>());
        assert_eq!(enumerators(header, "Transfer"), names::<Transfer>());
        assert_eq!(enumerators(header, "MaskMode"), names::<MaskMode>());
        assert_eq!(enumerators(header, "BoundaryWeights"), names::<BoundaryWeights>());
        assert_eq!(enumerators(header, "Anchor"), names::<Anchor>());
        assert_eq!(enumerators(header, "SurfaceMode"), names::<SurfaceMode>());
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
