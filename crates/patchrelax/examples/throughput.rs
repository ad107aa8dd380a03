//! Quick throughput probe: vertex-iterations per second of the method and the uniform Laplacian on a noisy torus.
//! `cargo run --release -p patchrelax --example throughput -- [threads]` (the criterion bench is the reference);
//! `ONLY=3d` (or `3d-literal`, `3d-fit`, `surface0.8`, `3d-nesterov`, `3d-fold45`) times one configuration, e.g. under `perf record`.

use glam::DVec3;
use patchrelax::baselines::{SmoothParams, smooth_uniform};
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};
use std::time::Instant;

fn torus(nu: usize, nv: usize) -> (Vec<i32>, Vec<i32>, Vec<DVec3>) {
    let m = patchrelax_meshgen::torus(nu, nv, 1.0, 0.3);
    (m.counts, m.indices, m.points)
}

fn main() {
    let threads: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let (nu, nv) = match std::env::var("TORUS").ok().as_deref() {
        Some("small") => (100, 50),
        _ => (400, 250),
    };
    let (c, i, rest) = torus(nu, nv);
    let mut seed = 1u64;
    let pose: Vec<DVec3> = rest
        .iter()
        .map(|p| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            *p + DVec3::splat(((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.005)
        })
        .collect();
    pool.install(|| {
        let n = rest.len() as f64;
        let k: u32 = std::env::var("K").ok().and_then(|k| k.parse().ok()).unwrap_or(40);
        let t = Instant::now();
        let st = Stencils::from_polygons(&c, &i, rest.len()).unwrap();
        let ts = t.elapsed().as_secs_f64();
        let fit = RestSettings { rotation_mode: patchrelax::RotationMode::Fit, ..RestSettings::default() };
        for (name, rs, s) in [
            ("3d", RestSettings::default(), Settings { iterations: k, ..Settings::default() }),
            ("3d-literal", RestSettings::literal(), Settings { iterations: k, ..Settings::literal() }),
            ("3d-fit", fit, Settings { iterations: k, ..Settings::default() }),
            ("surface0.8", RestSettings::default(), Settings { iterations: k, surface_blend: 0.8, ..Settings::default() }),
            // The per-iteration cost of the momentum pass and of the fold guard (same iteration count).
            (
                "3d-nesterov",
                RestSettings::default(),
                Settings { iterations: k, acceleration: patchrelax::Acceleration::Nesterov, ..Settings::default() },
            ),
            ("3d-fold45", RestSettings::default(), Settings { iterations: k, max_face_turn: Some(45.0), ..Settings::default() }),
        ] {
            if std::env::var("ONLY").is_ok_and(|only| only != name) {
                continue;
            }
            let t = Instant::now();
            let r = Rest::new(&st, &rest, &rs).unwrap();
            let tr = t.elapsed().as_secs_f64();
            println!(
                "{name:<12} heap bytes per vertex: stencils {:.0}, rest {:.0}",
                st.heap_bytes() as f64 / n,
                r.heap_bytes() as f64 / n
            );
            let mut x = pose.clone();
            let (t, cpu) = (Instant::now(), patchrelax::clock::cpu_seconds());
            relax(&st, &r, &mut x, &s).unwrap();
            let (dt, dcpu) = (t.elapsed().as_secs_f64(), patchrelax::clock::cpu_seconds() - cpu);
            if std::env::var("REFERENCE").is_ok_and(|v| v == "0") {
                println!(
                    "{name:<12} {:>7.1} M v-it/s wall, {:>7.1} M v-it/s per CPU second; setup {:.1} ms (stencils {:.1}) \
                     = {:.1} iterations",
                    n * k as f64 / dt / 1e6,
                    n * k as f64 / dcpu / 1e6,
                    (ts + tr) * 1e3,
                    ts * 1e3,
                    (ts + tr) / (dt / k as f64)
                );
                continue;
            }
            let mut xr = pose.clone();
            let t = Instant::now();
            patchrelax::reference::relax(&st, &r, &mut xr, &s).unwrap();
            let dtr = t.elapsed().as_secs_f64();
            let edge = r.mean_edge_length();
            let dev: Vec<f64> = x.iter().zip(&xr).map(|(a, b)| (*a - *b).length() / edge).collect();
            println!(
                "{name:<12} reference {:>7.1} M v-it/s; fast vs reference: mean {:.2e}, max {:.2e} mean edges",
                n * k as f64 / dtr / 1e6,
                dev.iter().sum::<f64>() / dev.len() as f64,
                dev.iter().copied().fold(0.0, f64::max)
            );
            println!(
                "{name:<12} {:>7.1} M v-it/s  setup {:.1} ms (stencils {:.1})",
                n * k as f64 / dt / 1e6,
                (ts + tr) * 1e3,
                ts * 1e3
            );
        }
        let mut x = pose.clone();
        let t = Instant::now();
        smooth_uniform(&st, &mut x, &SmoothParams { iterations: k, ..SmoothParams::default() }).unwrap();
        println!("laplacian    {:>7.1} M v-it/s", n * k as f64 / t.elapsed().as_secs_f64() / 1e6);
    });
}
