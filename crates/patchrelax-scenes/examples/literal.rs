//! Defaults against the literal method ("no accuracy lost to stability"): every scenario, a twisted noisy
//! sphere and the §13 meshes of tests/data/ with rest noise; prints the mean edge error and the distance to the
//! reference for the defaults, the literal method and each single stabilisation switched off.
//! `cargo run --release -p patchrelax-scenes --example literal`.

/// The core's `tests/data/` reader (one usda mesh parser for tests and examples).
#[path = "../../patchrelax/tests/common/mod.rs"]
mod common;

use glam::{DQuat, DVec3};
use patchrelax::metrics::edge_length_error;
use patchrelax::{Anchor, BoundaryWeights, Rest, RestSettings, Settings, Stencils, SurfaceMode, relax};
use patchrelax_scenes::mesh::cube_sphere;
use patchrelax_scenes::rng::SplitMix64;
use patchrelax_scenes::{Size, all_scenarios};

struct Case {
    name: String,
    st: Stencils,
    rest: Vec<DVec3>,
    pose: Vec<DVec3>,
    truth: Vec<DVec3>,
    rs: RestSettings,
    s: Settings,
}

fn twist(points: &[DVec3], degrees: f64) -> Vec<DVec3> {
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p.y), h.max(p.y)));
    let c = points.iter().sum::<DVec3>() / points.len() as f64;
    points
        .iter()
        .map(|p| c + DQuat::from_rotation_y(((p.y - lo) / (hi - lo) - 0.5) * degrees.to_radians()) * (*p - c))
        .collect()
}

fn noisy(st: &Stencils, x: &[DVec3], sigma: f64, seed: u64) -> Vec<DVec3> {
    let l = st.mean_edge_length(x);
    let mut rng = SplitMix64::new(seed);
    x.iter().map(|p| *p + sigma * l * DVec3::new(rng.gaussian(), rng.gaussian(), rng.gaussian())).collect()
}

fn measure(c: &Case, rs: &RestSettings, s: &Settings) -> (f64, f64) {
    let rest = match Rest::new(&c.st, &c.rest, rs) {
        Ok(r) => r,
        Err(_) => return (f64::NAN, f64::NAN),
    };
    let mut x = c.pose.clone();
    if relax(&c.st, &rest, &mut x, s).is_err() {
        return (f64::NAN, f64::NAN);
    }
    let l = c.st.mean_edge_length(&c.truth);
    let e = edge_length_error(&c.st, &x, &c.truth).unwrap().mean;
    let d = x.iter().zip(&c.truth).map(|(a, b)| (*a - *b).length()).sum::<f64>() / x.len() as f64 / l;
    (e, d)
}

fn main() {
    let mut cases = Vec::new();
    for sc in all_scenarios(Size::Large) {
        let st = sc.stencils();
        let truth = sc.reference().to_vec();
        let mut all = vec![(sc.name.clone(), sc.settings.clone())];
        all.extend(sc.variants.iter().map(|(n, s)| (format!("{} [{n}]", sc.name), s.clone())));
        if sc.name == "clumping" {
            for k in [200, 400] {
                all.push((format!("clumping K {k}"), Settings { iterations: k, ..sc.settings.clone() }));
            }
        }
        for (name, s) in all {
            cases.push(Case {
                name,
                st: st.clone(),
                rest: sc.rest.clone(),
                pose: sc.pose.clone(),
                truth: truth.clone(),
                rs: sc.rest_settings,
                s,
            });
        }
    }
    let (t, sphere) = cube_sphere(12);
    let st = Stencils::from_polygons(&t.counts, &t.indices, sphere.len()).unwrap();
    for (deg, sigma) in [(90.0, 0.1), (60.0, 0.2), (90.0, 0.0)] {
        let pose = noisy(&st, &twist(&sphere, deg), sigma, 3);
        for k in [20, 100] {
            cases.push(Case {
                name: format!("twisted sphere {deg} deg sigma {sigma} K {k}"),
                st: st.clone(),
                rest: sphere.clone(),
                pose: pose.clone(),
                truth: sphere.clone(),
                rs: RestSettings::default(),
                s: Settings { iterations: k, ..Settings::default() },
            });
        }
    }
    // A UV sphere (triangle fans at the poles, valence 24 there).
    let sphere = common::uv_sphere(16, 24);
    let uv = sphere.points.clone();
    let st = Stencils::from_polygons(&sphere.counts, &sphere.indices, uv.len()).unwrap();
    for (deg, sigma) in [(90.0, 0.1), (60.0, 0.05)] {
        let pose = noisy(&st, &twist(&uv, deg), sigma, 3);
        for k in [20, 100] {
            cases.push(Case {
                name: format!("twisted uv sphere {deg} deg sigma {sigma} K {k}"),
                st: st.clone(),
                rest: uv.clone(),
                pose: pose.clone(),
                truth: uv.clone(),
                rs: RestSettings::default(),
                s: Settings { iterations: k, ..Settings::default() },
            });
        }
    }
    let meshes = [
        ("suzanne_cc0", "suzanne_cc0.usda"),
        ("suzanne_cc1", "suzanne_cc1.usda"),
        ("pawn", "osd_catmark_pawn.usda"),
        ("bunny", "bunny_npm.usda"),
    ];
    for (name, file) in meshes {
        let common::Mesh { counts, indices, points: rest } = common::read_usda(file);
        let st = Stencils::from_polygons(&counts, &indices, rest.len()).unwrap();
        let pose = noisy(&st, &rest, 0.05, 11);
        for (beta, pin) in [(0.0, false), (0.0, true), (0.8, true)] {
            cases.push(Case {
                name: format!("{name} noise 0.05 beta {beta} pin {pin} K 100"),
                st: st.clone(),
                rest: rest.clone(),
                pose: pose.clone(),
                truth: rest.clone(),
                rs: RestSettings::default(),
                s: Settings { iterations: 100, surface_blend: beta, pin_boundary: pin, ..Settings::default() },
            });
        }
        let twisted = noisy(&st, &twist(&rest, 60.0), 0.08, 3);
        cases.push(Case {
            name: format!("{name} twisted 60 noise 0.08 K 100"),
            st: st.clone(),
            rest: rest.clone(),
            pose: twisted,
            truth: rest.clone(),
            rs: RestSettings::default(),
            s: Settings { iterations: 100, ..Settings::default() },
        });
        cases.push(Case {
            name: format!("{name} twisted 60 noise 0.08 K 400"),
            st: st.clone(),
            rest: rest.clone(),
            pose: noisy(&st, &twist(&rest, 60.0), 0.08, 3),
            truth: rest.clone(),
            rs: RestSettings::default(),
            s: Settings { iterations: 400, ..Settings::default() },
        });
    }
    println!(
        "{:<58} {:>15} {:>15} {:>15} {:>15} {:>15} {:>15}",
        "case (edge err / dist)", "defaults", "literal", "-anchor", "halfdisk", "-rotsmooth", "-tangent"
    );
    for c in &cases {
        let rs = c.rs;
        let s = &c.s;
        let lit_rs = RestSettings { rotation_mode: rs.rotation_mode, ..RestSettings::literal() };
        let lit_s = Settings { surface_mode: SurfaceMode::Lift, rotation_smoothing: false, ..s.clone() };
        let cols = [
            measure(c, &rs, s),
            measure(c, &lit_rs, &lit_s),
            measure(c, &RestSettings { anchor: Anchor::First, ..rs }, s),
            measure(c, &RestSettings { boundary_weights: BoundaryWeights::HalfDisk, ..rs }, s),
            measure(c, &rs, &Settings { rotation_smoothing: false, ..s.clone() }),
            measure(c, &rs, &Settings { surface_mode: SurfaceMode::Lift, ..s.clone() }),
        ];
        let mut line = format!("{:<58}", c.name);
        for (e, d) in cols {
            line.push_str(&format!(" {:>8.5}/{:<6.3}", e, d));
        }
        let flag = if cols[0].0 > 1.05 * cols[1].0 && cols[1].1 < 5.0 { "  <-- defaults worse" } else { "" };
        println!("{line}{flag}");
    }
}
