//! Shared test helpers: a tiny reader for the `.usda` meshes in `tests/data/`, seeded noise, and the generated
//! meshes of `patchrelax-meshgen` under the names the tests use.
#![allow(dead_code, unused_imports)]

use glam::DVec3;
use std::path::PathBuf;

/// A polygon mesh as USD stores it.
pub use patchrelax_meshgen::Mesh;
/// Graded spacing: `n` positions from 0, steps growing by `ratio`.
pub use patchrelax_meshgen::graded;
/// Quad grid over column positions `xs` and row positions `ys`, counter-clockwise, vertex `r * nx + c`, height
/// `z(x, y)`.
pub use patchrelax_meshgen::tensor_grid as grid;
/// Equilateral triangle lattice (rows offset by half a step, valence 6 inside).
pub use patchrelax_meshgen::tri_lattice;
/// A UV sphere of radius 1 about the y axis, triangle fans at the poles; vertex 0 is the north pole, 1 the south.
pub use patchrelax_meshgen::uv_sphere;

/// Path of a mesh in the repository's `tests/data/` (third-party meshes; credits in `tests/data/README.md`).
pub fn data_mesh_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(name)
}

/// Read `faceVertexCounts`, `faceVertexIndices` and `points` of the single mesh in a `tests/data/` `.usda` file.
pub fn read_usda(name: &str) -> Mesh {
    let path = data_mesh_path(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let array = |key: &str| -> String {
        let start = text.find(key).unwrap_or_else(|| panic!("{key} missing in {name}"));
        let eq = start + text[start..].find('=').unwrap();
        let open = eq + text[eq..].find('[').unwrap();
        let close = open + text[open..].find(']').unwrap();
        text[open + 1..close].to_string()
    };
    let ints = |s: String| s.split(',').filter(|t| !t.trim().is_empty()).map(|t| t.trim().parse().unwrap()).collect();
    let floats: Vec<f64> = array("point3f[] points")
        .split([',', '(', ')'])
        .filter(|t| !t.trim().is_empty())
        .map(|t| t.trim().parse().unwrap())
        .collect();
    Mesh {
        counts: ints(array("int[] faceVertexCounts")),
        indices: ints(array("int[] faceVertexIndices")),
        points: floats.chunks(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect(),
    }
}

/// Deterministic generator (SplitMix64) with Gaussian samples (Box–Muller from `max(u, 1e-300)`, the tests' own
/// sequence).
pub struct Rng(patchrelax_meshgen::SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(patchrelax_meshgen::SplitMix64::new(seed))
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0.unit()
    }
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn gaussian3(&mut self) -> DVec3 {
        DVec3::new(self.gaussian(), self.gaussian(), self.gaussian())
    }
}

/// Mean length of the mesh's edges.
pub fn mean_edge(stencils: &patchrelax::Stencils, points: &[DVec3]) -> f64 {
    let edges = stencils.edges();
    edges.iter().map(|&(a, b)| (points[a as usize] - points[b as usize]).length()).sum::<f64>() / edges.len() as f64
}

/// A full configuration of a test run: what the rest is built with and the per-run settings.
#[derive(Clone, Debug, Default)]
pub struct Config {
    pub rest: patchrelax::RestSettings,
    pub run: patchrelax::Settings,
}

impl Config {
    /// The talk's method exactly (`RestSettings::literal()` + `Settings::literal()`).
    pub fn literal() -> Self {
        Config { rest: patchrelax::RestSettings::literal(), run: patchrelax::Settings::literal() }
    }

    /// The same with another rotation mode.
    pub fn rotation(&self, rotation_mode: patchrelax::RotationMode) -> Self {
        Config { rest: patchrelax::RestSettings { rotation_mode, ..self.rest }, run: self.run.clone() }
    }

    /// The same with other per-run settings.
    pub fn with(&self, run: patchrelax::Settings) -> Self {
        Config { rest: self.rest, run }
    }
}
