//! Error over time for one mesh/setting (experiment driver for ALGORITHM.md §13).
//! `cargo run --release -p patchrelax --example probe -- MESH ROT PIN BETA [literal]`

#[path = "../tests/common/mod.rs"]
mod common;

use common::{Rng, mean_edge, read_usda};
use patchrelax::{Rest, RotationMode, Settings, Stencils, relax};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mesh = read_usda(&a[1]);
    let rot = if a[2] == "fit" { RotationMode::Fit } else { RotationMode::Frames };
    let pin = a[3] == "pinned";
    let beta: f64 = a[4].parse().unwrap();
    let base = if a.get(5).map(String::as_str) == Some("literal") { Settings::literal() } else { Settings::default() };
    let st = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let l = mean_edge(&st, &mesh.points);
    let mut rng = Rng::new(7);
    let mut x: Vec<_> = mesh.points.iter().map(|p| *p + 0.05 * l * rng.gaussian3()).collect();
    let s = Settings { iterations: 25, rotation_mode: rot, pin_boundary: pin, surface_blend: beta, ..base };
    let rest = Rest::new(&st, &mesh.points, &s).unwrap();
    let err = |x: &[glam::DVec3]| x.iter().zip(&mesh.points).map(|(a, b)| (*a - *b).length()).fold(0.0, f64::max) / l;
    let worst = |x: &[glam::DVec3]| {
        (0..x.len())
            .max_by(|&i, &j| (x[i] - mesh.points[i]).length().total_cmp(&(x[j] - mesh.points[j]).length()))
            .unwrap()
    };
    print!("start {:.3}", err(&x));
    let x_start = x.clone();
    for k in [1u32, 4, 16, 32, 64] {
        let mut x = x_start.clone();
        relax(&st, &rest, &mut x, &Settings { iterations: 25 * k, ..s.clone() }).unwrap();
        let w = worst(&x);
        let nrm: glam::DVec3 = st
            .vertex_faces(w)
            .iter()
            .map(|&f| {
                let c = st.face(f as usize);
                let mut s = glam::DVec3::ZERO;
                for q in 0..c.len() {
                    s += mesh.points[c[q] as usize].cross(mesh.points[c[(q + 1) % c.len()] as usize]);
                }
                s
            })
            .sum::<glam::DVec3>()
            .normalize();
        let e = x[w] - mesh.points[w];
        print!(
            " | {}:{:.3} n{:.2} v{}{} val{}",
            k * 25,
            err(&x),
            e.dot(nrm) / l,
            w,
            if st.is_boundary(w) { "b" } else { "" },
            st.ring(w).len()
        );
    }
    println!();
}
