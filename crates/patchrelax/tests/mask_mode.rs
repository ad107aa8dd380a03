//! What a painted mask value means (`Settings::mask_mode`): with the blend meaning a painted 0.5 gives half the
//! effect of no mask, as Maya deltaMush and Blender Corrective Smooth weights do; with the step meaning (the mask
//! scales each iteration's step) the iteration only settles more slowly, so 0.5 gives nearly the whole effect once it
//! has run. The measurement chose blend as the default.

mod common;

use common::*;
use glam::DVec3;
use patchrelax::{MaskMode, Rest, RestSettings, Settings, Stencils, relax};

/// The share of the full effect a result `out` has: its motion from `pose` projected on the unmasked run's.
fn share(pose: &[DVec3], full: &[DVec3], out: &[DVec3]) -> f64 {
    let (mut along, mut norm) = (0.0, 0.0);
    for ((p, f), o) in pose.iter().zip(full).zip(out) {
        along += (*o - *p).dot(*f - *p);
        norm += (*f - *p).length_squared();
    }
    along / norm
}

#[test]
fn a_painted_half_is_half_the_effect_with_the_blend_meaning() {
    let mesh = read_usda("suzanne_cc0.usda");
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let rest = Rest::new(&stencils, &mesh.points, &RestSettings::default()).unwrap();
    let edge = mean_edge(&stencils, &mesh.points);
    let mut rng = Rng::new(21);
    let pose: Vec<DVec3> = mesh.points.iter().map(|p| *p + 0.3 * edge * rng.gaussian3()).collect();
    let run = |settings: &Settings| {
        let mut out = pose.clone();
        relax(&stencils, &rest, &mut out, settings).unwrap();
        out
    };
    let half = Some(vec![0.5; pose.len()]);
    println!("iterations | blend share | step share");
    for iterations in [10, 40, 100] {
        let full = run(&Settings { iterations, ..Settings::default() });
        let mode = |mask_mode| {
            share(&pose, &full, &run(&Settings { iterations, mask: half.clone(), mask_mode, ..Settings::default() }))
        };
        let (blend, step) = (mode(MaskMode::Blend), mode(MaskMode::Step));
        println!("{iterations:>10} | {:>10.1} % | {:>9.1} %", 100.0 * blend, 100.0 * step);
        assert!((blend - 0.5).abs() < 1e-9, "blend: {blend}");
        if iterations >= 40 {
            assert!(step > 0.85, "step: {step}");
        }
    }
    assert_eq!(Settings::default().mask_mode, MaskMode::Blend);
}

#[test]
fn a_mask_of_zeros_and_ones_means_the_same_either_way() {
    let mesh = read_usda("suzanne_cc0.usda");
    let stencils = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let rest = Rest::new(&stencils, &mesh.points, &RestSettings::default()).unwrap();
    let mut rng = Rng::new(5);
    let pose: Vec<DVec3> = mesh.points.iter().map(|p| *p + 0.01 * rng.gaussian3()).collect();
    let mask: Vec<f64> = (0..pose.len()).map(|i| if i % 3 == 0 { 0.0 } else { 1.0 }).collect();
    let run = |mask_mode| {
        let mut out = pose.clone();
        relax(&stencils, &rest, &mut out, &Settings { mask: Some(mask.clone()), mask_mode, ..Settings::default() })
            .unwrap();
        out
    };
    let (blend, step) = (run(MaskMode::Blend), run(MaskMode::Step));
    assert!(blend == step, "a 0/1 mask relaxes differently with the blend and the step meanings");
    assert!((0..pose.len()).filter(|i| i % 3 == 0).all(|i| blend[i] == pose[i]));
}
