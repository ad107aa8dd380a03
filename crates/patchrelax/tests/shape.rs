//! The shape-preserving modeling mode on a real mesh: Blender's Suzanne (level-1 Catmull-Clark, from
//! `tests/data/`) with normal and tangential noise, rest = the noisy mesh, α = 0. `Settings::pass_band` keeps the
//! volume that plain span-aware smoothing melts; `RestSettings::layout_prefilter` stops the weights from keeping
//! the noise as spacing; the block kernels agree with the reference on both.

mod common;

use common::{Rng, mean_edge, read_usda};
use glam::DVec3;
use patchrelax::baselines::{TaubinParams, smooth_taubin};
use patchrelax::metrics::{signed_volume, span_variation};
use patchrelax::{Rest, RestSettings, Settings, Stencils, reference, relax};

/// Pass-band and prefilter of the measured configuration (`docs/comparison.md`).
const PASS_BAND: f64 = 0.05;
const ITERATIONS: u32 = 20;

struct Noisy {
    stencils: Stencils,
    clean: Vec<DVec3>,
    noisy: Vec<DVec3>,
}

/// Suzanne with Gaussian noise of 0.3 mean edge lengths along the vertex normal and 0.1 in the tangent plane.
fn noisy_suzanne() -> Noisy {
    let mesh = read_usda("suzanne_cc1.usda");
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let clean = mesh.points;
    let mut normals = vec![DVec3::ZERO; clean.len()];
    let mut at = 0;
    for &c in &mesh.counts {
        let face = &mesh.indices[at..at + c as usize];
        at += c as usize;
        let p = |k: usize| clean[face[k] as usize];
        let n: DVec3 = (1..face.len() - 1).map(|k| (p(k) - p(0)).cross(p(k + 1) - p(0))).sum();
        face.iter().for_each(|&v| normals[v as usize] += n);
    }
    let l = mean_edge(&stencils, &clean);
    let mut rng = Rng::new(7);
    let noisy = clean
        .iter()
        .zip(&normals)
        .map(|(&p, n)| {
            let n = n.normalize_or_zero();
            let g = rng.gaussian3();
            p + l * (0.3 * rng.gaussian() * n + 0.1 * (g - g.dot(n) * n))
        })
        .collect();
    Noisy { stencils, clean, noisy }
}

/// (mean distance to the clean mesh in mean edge lengths, span variation against it, relative volume change).
fn measure(m: &Noisy, x: &[DVec3]) -> (f64, f64, f64) {
    let l = mean_edge(&m.stencils, &m.clean);
    let dist = x.iter().zip(&m.clean).map(|(a, b)| (*a - *b).length()).sum::<f64>() / x.len() as f64 / l;
    let span = span_variation(&m.stencils, x, &m.clean).unwrap().mean;
    let volume = signed_volume(&m.stencils, x).unwrap() / signed_volume(&m.stencils, &m.clean).unwrap() - 1.0;
    (dist, span, volume)
}

fn smoothed(m: &Noisy, prefilter: u32, pass_band: f64) -> Vec<DVec3> {
    let rest_settings = RestSettings { layout_prefilter: prefilter, ..RestSettings::default() };
    let rest = Rest::new(&m.stencils, &m.noisy, &rest_settings).unwrap();
    let mut x = m.noisy.clone();
    let s = Settings { iterations: ITERATIONS, alpha: 0.0, pass_band, ..Settings::default() };
    relax(&m.stencils, &rest, &mut x, &s).unwrap();
    assert!(x.iter().all(|p| p.is_finite()));
    x
}

#[test]
fn pass_band_keeps_the_volume_plain_smoothing_melts() {
    let m = noisy_suzanne();
    let (plain_dist, _, plain_volume) = measure(&m, &smoothed(&m, 0, 0.0));
    let (dist, _, volume) = measure(&m, &smoothed(&m, ITERATIONS, PASS_BAND));
    let mut taubin = m.noisy.clone();
    smooth_taubin(&m.stencils, &mut taubin, &TaubinParams { iterations: ITERATIONS, ..TaubinParams::default() })
        .unwrap();
    let (taubin_dist, _, taubin_volume) = measure(&m, &taubin);
    eprintln!(
        "suzanne: plain dist {plain_dist:.4} vol {plain_volume:+.4}; pass-band dist {dist:.4} vol {volume:+.4}; \
         taubin dist {taubin_dist:.4} vol {taubin_volume:+.4}"
    );
    assert!(plain_volume < -0.2, "plain smoothing no longer shrinks ({plain_volume}): the test lost its point");
    assert!(volume.abs() < 0.015 && volume.abs() < 0.05 * plain_volume.abs(), "volume change {volume}");
    assert!(dist < 0.3 * plain_dist, "distance {dist} vs plain {plain_dist}");
    assert!(dist < 1.1 * taubin_dist, "distance {dist} vs Taubin {taubin_dist}");
}

#[test]
fn layout_prefilter_stops_the_weights_keeping_the_noise() {
    let m = noisy_suzanne();
    let (_, raw_span, _) = measure(&m, &smoothed(&m, 0, PASS_BAND));
    let (_, span, _) = measure(&m, &smoothed(&m, ITERATIONS, PASS_BAND));
    eprintln!("suzanne span variation: weights on the noisy rest {raw_span:.4}, on the prefiltered rest {span:.4}");
    assert!(span < 0.7 * raw_span, "span variation {span} vs {raw_span} without the prefilter");
}

#[test]
fn kernels_agree_with_the_reference_in_shape_mode() {
    let m = noisy_suzanne();
    let rest_settings = RestSettings { layout_prefilter: 5, ..RestSettings::default() };
    let rest = Rest::new(&m.stencils, &m.noisy, &rest_settings).unwrap();
    assert_eq!(rest.settings(), rest_settings);
    for surface_blend in [0.0, 0.8] {
        let s = Settings { iterations: 6, alpha: 0.0, surface_blend, pass_band: 0.1, ..Settings::default() };
        let (mut fast, mut slow) = (m.noisy.clone(), m.noisy.clone());
        let a = relax(&m.stencils, &rest, &mut fast, &s).unwrap();
        let b = reference::relax(&m.stencils, &rest, &mut slow, &s).unwrap();
        assert_eq!(a.iterations, 6);
        assert_eq!(a.iterations, b.iterations);
        let worst = fast.iter().zip(&slow).map(|(p, q)| (*p - *q).length()).fold(0.0, f64::max);
        assert!(worst < 1e-9 * mean_edge(&m.stencils, &m.clean), "beta {surface_blend}: kernels off by {worst}");
        assert!(fast != m.noisy, "nothing moved");
    }
}

#[test]
fn pass_band_outside_its_range_is_refused() {
    let m = noisy_suzanne();
    let rest = Rest::new(&m.stencils, &m.noisy, &RestSettings::default()).unwrap();
    for bad in [1.0, -0.1, f64::NAN] {
        let mut x = m.noisy.clone();
        let s = Settings { alpha: 0.0, pass_band: bad, ..Settings::default() };
        let err = relax(&m.stencils, &rest, &mut x, &s).unwrap_err().to_string();
        assert!(err.contains("passBand"), "{bad}: {err}");
        assert_eq!(x, m.noisy);
    }
}

/// Every accepted pass band is stable for long runs: at the largest, 0.1, Suzanne's bounding box stays within 25 %
/// after 1000 λ|μ pairs (measured 1.19×) and within 3 % at 0.05 (1.015×); larger values, which grew it 110× in 100
/// pairs at 0.9, are refused.
#[test]
fn every_accepted_pass_band_is_bounded_at_k_1000() {
    let n = noisy_suzanne();
    let diagonal = |x: &[DVec3]| {
        let (lo, hi) = x.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
        (hi - lo).length()
    };
    let start = diagonal(&n.noisy);
    let rest =
        Rest::new(&n.stencils, &n.noisy, &RestSettings { layout_prefilter: 20, ..RestSettings::default() }).unwrap();
    for (pass_band, bound) in [(0.05, 1.03), (patchrelax::settings::MAX_PASS_BAND, 1.25)] {
        let mut x = n.noisy.clone();
        let s = Settings { iterations: 1000, alpha: 0.0, pass_band, tolerance: None, ..Settings::default() };
        relax(&n.stencils, &rest, &mut x, &s).unwrap();
        let growth = diagonal(&x) / start;
        assert!(growth < bound && growth > 0.9, "pass band {pass_band}: bounding box {growth}x after 1000 pairs");
    }
    let refused = Settings { pass_band: 0.11, ..Settings::default() }.validate(0).unwrap_err().to_string();
    assert!(refused.contains("[0, 0.1]"), "{refused}");
}
