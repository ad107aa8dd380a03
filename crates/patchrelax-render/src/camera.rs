//! Orthographic camera: view directions, automatic framing of a bounding box (or of
//! several meshes, so comparison panels share one camera), focus on a ball (a region of
//! interest such as an elbow), zoom, and world-to-pixel projection.
//!
//! The projection is orthographic (no perspective distortion), which keeps panels of
//! differently deformed meshes directly comparable. The default view is a 3/4 view
//! from azimuth 35° (turned from the front towards +X) and elevation 20°.

use crate::mesh::MeshRef;
use crate::vecmath::{cross, dot, normalize, sub};

/// Fraction of the viewport the framed box may span is `1 / FRAME_MARGIN`.
const FRAME_MARGIN: f64 = 1.08;
/// Elevations are clamped just short of the poles so the screen basis stays defined.
const MAX_ELEVATION_DEG: f64 = 89.9;

/// Where the camera looks from. Azimuth turns from the front (+Z for Y-up, −Y for
/// Z-up) towards +X; elevation lifts towards the up axis.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ViewDir {
    /// Azimuth 35°, elevation 20°.
    #[default]
    ThreeQuarter,
    Front,
    Back,
    /// From +X.
    Right,
    /// From −X.
    Left,
    Top,
    Bottom,
    /// Any direction; non-finite angles fall back to the 3/4 view.
    Orbit {
        azimuth_deg: f64,
        elevation_deg: f64,
    },
}

impl ViewDir {
    fn angles_deg(self) -> (f64, f64) {
        match self {
            ViewDir::ThreeQuarter => (35.0, 20.0),
            ViewDir::Front => (0.0, 0.0),
            ViewDir::Back => (180.0, 0.0),
            ViewDir::Right => (90.0, 0.0),
            ViewDir::Left => (-90.0, 0.0),
            ViewDir::Top => (0.0, 90.0),
            ViewDir::Bottom => (0.0, -90.0),
            ViewDir::Orbit { azimuth_deg, elevation_deg } if azimuth_deg.is_finite() && elevation_deg.is_finite() => {
                (azimuth_deg, elevation_deg)
            }
            ViewDir::Orbit { .. } => ViewDir::ThreeQuarter.angles_deg(),
        }
    }
}

/// The scene's up axis (USD `upAxis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UpAxis {
    #[default]
    Y,
    Z,
}

/// An orthographic camera: an orthonormal screen basis around `center`, and the
/// half-size (`[horizontal, vertical]`, world units) of the region to fit into the
/// viewport. `forward` points away from the viewer; depth grows along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub center: [f64; 3],
    pub right: [f64; 3],
    pub up: [f64; 3],
    pub forward: [f64; 3],
    pub half_extent: [f64; 2],
}

impl Camera {
    /// Frames the box `bounds_min..bounds_max` seen from `view`. Non-finite or inverted
    /// bounds are replaced by the unit cube around the origin.
    pub fn frame(bounds_min: [f64; 3], bounds_max: [f64; 3], view: ViewDir, up_axis: UpAxis) -> Camera {
        let valid =
            (0..3).all(|k| bounds_min[k].is_finite() && bounds_max[k].is_finite() && bounds_min[k] <= bounds_max[k]);
        let (lo, hi) = if valid { (bounds_min, bounds_max) } else { ([-0.5; 3], [0.5; 3]) };
        let (right, up, forward) = basis(view, up_axis);
        let center: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let half: [f64; 3] = std::array::from_fn(|k| 0.5 * (hi[k] - lo[k]));
        let extent = |axis: [f64; 3]| (0..3).map(|k| (half[k] * axis[k]).abs()).sum::<f64>();
        let (hx, hy) = (extent(right), extent(up));
        let largest = hx.max(hy);
        let half_extent = if largest.is_finite() && largest > 0.0 {
            [hx.max(largest * 1e-6), hy.max(largest * 1e-6)]
        } else {
            [1.0, 1.0]
        };
        Camera { center, right, up, forward, half_extent }
    }

    /// Frames the ball of `radius` around `center` seen from `view`: everything inside the
    /// ball is in the frame, and the ball spans the smaller image side (less the usual
    /// margin). Whatever lies outside is cut off at the image border. A non-finite
    /// centre or a radius that is not finite and positive falls back like [`Camera::frame`].
    pub fn focus(center: [f64; 3], radius: f64, view: ViewDir, up_axis: UpAxis) -> Camera {
        if !(crate::vecmath::is_finite(center) && radius.is_finite() && radius > 0.0) {
            return Camera::frame([f64::NAN; 3], [f64::NAN; 3], view, up_axis);
        }
        let (right, up, forward) = basis(view, up_axis);
        Camera { center, right, up, forward, half_extent: [radius, radius] }
    }

    /// This camera with the framed region `zoom` times smaller around the same centre
    /// (`zoom > 1` magnifies). A zoom that is not finite and positive leaves it unchanged.
    pub fn zoomed(self, zoom: f64) -> Camera {
        if !(zoom.is_finite() && zoom > 0.0) {
            return self;
        }
        let half_extent = self.half_extent.map(|h| h / zoom);
        if half_extent.iter().all(|h| h.is_finite() && *h > 0.0) { Camera { half_extent, ..self } } else { self }
    }

    /// Frames the finite points of all `meshes` together (3/4 view, Y up), so that
    /// several renders share one camera.
    pub fn frame_meshes(meshes: &[MeshRef]) -> Camera {
        Camera::frame_meshes_with(meshes, ViewDir::default(), UpAxis::default())
    }

    /// [`Camera::frame_meshes`] with an explicit view and up axis.
    pub fn frame_meshes_with(meshes: &[MeshRef], view: ViewDir, up_axis: UpAxis) -> Camera {
        let bounds = meshes.iter().filter_map(MeshRef::bounds).reduce(|(alo, ahi), (blo, bhi)| {
            (std::array::from_fn(|k| alo[k].min(blo[k])), std::array::from_fn(|k| ahi[k].max(bhi[k])))
        });
        let (lo, hi) = bounds.unwrap_or(([-0.5; 3], [0.5; 3]));
        Camera::frame(lo, hi, view, up_axis)
    }

    /// Projects `p` into a `width`×`height` image with no legend strip: returns
    /// `[x, y, depth]` with x right and y down in pixels from the top-left corner
    /// (pixel `(i, j)` covers `i..i+1`, `j..j+1`), or `None` if not finite.
    pub fn project(&self, p: [f64; 3], width: u32, height: u32) -> Option<[f64; 3]> {
        Projector::new(self, f64::from(width), f64::from(height))?.project(p)
    }
}

/// Right, up and forward vectors for a view direction.
fn basis(view: ViewDir, up_axis: UpAxis) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (az, el) = view.angles_deg();
    let (az, el) = (az.to_radians(), el.clamp(-MAX_ELEVATION_DEG, MAX_ELEVATION_DEG).to_radians());
    // Direction from the target towards the eye, first in Y-up coordinates.
    let eye_y = [el.cos() * az.sin(), el.sin(), el.cos() * az.cos()];
    let (eye, world_up) = match up_axis {
        UpAxis::Y => (eye_y, [0.0, 1.0, 0.0]),
        // Rotate +90° about X: (x, y, z) -> (x, -z, y).
        UpAxis::Z => ([eye_y[0], -eye_y[2], eye_y[1]], [0.0, 0.0, 1.0]),
    };
    let forward = [-eye[0], -eye[1], -eye[2]];
    let right = normalize(cross(forward, world_up)).unwrap_or([1.0, 0.0, 0.0]);
    let up = cross(right, forward);
    (right, up, forward)
}

/// A camera bound to a viewport size in pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Projector {
    camera: Camera,
    cx: f64,
    cy: f64,
    /// Pixels per world unit.
    pub(crate) scale: f64,
}

impl Projector {
    pub(crate) fn new(camera: &Camera, width: f64, height: f64) -> Option<Projector> {
        let [hx, hy] = camera.half_extent;
        let scale = (width / (2.0 * hx)).min(height / (2.0 * hy)) / FRAME_MARGIN;
        (scale.is_finite() && scale > 0.0).then_some(Projector {
            camera: *camera,
            cx: 0.5 * width,
            cy: 0.5 * height,
            scale,
        })
    }

    pub(crate) fn project(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let q = sub(p, self.camera.center);
        let out = [
            self.cx + dot(q, self.camera.right) * self.scale,
            self.cy - dot(q, self.camera.up) * self.scale,
            dot(q, self.camera.forward),
        ];
        crate::vecmath::is_finite(out).then_some(out)
    }
}
