//! Rigging mode (docs/rigging.md), asserted with margin on the skinned limb at its docs size (clean and with cache
//! noise), on the demo's tube (likewise) and on the coarse small limb, whose hand is only two rings long: the defaults run each frame to a limit that keeps the pose; at that limit the joint's edge error is well below the
//! best of Delta Mush and Corrective Smooth at any K in 10–200, the rigid parts stay where the rig put them, no more
//! faces are inverted than in the input, and a cap of 1000 iterations gives the default's result.

use glam::DVec3;
use patchrelax::baselines::{CorrectiveSmooth, CorrectiveSmoothParams, DeltaMush, DeltaMushParams, SmoothType};
use patchrelax::metrics::inverted_faces;
use patchrelax::{Rest, Settings, Stats, Stencils, relax};
use patchrelax_scenes::limb::limb;
use patchrelax_scenes::tube::tube;
use patchrelax_scenes::{DEFAULT_SEED, Scenario, Size};

struct Measured {
    joint: f64,
    rigid: f64,
    inverted: usize,
}

fn measure(sc: &Scenario, st: &Stencils, x: &[DVec3]) -> Measured {
    let regions = sc.regions.as_ref().unwrap();
    Measured {
        joint: regions.joint_edge_error(st, x, &sc.rest),
        rigid: regions.rigid_moved(x, &sc.pose, st.mean_edge_length(&sc.rest)),
        inverted: inverted_faces(st, x, sc.orientation()).unwrap(),
    }
}

/// The lowest joint edge error of Delta Mush and Corrective Smooth (simple and length-weighted) at K in 10–200.
fn best_peer(sc: &Scenario, st: &Stencils) -> f64 {
    let mut best = f64::INFINITY;
    for k in [10, 20, 50, 100, 200] {
        let mush = DeltaMushParams { smoothing_iterations: k, lambda: 0.5, pin_boundary: false, scale: 1.0 };
        let mut outputs = vec![DeltaMush::bind(st, &sc.rest, &mush).unwrap().deform(st, &sc.pose).unwrap()];
        for smooth_type in [SmoothType::Simple, SmoothType::LengthWeighted] {
            let p = CorrectiveSmoothParams { iterations: k, lambda: 0.5, smooth_type, pin_boundary: false, scale: 1.0 };
            outputs.push(CorrectiveSmooth::bind(st, &sc.rest, &p).unwrap().deform(st, &sc.pose).unwrap());
        }
        for x in &outputs {
            best = best.min(measure(sc, st, x).joint);
        }
    }
    best
}

fn relaxed(sc: &Scenario, st: &Stencils, s: &Settings) -> (Vec<DVec3>, Stats) {
    let rest = Rest::new(st, &sc.rest, &sc.rest_settings).unwrap();
    let mut x = sc.pose.clone();
    let stats = relax(st, &rest, &mut x, s).unwrap();
    (x, stats)
}

#[test]
fn the_defaults_beat_every_peer_at_the_joint_and_keep_the_rigid_parts() {
    // The limb and the demo's tube, each clean and with cache noise (measured: joint 0.66x / 0.63x / 0.71x / 0.71x
    // the best peer; rigid 0 / 0.0092 / 0 / 0.0098).
    for noise in [false, true] {
        for sc in [limb(Size::Large, DEFAULT_SEED, noise), tube(Size::Large, DEFAULT_SEED, noise)] {
            check_against_peers(&sc);
        }
    }
}

/// The rigging targets on `sc`: converged, joint below 0.8x the best peer, rigid parts within 0.01 mean edges of
/// where the rig put them, no more inverted faces than the input.
fn check_against_peers(sc: &Scenario) {
    let st = sc.stencils();
    let (input, peer) = (measure(sc, &st, &sc.pose), best_peer(sc, &st));
    let (x, stats) = relaxed(sc, &st, &Settings::default());
    let m = measure(sc, &st, &x);
    let what = format!(
        "{}: joint {:.4} (input {:.4}, best peer {peer:.4}), rigid {:.4} (input {:.4}), inverted {} (input {}), {stats:?}",
        sc.name, m.joint, input.joint, m.rigid, input.rigid, m.inverted, input.inverted
    );
    assert!(stats.converged && !stats.diverged, "{what}");
    assert!(m.joint < 0.8 * peer, "{what}");
    assert!(m.rigid < 0.01, "{what}");
    assert!(m.inverted <= input.inverted, "{what}");
}

#[test]
fn more_iterations_never_hurt_and_the_default_reaches_the_limit() {
    let sc = limb(Size::Large, DEFAULT_SEED, false);
    let st = sc.stencils();
    let default = measure(&sc, &st, &relaxed(&sc, &st, &Settings::default()).0);
    let long = Settings { iterations: 1000, ..Settings::default() };
    let (x, _) = relaxed(&sc, &st, &long);
    let at_1000 = measure(&sc, &st, &x);
    assert!((at_1000.joint - default.joint).abs() <= 0.02 * default.joint, "{} vs {}", at_1000.joint, default.joint);
    // Every iteration run, no tolerance: the joint error never grows back and the rigid parts never move.
    let mut last = f64::INFINITY;
    for k in [20, 50, 100, 200, 400] {
        let s = Settings { iterations: k, tolerance: None, ..Settings::default() };
        let m = measure(&sc, &st, &relaxed(&sc, &st, &s).0);
        assert!(m.joint <= 1.02 * last, "K {k}: joint {} after {last}", m.joint);
        assert!(m.rigid < 0.01, "K {k}: rigid parts moved {}", m.rigid);
        last = m.joint;
    }
}

#[test]
fn without_the_hold_the_limb_unbends() {
    // The talk's fixed point is the rest: with the hold off the rigid parts drift as K grows (what the hold fixes).
    let sc = limb(Size::Large, DEFAULT_SEED, false);
    let st = sc.stencils();
    let s = Settings { iterations: 400, tolerance: None, hold_rigid: false, ..Settings::default() };
    let loose = measure(&sc, &st, &relaxed(&sc, &st, &s).0);
    let held = measure(&sc, &st, &relaxed(&sc, &st, &Settings { hold_rigid: true, ..s }).0);
    assert!(
        loose.rigid > 10.0 * held.rigid.max(0.005),
        "rigid parts moved {} without the hold, {} with",
        loose.rigid,
        held.rigid
    );
}

#[test]
fn a_short_end_keeps_the_rigs_twist_on_a_coarse_limb() {
    // The small limb's hand is two rings long: every 3-ring patch of the filtered copies reaches into the twisted
    // wrist, so without the unfiltered measure the hand was free and untwisted toward the rest by about 90° (36
    // faces turned against the rig's 0, clean; 50 with cache noise). Its end ring must stay near where the rig put it.
    for noise in [false, true] {
        let sc = limb(Size::Small, DEFAULT_SEED, noise);
        let st = sc.stencils();
        let input = measure(&sc, &st, &sc.pose);
        let (x, stats) = relaxed(&sc, &st, &Settings::default());
        let m = measure(&sc, &st, &x);
        let clean = sc.regions.as_ref().unwrap().clean_pose.as_deref().unwrap_or(&sc.pose);
        let unit = st.mean_edge_length(&sc.rest);
        let end = (0..sc.rest.len()).filter(|&i| sc.rest[i].x > 1.99).collect::<Vec<_>>();
        let moved = end.iter().map(|&i| (x[i] - clean[i]).length()).sum::<f64>() / (end.len() as f64 * unit);
        let what = format!(
            "{}: hand end moved {moved:.4} mean edges, joint {:.4} (input {:.4}), inverted {} (input {}), {stats:?}",
            sc.name, m.joint, input.joint, m.inverted, input.inverted
        );
        eprintln!("{what}");
        // Measured 0.02 clean and 0.47 with cache noise (0.1 mean edges RMS), where the second measure sees the
        // noisy hand only partly rigid; 2.0-3.1 when the hand was free.
        assert!(!end.is_empty() && moved < if noise { 0.6 } else { 0.2 }, "{what}");
        assert!(m.inverted <= input.inverted + 2, "{what}");
        assert!(m.joint < 0.7 * input.joint, "{what}");
        assert!(stats.converged, "{what}");
    }
}

#[test]
fn at_a_hard_weight_step_the_forced_stretch_is_spread_as_evenly_as_geometry_allows() {
    // The articulation scene (a hard weight step, rotation about the tube's axis) opens the outside of the elbow: with
    // the parts three rings from the step where the rig put them (what "rigid" measures), every line of edges along
    // the tube between the last held ring on each side must cover the held ends' distance. Its length-weighted
    // stretch is at least the excess of that distance over its rest length, whatever a relaxation does: this bound
    // (0.72 of the rest length) is why no method meets both the joint target and the rigid one there (the best peer
    // reaches joint 0.30 by moving the "rigid" parts 0.32 mean edges). The defaults sit at the bound (0.67: their
    // held rings next to the free zone give a little, rigid moved 0.020).
    let sc = patchrelax_scenes::articulation(Size::Large, DEFAULT_SEED);
    let st = sc.stencils();
    let regions = sc.regions.as_ref().unwrap();
    let segments = 24;
    let rings = sc.rest.len() / segments;
    let free: Vec<usize> = (0..rings).filter(|&k| !regions.rigid[k * segments]).collect();
    let (lo, hi) = (free[0] - 1, free[free.len() - 1] + 1);
    assert!(free.iter().all(|&k| k > lo && k < hi) && hi - lo == free.len() + 1, "one free zone: {free:?}");
    let (x, stats) = relaxed(&sc, &st, &Settings::default());
    let (mut excess, mut rest_length, mut stretch) = (0.0, 0.0, 0.0);
    for s in 0..segments {
        let at = |k: usize| k * segments + s;
        let l0: f64 = (lo..hi).map(|k| (sc.rest[at(k + 1)] - sc.rest[at(k)]).length()).sum();
        excess += ((sc.pose[at(hi)] - sc.pose[at(lo)]).length() - l0).max(0.0);
        rest_length += l0;
        stretch += (lo..hi)
            .map(|k| ((x[at(k + 1)] - x[at(k)]).length() - (sc.rest[at(k + 1)] - sc.rest[at(k)]).length()).abs())
            .sum::<f64>();
    }
    let (bound, got) = (excess / rest_length, stretch / rest_length);
    let m = measure(&sc, &st, &x);
    let what = format!("stretch {got:.4} against the bound {bound:.4}; rigid moved {:.4}; {stats:?}", m.rigid);
    eprintln!("{what}");
    assert!(bound > 0.6, "{what}");
    assert!(got < 1.05 * bound, "{what}");
    assert!(m.rigid < 0.03, "{what}");
}
