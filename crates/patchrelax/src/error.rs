//! Typed errors for invalid input to the relaxation core.
//!
//! Every error names the face, corner or vertex at fault so a caller (the USD processor, the CLI, the
//! bridges) can add the file and prim and show a one-line reason.

/// Why the core refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The mesh has no points or no faces.
    #[error("empty mesh: {0}")]
    EmptyMesh(&'static str),
    /// A face vertex count is negative or smaller than 3.
    #[error("face {face} has {count} vertices (a polygon needs at least 3)")]
    FaceTooSmall { face: usize, count: i64 },
    /// `faceVertexCounts` does not add up to the length of `faceVertexIndices`.
    #[error("faceVertexCounts sum to {expected} but faceVertexIndices has {got} entries")]
    IndexCountMismatch { expected: usize, got: usize },
    /// A face refers to a point that does not exist.
    #[error("face {face} corner {corner} refers to point {index}, but the mesh has {point_count} points")]
    IndexOutOfRange { face: usize, corner: usize, index: i64, point_count: usize },
    /// A points array does not have one entry per mesh point.
    #[error("{what} has {got} points but the topology has {expected}")]
    PointCountMismatch { what: &'static str, expected: usize, got: usize },
    /// A coordinate is NaN or infinite.
    #[error("{what} point {vertex} is not finite: ({x}, {y}, {z})")]
    NonFinite { what: &'static str, vertex: usize, x: f64, y: f64, z: f64 },
    /// A mask value is NaN or outside `[0, 1]`.
    #[error("mask value {value} at vertex {vertex} is outside [0, 1]")]
    BadMask { vertex: usize, value: f64 },
    /// An attachment weight is NaN or outside `[0, 1]`, or its target is not finite (value NaN).
    #[error("attachment at vertex {vertex} is invalid: weight {value} (weights lie in [0, 1], targets are finite)")]
    BadAttachment { vertex: usize, value: f64 },
    /// The relaxation produced a NaN or infinite point (or one beyond the range of the caller's float type).
    #[error("relaxation diverged: relaxed point {vertex} is not finite after {iterations} iterations: ({x}, {y}, {z})")]
    NonFiniteResult { vertex: usize, iterations: u32, x: f64, y: f64, z: f64 },
    /// A setting is out of its valid range.
    #[error("setting {name} = {value} is invalid: {reason}")]
    BadSetting { name: &'static str, value: f64, reason: &'static str },
}

/// Result type of the core.
pub type Result<T> = std::result::Result<T, Error>;
