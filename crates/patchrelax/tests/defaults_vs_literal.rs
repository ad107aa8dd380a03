//! No accuracy lost to stability: where the literal method converges, the stabilised defaults must not
//! end behind it. The case that showed a gap: a twisted noisy UV sphere (rest = the sphere), where the strict
//! most-tangential anchor ended 9 % behind the literal first spoke at K = 100 (`stabilise::anchor`).

mod common;

use common::{Rng, mean_edge, uv_sphere};
use glam::{DQuat, DVec3};
use patchrelax::metrics::edge_length_error;
use patchrelax::{Rest, RestSettings, Settings, Stencils, relax};

/// Twist about y through the origin, `degrees` from pole to pole, plus Gaussian noise of `sigma` mean edges.
fn twisted(stencils: &Stencils, points: &[DVec3], degrees: f64, sigma: f64) -> Vec<DVec3> {
    let l = mean_edge(stencils, points);
    let mut rng = Rng::new(3);
    points
        .iter()
        .map(|p| DQuat::from_rotation_y(0.5 * p.y * degrees.to_radians()) * *p + sigma * l * rng.gaussian3())
        .collect()
}

fn edge_error(stencils: &Stencils, rest: &[DVec3], pose: &[DVec3], rs: &RestSettings, s: &Settings) -> f64 {
    let prepared = Rest::new(stencils, rest, rs).unwrap();
    let mut x = pose.to_vec();
    relax(stencils, &prepared, &mut x, s).unwrap();
    edge_length_error(stencils, &x, rest).unwrap().mean
}

#[test]
fn defaults_keep_up_with_the_literal_method_on_a_twisted_noisy_uv_sphere() {
    let mesh = uv_sphere(16, 24);
    let (stencils, sphere) =
        (Stencils::from_polygons(&mesh.counts, &mesh.indices, mesh.points.len()).unwrap(), mesh.points);
    for (degrees, sigma) in [(90.0, 0.1), (60.0, 0.05)] {
        let pose = twisted(&stencils, &sphere, degrees, sigma);
        let start = edge_length_error(&stencils, &pose, &sphere).unwrap().mean;
        // The stabilised method against the talk's on restoring the rest: the rigid hold, which keeps a pose's rigid
        // parts (here the twisted poles), is off, and every iteration runs.
        let k = Settings { iterations: 100, tolerance: None, hold_rigid: false, ..Settings::default() };
        let defaults = edge_error(&stencils, &sphere, &pose, &RestSettings::default(), &k);
        let literal = edge_error(
            &stencils,
            &sphere,
            &pose,
            &RestSettings::literal(),
            &Settings { iterations: 100, ..Settings::literal() },
        );
        eprintln!("{degrees} deg, sigma {sigma}: start {start:.4}, defaults {defaults:.5}, literal {literal:.5}");
        assert!(literal < 0.5 * start, "the literal method must converge here: {literal} vs {start}");
        assert!(defaults < 1.03 * literal, "{degrees} deg: defaults {defaults} vs literal {literal}");
    }
}
