//! A pinhole camera looking from `eye` at `target` with +z up and a vertical field of view;
//! the scene's eye and target are given for a 352×288 video and scaled to the video's size
//! (x by width/352, y by height/288, z by their mean), as the paper's eye (176, −50, 50)
//! looking at (176, 144, 0) is. And the video's own viewpoint ([`Camera::video_view`]):
//! straight down, orthographic, pixel (row r, column c) of the image at world (c, H − 1 − r)
//! as the volume lays its particles. A shot is drawn through [`Shot`]: that camera, or the
//! plate's own (`crate::video::plate`).

use nalgebra::Vector3;

use crate::scene::Scene;
use crate::video::plate::{Plate, PlateError};

/// The video size the scene's camera is given for.
pub const REFERENCE_SIZE: (f64, f64) = (352.0, 288.0);

/// Where the camera stands and looks, given for a [`REFERENCE_SIZE`] video \[px\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    /// Vertical field of view \[deg\].
    pub fov_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vector3<f64>,
    /// Distance from the eye to the target \[px\].
    pub focus_distance: f64,
    right: Vector3<f64>,
    up: Vector3<f64>,
    forward: Vector3<f64>,
    /// Focal length in pixels of the image it projects to; for an orthographic camera, image
    /// pixels per world pixel.
    focal: f64,
    orthographic: bool,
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
        let (width, height) = (f64::from(width), f64::from(height));
        Self { eye, focus_distance, right, up, forward, focal, orthographic: false, width, height }
    }

    /// The video's own view of a `video`-sized frame, straight down and orthographic, into an
    /// image of `scale` × its size: image pixel (r, c) of the video's size sees world
    /// (c, H − 1 − r) at its centre.
    pub fn video_view(video: (u32, u32), scale: u32) -> Self {
        let (w, h) = (f64::from(video.0), f64::from(video.1));
        let eye = Vector3::new((w - 1.0) / 2.0, (h - 1.0) / 2.0, 1e5);
        Self {
            eye,
            focus_distance: 1e5,
            right: Vector3::x(),
            up: Vector3::y(),
            forward: -Vector3::z(),
            focal: f64::from(scale),
            orthographic: true,
            width: w * f64::from(scale),
            height: h * f64::from(scale),
        }
    }

    /// The camera of `view` for a video of `video` size, rendering at `image` size.
    pub fn for_video(view: &View, video: (u32, u32), image: (u32, u32)) -> Self {
        let (sx, sy) = (f64::from(video.0) / REFERENCE_SIZE.0, f64::from(video.1) / REFERENCE_SIZE.1);
        let scale = |p: [f64; 3]| [p[0] * sx, p[1] * sy, p[2] * (sx + sy) / 2.0];
        Self::new(scale(view.eye), scale(view.target), view.fov_deg, image.0, image.1)
    }

    /// The camera's axes in the world: right, up (in the image) and the viewing direction.
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        [self.right, self.up, self.forward]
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
        let scale = if self.orthographic { self.focal } else { self.focal / z };
        Some([self.width / 2.0 + scale * x, self.height / 2.0 - scale * y, z])
    }

    /// Unit vector from `p` to the eye (against the view direction, orthographic).
    pub fn to_eye(&self, p: &Vector3<f64>) -> Vector3<f64> {
        if self.orthographic { -self.forward } else { (self.eye - p).normalize() }
    }
}

/// The camera a shot is drawn and exported through: `[render]`'s view, scaled to the video, or
/// the plate's own camera when `[video.camera]` declares one (at the plate's size, so that the
/// render lies over the footage).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shot {
    View(View),
    Plate(Plate),
}

impl Shot {
    /// The shot camera of `scene`; a plate camera needs the plate's size, which `vsph record`
    /// records in the scene.
    pub fn of(scene: &Scene) -> Result<Self, PlateError> {
        let r = &scene.render;
        match &scene.video.camera {
            None => Ok(Self::View(View { eye: r.eye, target: r.target, fov_deg: r.fov_deg })),
            Some(camera) => {
                let [w, h] = camera.plate_size.ok_or(PlateError::Unrecorded)?;
                Ok(Self::Plate(Plate::new(camera, (w, h))?))
            }
        }
    }

    /// The image size at `scale` × the plate's, or the video's (frames of `video` size).
    pub fn image_size(&self, scale: f64, video: (u32, u32)) -> (u32, u32) {
        let base = match self {
            Self::View(_) => video,
            Self::Plate(p) => p.size,
        };
        let size = |v: u32| ((f64::from(v) * scale).round() as u32).max(1);
        (size(base.0), size(base.1))
    }

    /// The camera for an image of `image` size, over video frames of `video` size.
    pub fn camera(&self, video: (u32, u32), image: (u32, u32)) -> Camera {
        match self {
            Self::View(view) => Camera::for_video(view, video, image),
            Self::Plate(plate) => plate.camera(image),
        }
    }

    /// The vertical field of view \[deg\].
    pub fn fov_deg(&self) -> f64 {
        match self {
            Self::View(view) => view.fov_deg,
            Self::Plate(plate) => plate.fov_deg,
        }
    }
}

/// Nearest depth drawn \[px\].
const NEAR: f64 = 1e-3;
