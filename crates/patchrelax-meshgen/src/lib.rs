//! Procedural meshes for the workspace's tests, benches, examples and scenes: quad grids (open, ring, torus),
//! tori, graded tubes, UV and cube spheres, a unit cube, triangle lattices and a seeded random number generator.
//! Plain data out, in USD layout (`faceVertexCounts`, `faceVertexIndices` as `i32`) with `DVec3` points; no
//! dependency on the relaxation core, so the core itself can use it in its own tests.
//!
//! ```
//! use patchrelax_meshgen::{Wrap, quad_grid, torus};
//! let ring = quad_grid(8, 3, Wrap::Columns); // 8 columns around, 3 rows: 16 quads
//! assert_eq!(ring.face_count(), 16);
//! let t = torus(12, 8, 2.0, 0.5);
//! assert_eq!(t.euler_characteristic(), 0);
//! ```

pub mod cube;
pub mod grid;
pub mod mesh;
pub mod rng;
pub mod sphere;
pub mod torus;
pub mod triangles;
pub mod tube;

pub use cube::{cube_sphere, unit_cube};
pub use grid::{Wrap, graded, grid, grid_points, quad_grid, tensor_grid};
pub use mesh::{FaceEdit, Mesh, Topology, to_f32, to_f64};
pub use rng::SplitMix64;
pub use sphere::{fibonacci_sphere, uv_sphere};
pub use torus::{torus, torus_point, torus_topology, turn};
pub use triangles::tri_lattice;
pub use tube::{tube, tube_points};
