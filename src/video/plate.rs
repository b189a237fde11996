//! The plate's camera: a clip filmed obliquely (a horizon in frame, paper §4's "video of
//! water" as filmed) is a pinhole view of the water plane, which the reconstruction (§4.1–4.4)
//! reads as a straight-down view, a pixel a column. `[video.camera]` declares the plate's
//! camera (its tilt below the horizon, or the horizon's row, and its vertical field of view);
//! each frame is then rectified onto the water plane before the SFS, and the render and the
//! exports look through the same camera, so the simulated water and solids lie over the
//! footage where the filmed water was.
//!
//! Geometry: pixel (x right, y down; centres at i + ½) of a W×H plate sees along
//! f·d + (x − W/2)·r − (y − H/2)·u, with f = (H/2)/tan(fov/2), the view d pitched φ below the
//! horizon, r its right and u its up. The camera stands h = f·sin φ over the water, so that the
//! point it aims at lies f away and one plate pixel across there is one unit on the plane: the
//! rectified image keeps the plate's sampling at its centre, and `video.metres_per_pixel` is
//! that of the plate's middle. The rectified image is the largest rectangle centred on that
//! point whose every pixel lies inside the plate: as deep as the nearer of the plate's bottom
//! and top edges allows (the top edge at or above the horizon allows any depth), as wide as the
//! plate at its near edge. Its rectified pixel (column c, row r) is the plane's point
//! X = c + ½ − W'/2, Y = Y₀ + H'/2 − (r + ½) (Y₀ = f·cos φ ahead of the camera's foot), sampled
//! from the plate bilinearly. Looking straight down (φ = 90°) the rectification is the identity.

use super::{FrameSource, Result, SourceFrame, VideoError};
use crate::artifact::RgbImage;
use crate::log::topics::VIDEO_PLATE;
use crate::render::camera::Camera;
use crate::scene::PlateCamera;

/// A declared plate camera over a plate of known size: its rectification and its camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plate {
    /// The plate's size (width, height) \[px\].
    pub size: (u32, u32),
    /// Focal length \[plate px\].
    pub focal: f64,
    /// The view's angle below the horizon \[rad\].
    pub pitch: f64,
    /// The vertical field of view \[deg\].
    pub fov_deg: f64,
    /// The rectified image's size (width, height) \[px\].
    pub rectified: (u32, u32),
}

/// A plate camera that cannot look at the water as declared.
#[derive(Debug, thiserror::Error)]
pub enum PlateError {
    #[error(
        "video.camera.horizon_row = {row} is not above the middle of the {height} px high frame: the camera would look up or level, not at the water"
    )]
    HorizonLow { row: f64, height: u32 },
    #[error(
        "video.camera sees less than a pixel of the water plane in a {0}×{1} frame (its tilt and field of view leave no rectangle of it in frame)"
    )]
    NoWater(u32, u32),
    #[error("video.camera has no plate_size: `vsph record` records it from the clip's frames")]
    Unrecorded,
    #[error("video.camera.plate_size = {declared:?} but the clip's frames are {width}×{height}")]
    Size { declared: [u32; 2], width: u32, height: u32 },
}

impl Plate {
    /// The plate camera `camera` declares over frames of `size`.
    pub fn new(camera: &PlateCamera, size: (u32, u32)) -> Result<Self, PlateError> {
        if let Some(declared) = camera.plate_size
            && (declared[0], declared[1]) != size
        {
            return Err(PlateError::Size { declared, width: size.0, height: size.1 });
        }
        let (w, h) = (f64::from(size.0), f64::from(size.1));
        let focal = h / 2.0 / (camera.fov_deg.to_radians() / 2.0).tan();
        let pitch = match (camera.tilt_deg, camera.horizon_row) {
            (Some(tilt), _) => tilt.to_radians(),
            (None, Some(row)) => {
                if row >= h / 2.0 {
                    return Err(PlateError::HorizonLow { row, height: size.1 });
                }
                ((h / 2.0 - row) / focal).atan()
            }
            (None, None) => std::f64::consts::FRAC_PI_2,
        };
        let mut plate = Self { size, focal, pitch, fov_deg: camera.fov_deg, rectified: (0, 0) };
        let centre = plate.centre_distance();
        // The plane's distances under the plate's bottom and top edges' middles.
        let near = plate.ground(w / 2.0, h).map_or(f64::NEG_INFINITY, |g| g[1]);
        let far = plate.ground(w / 2.0, 0.0).map_or(f64::INFINITY, |g| g[1]);
        let half_depth = (centre - near).min(far - centre);
        let near_row = plate.pixel([0.0, centre - half_depth]).map_or(h, |p| p[1]);
        let half_width = plate.ground(w, near_row).map_or(0.0, |g| g[0]);
        let fit = |half: f64| (2.0 * half + 1e-9).floor().max(0.0) as u32;
        plate.rectified = (fit(half_width), fit(half_depth));
        if plate.rectified.0 == 0 || plate.rectified.1 == 0 {
            return Err(PlateError::NoWater(size.0, size.1));
        }
        Ok(plate)
    }

    /// The camera's height over the water \[plane units\].
    pub fn eye_height(&self) -> f64 {
        self.focal * self.pitch.sin()
    }

    /// How far ahead of the camera's foot the plate's centre sees the plane.
    pub fn centre_distance(&self) -> f64 {
        self.focal * self.pitch.cos()
    }

    /// The plane's point (X right, Y ahead of the camera's foot) that plate point (x, y) sees;
    /// `None` at or above the horizon.
    pub fn ground(&self, x: f64, y: f64) -> Option<[f64; 2]> {
        let (s, c) = self.pitch.sin_cos();
        let (dx, dy) = (x - f64::from(self.size.0) / 2.0, y - f64::from(self.size.1) / 2.0);
        // Ray f·d + dx·r − dy·u with d = (0, cos φ, −sin φ), r = (1, 0, 0), u = (0, sin φ, cos φ).
        let down = self.focal * s + dy * c;
        (down > 1e-12).then(|| {
            let t = self.eye_height() / down;
            [t * dx, t * (self.focal * c - dy * s)]
        })
    }

    /// The plate point (x, y) that sees the plane's point `g`; `None` behind the camera.
    pub fn pixel(&self, g: [f64; 2]) -> Option<[f64; 2]> {
        let (s, c) = self.pitch.sin_cos();
        let v = [g[0], g[1], -self.eye_height()];
        let depth = v[1] * c - v[2] * s;
        (depth > 1e-12).then(|| {
            let up = v[1] * s + v[2] * c;
            [
                f64::from(self.size.0) / 2.0 + self.focal * v[0] / depth,
                f64::from(self.size.1) / 2.0 - self.focal * up / depth,
            ]
        })
    }

    /// The plane's point under the centre of rectified pixel (column `c`, row `r`).
    pub fn rectified_ground(&self, c: f64, r: f64) -> [f64; 2] {
        let (w, h) = (f64::from(self.rectified.0), f64::from(self.rectified.1));
        [c + 0.5 - w / 2.0, self.centre_distance() + h / 2.0 - (r + 0.5)]
    }

    /// `frame` (of the plate's size) rectified onto the water plane.
    pub fn rectify(&self, frame: &RgbImage) -> RgbImage {
        let (w, h) = self.rectified;
        let mut data = Vec::with_capacity(w as usize * h as usize * 3);
        for r in 0..h {
            for c in 0..w {
                let g = self.rectified_ground(f64::from(c), f64::from(r));
                let p = self.pixel(g).expect("the rectified rectangle lies in front of the camera");
                data.extend(bilinear(frame, p[0] - 0.5, p[1] - 0.5));
            }
        }
        RgbImage { width: w, height: h, data }
    }

    /// The plate's camera in the volume's world (rectified pixel (c, r) at (c, H' − 1 − r), the
    /// water at z = 0), for an image of `image` size (the plate's, scaled).
    pub fn camera(&self, image: (u32, u32)) -> Camera {
        let (w, h) = (f64::from(self.rectified.0), f64::from(self.rectified.1));
        // Plane (X, Y) is world (X + W'/2 − ½, Y − Y₀ + H'/2 − ½).
        let (x0, y0) = (w / 2.0 - 0.5, h / 2.0 - 0.5 - self.centre_distance());
        let eye = [x0, y0, self.eye_height()];
        let target = [x0, y0 + self.centre_distance(), 0.0];
        Camera::new(eye, target, self.fov_deg, image.0, image.1)
    }
}

/// A source's frames rectified through a plate camera, each with the plate as filmed beside it
/// ([`VIDEO_PLATE`]). The synthetic clips' truth channels are of a straight-down view and are
/// refused under an oblique one.
pub struct Rectified {
    inner: Box<dyn FrameSource>,
    plate: Option<Plate>,
    /// The first frame, read to learn the plate's size and not yet handed on.
    first: Option<SourceFrame>,
}

impl Rectified {
    /// `inner` seen through `camera`, its first frame read to learn the plate's size.
    pub fn open(mut inner: Box<dyn FrameSource>, camera: &PlateCamera) -> Result<Self> {
        let first = inner.next_frame()?;
        let plate = first
            .as_ref()
            .map(|f| Plate::new(camera, (f.image.width, f.image.height)))
            .transpose()
            .map_err(|e| VideoError::Format { input: inner.describe(), problem: e.to_string() })?;
        if first.as_ref().is_some_and(|f| !f.beside.is_empty()) {
            return Err(VideoError::Format {
                input: inner.describe(),
                problem: "a synthetic clip looks straight down: it takes no video.camera".into(),
            });
        }
        Ok(Self { inner, plate, first })
    }

    /// The plate (none for an empty clip).
    pub fn plate(&self) -> Option<&Plate> {
        self.plate.as_ref()
    }
}

impl FrameSource for Rectified {
    fn describe(&self) -> String {
        self.inner.describe()
    }

    fn fps(&self) -> Option<f64> {
        self.inner.fps()
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let frame = match self.first.take() {
            Some(f) => Some(f),
            None => self.inner.next_frame()?,
        };
        let (Some(mut frame), Some(plate)) = (frame, &self.plate) else { return Ok(None) };
        if (frame.image.width, frame.image.height) != plate.size {
            return Err(VideoError::Format {
                input: self.inner.describe(),
                problem: format!(
                    "a frame is {}x{} but the first frame is {}x{}",
                    frame.image.width, frame.image.height, plate.size.0, plate.size.1
                ),
            });
        }
        let rectified = plate.rectify(&frame.image);
        let filmed = std::mem::replace(&mut frame.image, rectified);
        frame.beside.push((VIDEO_PLATE, crate::artifact::Artifact::Image(filmed)));
        Ok(Some(frame))
    }

    fn skip_frame(&mut self) -> Result<bool> {
        match self.first.take() {
            Some(_) => Ok(true),
            None => self.inner.skip_frame(),
        }
    }
}

/// `image` at pixel-index coordinates (x, y), bilinearly, clamped at its edges.
fn bilinear(image: &RgbImage, x: f64, y: f64) -> [u8; 3] {
    let (w, h) = (image.width as usize, image.height as usize);
    let clamp = |v: f64, n: usize| v.clamp(0.0, (n - 1) as f64);
    let (x, y) = (clamp(x, w), clamp(y, h));
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |xi: usize, yi: usize, k: usize| f64::from(image.data[(yi * w + xi) * 3 + k]);
    [0, 1, 2].map(|k| {
        let top = at(x0, y0, k) * (1.0 - fx) + at(x1, y0, k) * fx;
        let bottom = at(x0, y1, k) * (1.0 - fx) + at(x1, y1, k) * fx;
        (top * (1.0 - fy) + bottom * fy).round() as u8
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(tilt_deg: Option<f64>, horizon_row: Option<f64>, fov_deg: f64) -> PlateCamera {
        PlateCamera { tilt_deg, horizon_row, fov_deg, plate_size: None }
    }

    /// A smooth pattern on the plane, grey levels 20–235.
    fn pattern(g: [f64; 2]) -> u8 {
        (127.5 + 107.5 * (g[0] / 9.0).sin() * (g[1] / 13.0).cos()).round() as u8
    }

    /// The plate a camera films of [`pattern`]: each pixel's ground point's grey, sky above.
    fn film(plate: &Plate) -> RgbImage {
        let (w, h) = plate.size;
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let g = plate.ground(f64::from(x) + 0.5, f64::from(y) + 0.5).map_or(255, pattern);
                data.extend([g, g, g / 2]);
            }
        }
        RgbImage { width: w, height: h, data }
    }

    #[test]
    fn straight_down_the_rectification_is_the_identity() {
        let plate = Plate::new(&camera(Some(90.0), None, 40.0), (37, 23)).unwrap();
        assert_eq!(plate.rectified, (37, 23));
        let data: Vec<u8> = (0..37 * 23 * 3).map(|i| (i * 7 % 251) as u8).collect();
        let frame = RgbImage { width: 37, height: 23, data };
        assert_eq!(plate.rectify(&frame), frame);
    }

    #[test]
    fn an_oblique_plate_rectifies_to_the_plane_it_filmed() {
        for (tilt, fov) in [(30.0, 45.0), (55.0, 60.0), (15.0, 30.0)] {
            let plate = Plate::new(&camera(Some(tilt), None, fov), (160, 120)).unwrap();
            let rect = plate.rectify(&film(&plate));
            let (w, h) = plate.rectified;
            let mut err = 0.0;
            for r in 0..h {
                for c in 0..w {
                    let truth = pattern(plate.rectified_ground(f64::from(c), f64::from(r)));
                    let got = rect.data[((r * w + c) * 3) as usize];
                    err += (f64::from(got) - f64::from(truth)).abs();
                }
            }
            let mean = err / f64::from(w * h);
            // Bilinear sampling of a plate that holds the pattern at 1–3 samples a wavelength's
            // radian: a few grey levels; the sky (255) anywhere would cost far more.
            assert!(mean < 4.0, "tilt {tilt}°: {w}×{h} rectified, mean error {mean:.2} grey levels");
        }
    }

    #[test]
    fn the_horizon_row_gives_the_tilt_and_the_rectangle_stays_on_the_water() {
        let by_tilt = Plate::new(&camera(Some(20.0), None, 50.0), (200, 100)).unwrap();
        let row = 50.0 - by_tilt.focal * 20f64.to_radians().tan();
        let by_row = Plate::new(&camera(None, Some(row), 50.0), (200, 100)).unwrap();
        assert!((by_row.pitch - by_tilt.pitch).abs() < 1e-12);
        // Every rectified corner lies inside the plate, under the horizon.
        let (w, h) = by_row.rectified;
        for (c, r) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
            let p = by_row.pixel(by_row.rectified_ground(f64::from(c), f64::from(r))).unwrap();
            assert!((0.0..=200.0).contains(&p[0]) && (row..=100.0).contains(&p[1]), "corner ({c}, {r}) at {p:?}");
        }
        assert!(matches!(Plate::new(&camera(None, Some(60.0), 50.0), (200, 100)), Err(PlateError::HorizonLow { .. })));
        let sized = PlateCamera { plate_size: Some([100, 100]), ..camera(Some(45.0), None, 50.0) };
        assert!(matches!(Plate::new(&sized, (200, 100)), Err(PlateError::Size { .. })));
    }

    #[test]
    fn the_render_camera_sees_the_plane_where_the_plate_did() {
        let plate = Plate::new(&camera(Some(35.0), None, 45.0), (176, 144)).unwrap();
        let scale = 2.0;
        let cam = plate.camera((352, 288));
        let (_, h) = plate.rectified;
        for (c, r) in [(0.0, 0.0), (40.0, 17.0), (f64::from(plate.rectified.0) - 1.0, f64::from(h) - 1.0)] {
            let g = plate.rectified_ground(c, r);
            let seen = plate.pixel(g).unwrap();
            let world = nalgebra::Vector3::new(c, f64::from(h) - 1.0 - r, 0.0);
            let p = cam.project(&world).unwrap();
            assert!(
                (p[0] - scale * seen[0]).abs() < 1e-6 && (p[1] - scale * seen[1]).abs() < 1e-6,
                "rectified ({c}, {r}): the render sees it at {p:?}, the plate at {seen:?}"
            );
        }
    }
}
