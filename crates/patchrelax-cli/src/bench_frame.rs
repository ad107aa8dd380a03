//! `patchrelax bench`'s headline: the time to a finished frame. The skinned limb of the rigging mode (elbow bent
//! 125°, wrist twisted 150°, `patchrelax_scenes::limb`) scaled up to about `--vertices` points, clean and with cache
//! noise: the rest is prepared once (as for a shot), then each frame is one `patchrelax::relax` call with the
//! default settings (the rigid hold's setup and the iterations to the tolerance), best of a few runs. The result is
//! checked against the limit: its joint edge error within [`LIMIT_SHARE`] of K = 1000's (every iteration run).

use patchrelax::{Rest, Settings, Stencils};
use patchrelax_scenes::DEFAULT_SEED;
use patchrelax_scenes::limb::limb_with_points;
use std::time::Instant;

/// Timed runs of each frame (the best counts).
const REPEATS: usize = 3;
/// The converged result's joint edge error may differ from K = 1000's by this share of it.
pub const LIMIT_SHARE: f64 = 0.02;
/// Iterations of the limit run.
const LIMIT_ITERATIONS: u32 = 1000;

/// One limb frame measured.
pub struct FrameTime {
    pub name: String,
    pub points: usize,
    /// Rest preparation (stencils + `Rest::new`), once per shot, seconds.
    pub setup: f64,
    /// Best wall time of one frame, seconds.
    pub wall: f64,
    /// Best CPU time of one frame (all threads), seconds: what the machine's other load does not change.
    pub cpu: f64,
    pub iterations: u32,
    pub converged: bool,
    pub joint: f64,
    pub joint_limit: f64,
    pub rigid: f64,
}

impl FrameTime {
    /// True when the frame's joint edge error is within [`LIMIT_SHARE`] of the limit run's.
    pub fn at_limit(&self) -> bool {
        (self.joint - self.joint_limit).abs() <= LIMIT_SHARE * self.joint_limit
    }
}

/// Time one frame of the limb of about `points` points (clean, or with cache noise) with the default settings.
pub fn measure(points: usize, noise: bool) -> Result<FrameTime, String> {
    let sc = limb_with_points(points, DEFAULT_SEED, noise);
    let t = Instant::now();
    let stencils = Stencils::from_polygons(&sc.counts, &sc.indices, sc.rest.len()).map_err(|e| e.to_string())?;
    let rest = Rest::new(&stencils, &sc.rest, &sc.rest_settings).map_err(|e| e.to_string())?;
    let setup = t.elapsed().as_secs_f64();
    let regions = sc.regions.as_ref().ok_or("the limb has no joint regions")?;
    let unit = stencils.mean_edge_length(&sc.rest);
    let run = |s: &Settings| -> Result<(Vec<glam::DVec3>, patchrelax::Stats, f64, f64), String> {
        let mut x = sc.pose.clone();
        let (t, c) = (Instant::now(), patchrelax::clock::cpu_seconds());
        let stats = patchrelax::relax(&stencils, &rest, &mut x, s).map_err(|e| e.to_string())?;
        Ok((x, stats, t.elapsed().as_secs_f64(), patchrelax::clock::cpu_seconds() - c))
    };
    let defaults = Settings::default();
    let (mut wall, mut cpu, mut result) = (f64::INFINITY, f64::INFINITY, None);
    for _ in 0..REPEATS {
        let (x, stats, seconds, cpu_seconds) = run(&defaults)?;
        wall = wall.min(seconds);
        cpu = cpu.min(cpu_seconds);
        result = Some((x, stats));
    }
    let (x, stats) = result.expect("REPEATS > 0");
    let (limit, _, _, _) = run(&Settings { iterations: LIMIT_ITERATIONS, tolerance: None, ..defaults })?;
    Ok(FrameTime {
        name: sc.name.clone(),
        points: sc.rest.len(),
        setup,
        wall,
        cpu,
        iterations: stats.iterations,
        converged: stats.converged,
        joint: regions.joint_edge_error(&stencils, &x, &sc.rest),
        joint_limit: regions.joint_edge_error(&stencils, &limit, &sc.rest),
        rigid: regions.rigid_moved(&x, &sc.pose, unit),
    })
}

/// Measure the clean and the noisy limb and print the table.
pub fn run(points: usize) -> Result<(), String> {
    let threads = rayon::current_num_threads();
    let rows = [measure(points, false)?, measure(points, true)?];
    println!(
        "time to a finished frame: skinned limb (elbow {}°, wrist twist {}°), default settings, {threads} threads, \
         best of {REPEATS}; the limit: K = {LIMIT_ITERATIONS}, every iteration run; CPU ms counts all threads; {}",
        patchrelax_scenes::limb::ELBOW_DEGREES,
        patchrelax_scenes::limb::TWIST_DEGREES,
        crate::bench::cpu_model()
    );
    println!(
        "  {:<11} {:>7} {:>9} {:>10} {:>8} {:>11} {:>10} {:>12} {:>7}  converged result",
        "scene", "points", "setup ms", "frame ms", "CPU ms", "iterations", "joint err", "K 1000 joint", "rigid"
    );
    for r in &rows {
        println!(
            "  {:<11} {:>7} {:>9.1} {:>10.1} {:>8.0} {:>11} {:>10.4} {:>12.4} {:>7.4}  {} (joint within {:.0} % of K {}: \
             {:+.1} %)",
            r.name,
            r.points,
            1e3 * r.setup,
            1e3 * r.wall,
            1e3 * r.cpu,
            format!("{}{}", r.iterations, if r.converged { "" } else { " (cap)" }),
            r.joint,
            r.joint_limit,
            r.rigid,
            if r.at_limit() { "yes" } else { "NO" },
            100.0 * LIMIT_SHARE,
            LIMIT_ITERATIONS,
            100.0 * (r.joint / r.joint_limit - 1.0),
        );
    }
    Ok(())
}
