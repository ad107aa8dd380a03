//! Print the rest star of given vertices (experiment helper for ALGORITHM.md §13).
#[path = "../tests/common/mod.rs"]
mod common;
use patchrelax::{Rest, Settings, Stencils};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mesh = common::read_usda(&a[1]);
    let st = Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap();
    let rest = Rest::new(&st, &mesh.points, &Settings::default()).unwrap();
    for v in a[2..].iter().map(|s| s.parse::<usize>().unwrap()) {
        let ring = st.ring(v);
        let e: Vec<_> = ring.iter().map(|&j| mesh.points[j as usize] - mesh.points[v]).collect();
        let n = e.len();
        let m = if st.is_boundary(v) { n - 1 } else { n };
        let sum: f64 = (0..m).map(|k| patchrelax::decal::angle(e[k], e[(k + 1) % n])).sum();
        println!(
            "v{v} boundary={} ring={ring:?} nb_boundary={:?} angle_sum/2pi={:.3} w={:?} lens={:?}",
            st.is_boundary(v),
            ring.iter().map(|&j| st.is_boundary(j as usize)).collect::<Vec<_>>(),
            sum / std::f64::consts::TAU,
            rest.weights(&st, v).iter().map(|w| (w * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            e.iter().map(|x| (x.length() * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
    }
}
