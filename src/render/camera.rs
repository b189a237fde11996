//! A pinhole camera looking from `eye` at `target` with +z up and a vertical field of view;
//! the scene's eye and target are given for a 352×288 video and scaled to the video's size
//! (x by width/352, y by height/288, z by their mean), as the paper's eye (176, −50, 50)
//! looking at (176, 144, 0) is.

use nalgebra::Vector3;

/// The video size the scene's camera is given for.
pub const REFERENCE_SIZE: (f64, f64) = (352.0, 288.0);

/// Where the camera stands and looks, given for a [`REFERENCE_SIZE`] video [px].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    /// Vertical field of view [deg].
    pub fov_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vector3<f64>,
    /// Distance from the eye to the target [px].
    pub focus_distance: f64,
    right: Vector3<f64>,
    up: Vector3<f64>,
    forward: Vector3<f64>,
    /// Focal length in pixels of the image it projects to.
    focal: f64,
    width: f64,
    height: f64,
}

impl Camera {
    /// A camera for an image of `width`×`height` pixels.
    pub fn new(eye: [f64; 3], target: [f64; 3], fov_deg: f64, width: u32, height: u32) -> Self {
        let eye = Vector3::from(eye);
        let focus_distance = (Vector3::from(target) - eye).norm();
        let forward = (Vector3::from(target) - eye).normalize();
        // Looking straight down, "up" in the image is +y.
        let world_up = if forward.cross(&Vector3::z()).norm() < 1e-9 { Vector3::y() } else { Vector3::z() };
        let right = forward.cross(&world_up).normalize();
        let up = right.cross(&forward);
        let focal = f64::from(height) / 2.0 / (fov_deg.to_radians() / 2.0).tan();
        Self { eye, focus_distance, right, up, forward, focal, width: f64::from(width), height: f64::from(height) }
    }

    /// The camera of `view` for a video of `video` size, rendering at `image` size.
    pub fn for_video(view: &View, video: (u32, u32), image: (u32, u32)) -> Self {
        let (sx, sy) = (f64::from(video.0) / REFERENCE_SIZE.0, f64::from(video.1) / REFERENCE_SIZE.1);
        let scale = |p: [f64; 3]| [p[0] * sx, p[1] * sy, p[2] * (sx + sy) / 2.0];
        Self::new(scale(view.eye), scale(view.target), view.fov_deg, image.0, image.1)
    }

    /// Pixel coordinates (x right, y down) and depth along the view direction of `p`; `None`
    /// behind the near plane.
    pub fn project(&self, p: &Vector3<f64>) -> Option<[f64; 3]> {
        let d = p - self.eye;
        let z = d.dot(&self.forward);
        if z < NEAR {
            return None;
        }
        let (x, y) = (d.dot(&self.right), d.dot(&self.up));
        Some([self.width / 2.0 + self.focal * x / z, self.height / 2.0 - self.focal * y / z, z])
    }

    /// Unit vector from `p` to the eye.
    pub fn to_eye(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (self.eye - p).normalize()
    }
}

/// Nearest depth drawn [px].
const NEAR: f64 = 1e-3;
