//! Shared test helpers: a tiny reader for the `.usda` meshes in `tests/data/`, seeded noise and generated meshes.
#![allow(dead_code)]

use glam::DVec3;
use std::path::PathBuf;

/// A polygon mesh as USD stores it.
#[derive(Clone, Debug)]
pub struct Mesh {
    pub counts: Vec<i32>,
    pub indices: Vec<i32>,
    pub points: Vec<DVec3>,
}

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

/// Deterministic generator (SplitMix64) with Gaussian samples.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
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

/// Quad grid with the given column positions `xs` and row positions `ys`, counter-clockwise, vertex `r*nx+c`,
/// height `z(x, y)`.
pub fn grid(xs: &[f64], ys: &[f64], z: impl Fn(f64, f64) -> f64) -> Mesh {
    let (nx, ny) = (xs.len(), ys.len());
    let mut points = Vec::new();
    for &y in ys {
        for &x in xs {
            points.push(DVec3::new(x, y, z(x, y)));
        }
    }
    let mut indices = Vec::new();
    for r in 0..ny - 1 {
        for c in 0..nx - 1 {
            let v = (r * nx + c) as i32;
            indices.extend_from_slice(&[v, v + 1, v + 1 + nx as i32, v + nx as i32]);
        }
    }
    Mesh { counts: vec![4; (nx - 1) * (ny - 1)], indices, points }
}

/// A UV sphere of radius 1 about the y axis: `rings` latitude bands of `segs` quads, triangle fans at the poles
/// (valence `segs` there); vertex 0 is the north pole, 1 the south pole.
pub fn uv_sphere(rings: usize, segs: usize) -> Mesh {
    let mut points = vec![DVec3::Y, -DVec3::Y];
    for r in 1..rings {
        let theta = std::f64::consts::PI * r as f64 / rings as f64;
        for k in 0..segs {
            let phi = std::f64::consts::TAU * k as f64 / segs as f64;
            points.push(DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()));
        }
    }
    let at = |r: usize, k: usize| (2 + (r - 1) * segs + k % segs) as i32;
    let (mut counts, mut indices) = (Vec::new(), Vec::new());
    for k in 0..segs {
        counts.extend([3, 3]);
        indices.extend([0, at(1, k), at(1, k + 1), 1, at(rings - 1, k + 1), at(rings - 1, k)]);
    }
    for r in 1..rings - 1 {
        for k in 0..segs {
            counts.push(4);
            indices.extend([at(r, k), at(r + 1, k), at(r + 1, k + 1), at(r, k + 1)]);
        }
    }
    Mesh { counts, indices, points }
}

/// Graded spacing: `n` positions from 0 growing by `ratio` each step.
pub fn graded(n: usize, ratio: f64) -> Vec<f64> {
    let mut out = vec![0.0];
    let mut step = 1.0;
    for _ in 1..n {
        let last = *out.last().unwrap();
        out.push(last + step);
        step *= ratio;
    }
    out
}

/// Triangulated regular grid (equilateral-ish): each quad split along alternating diagonals is not regular, so use
/// a hexagonal lattice: rows offset by half a step, triangles in both orientations.
pub fn tri_lattice(nx: usize, ny: usize) -> Mesh {
    let h = 3f64.sqrt() / 2.0;
    let mut points = Vec::new();
    for r in 0..ny {
        for c in 0..nx {
            points.push(DVec3::new(c as f64 + 0.5 * (r % 2) as f64, r as f64 * h, 0.0));
        }
    }
    let mut indices = Vec::new();
    let id = |r: usize, c: usize| (r * nx + c) as i32;
    for r in 0..ny - 1 {
        for c in 0..nx - 1 {
            if r % 2 == 0 {
                indices.extend_from_slice(&[id(r, c), id(r, c + 1), id(r + 1, c)]);
                indices.extend_from_slice(&[id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)]);
            } else {
                indices.extend_from_slice(&[id(r, c), id(r + 1, c + 1), id(r + 1, c)]);
                indices.extend_from_slice(&[id(r, c), id(r, c + 1), id(r + 1, c + 1)]);
            }
        }
    }
    let faces = indices.len() / 3;
    Mesh { counts: vec![3; faces], indices, points }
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
