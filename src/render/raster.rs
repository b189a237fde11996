//! Triangle rasterisation and shading. Triangles are projected by the camera, back faces
//! culled, and rasterised with edge functions into a 2×2-supersampled visibility buffer (the
//! nearest triangle per sample by 1/z, ties to the lower triangle index); each visible sample
//! is then shaded once: the perspective-correct interpolated vertex normal (the face normal
//! for flat materials) under a directional
//! light (ambient + Lambert + Blinn–Phong highlight), blended toward the sky with distance
//! (fog, the depth cue). The samples are averaged 2×2 and gamma-encoded to rgb8. Rows are
//! processed in bands on rayon threads; every pixel depends only on the triangles, so the
//! image is the same at any thread count.
//!
//! The water can wear the video (`render.water = "video"`, a [`Projection`]): the frame is
//! projected straight down onto it, each sample taking the frame's colour (bilinear, in linear
//! light) at its world x, y, so that the water keeps the clip's own look; the renderer's light
//! then only adds what the simulation changed: the colour is scaled by the facet's Lambert
//! shading over flat water's (1 on water as flat as the video's mean surface, brighter or
//! darker where the simulation tilts it: the splash and the waves a solid makes), plus the
//! highlight. Solids keep their colour.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::camera::{Camera, Shot};
use crate::artifact::{RgbImage, TriMesh};

/// Samples per pixel along each axis.
pub const SUPERSAMPLING: u32 = 2;
/// Rows of samples per band of work.
const BAND: usize = 32;
/// Light direction (toward the light): from behind the scene on the left, low enough to model the waves.
const LIGHT: [f64; 3] = [-0.55, 0.45, 0.55];
const AMBIENT: f32 = 0.2;
const SKY_TOP: [f32; 3] = [0.42, 0.6, 0.85];
const SKY_HORIZON: [f32; 3] = [0.85, 0.9, 0.95];
const FOG: [f32; 3] = [0.8, 0.86, 0.92];

/// How a surface reflects light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Weight of the Blinn–Phong highlight.
    pub specular: f32,
    pub shininess: f32,
    /// Interpolated vertex normals (smooth) or the face's own (flat, for the solids' edges).
    pub smooth: bool,
    /// Coloured by the [`Projection`] of the video instead of the mesh's colour.
    pub projected: bool,
}

pub const WATER: Material = Material { specular: 0.6, shininess: 60.0, smooth: true, projected: false };
/// Water wearing the video: its colour from the [`Projection`], a fainter highlight (the video
/// has its own).
pub const VIDEO_WATER: Material = Material { specular: 0.1, shininess: 60.0, smooth: true, projected: true };
pub const MATTE: Material = Material { specular: 0.08, shininess: 8.0, smooth: false, projected: false };

/// How much of the renderer's own shading a projected surface takes over its flat water's: the
/// video carries its waves' shading already, this shows what the simulation tilts, and the
/// meshed particles' bumps with it. From the video's viewpoint on 96×64 synthetic waves (tests/
/// suite/render_fidelity.rs, 4 frames) the render keeps 31.6 dB and SSIM 0.938 of the frames at 0,
/// 28.7 dB and 0.698 at 0.3, 20.5 dB and 0.260 at 1 (the flat blue: 10.8 dB, 0.182; measured).
const RELIEF: f32 = 0.3;

/// A video frame to project straight down onto the water, in linear light (the inverse of the
/// output's 1/2.2 gamma).
#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    width: usize,
    height: usize,
    linear: Vec<[f32; 3]>,
}

impl Projection {
    pub fn new(frame: &RgbImage) -> Self {
        let linear =
            frame.data.chunks_exact(3).map(|p| [0, 1, 2].map(|k| (f32::from(p[k]) / 255.0).powf(2.2))).collect();
        Self { width: frame.width as usize, height: frame.height as usize, linear }
    }

    /// The frame's colour at world (x, y), pixel (r, c) being at (c, H − 1 − r): bilinear,
    /// clamped at the border.
    fn at(&self, x: f32, y: f32) -> [f32; 3] {
        self.at_pixel(x, (self.height - 1) as f32 - y)
    }

    /// The frame stretched over an image: its colour at (u, v) ∈ [0, 1]² of the image's width
    /// and height.
    fn stretched(&self, u: f32, v: f32) -> [f32; 3] {
        self.at_pixel(u * self.width as f32 - 0.5, v * self.height as f32 - 0.5)
    }

    /// The frame's colour at pixel coordinates (column, row), bilinear, clamped at the border.
    fn at_pixel(&self, col: f32, row: f32) -> [f32; 3] {
        let (w, h) = (self.width, self.height);
        let col = col.clamp(0.0, (w - 1) as f32);
        let row = row.clamp(0.0, (h - 1) as f32);
        let (c0, r0) = (col.floor() as usize, row.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(w - 1), (r0 + 1).min(h - 1));
        let (fc, fr) = (col - c0 as f32, row - r0 as f32);
        let px = |r: usize, c: usize| self.linear[r * w + c];
        let (a, b, c, d) = (px(r0, c0), px(r0, c1), px(r1, c0), px(r1, c1));
        [0, 1, 2].map(|k| (a[k] * (1.0 - fc) + b[k] * fc) * (1.0 - fr) + (c[k] * (1.0 - fc) + d[k] * fc) * fr)
    }
}

/// One projected triangle.
struct Projected {
    /// Screen x, y of the vertices (samples) and 1/depth.
    sx: [f32; 3],
    sy: [f32; 3],
    inv_z: [f32; 3],
    /// World positions and vertex normals, for shading.
    world: [Vector3<f32>; 3],
    normal: [Vector3<f32>; 3],
    object: u32,
}

/// The visible triangle of a sample and its screen barycentrics.
#[derive(Clone, Copy)]
struct Hit {
    inv_z: f32,
    triangle: u32,
    b: [f32; 2],
}

/// A rendering that went wrong: a non-finite colour (a degenerate camera or mesh).
#[derive(Debug, thiserror::Error)]
#[error("rendering produced a non-finite colour at sample ({x}, {y})")]
pub struct RenderError {
    pub x: usize,
    pub y: usize,
}

/// Renders `objects` seen through `shot` (over a video of `video` size) into an image of
/// `size`; `projection` colours the projected materials, and `backdrop` (an image stretched over
/// the frame: the plate as filmed) stands where nothing is drawn, else the sky and a fog at half
/// strength twice as far as the camera's target.
pub fn render_scene(
    objects: &[(&TriMesh, Material)],
    projection: Option<&Projection>,
    backdrop: Option<&Projection>,
    shot: &Shot,
    video: (u32, u32),
    size: (u32, u32),
) -> Result<RgbImage, RenderError> {
    let camera = shot.camera(video, (size.0 * SUPERSAMPLING, size.1 * SUPERSAMPLING));
    // Over footage, no fog: the plate holds its own air.
    let fog = if backdrop.is_some() { f32::INFINITY } else { 2.0 * camera.focus_distance as f32 };
    render(objects, projection, backdrop, &camera, size.0, size.1, fog)
}

/// Renders `objects` from the video's own viewpoint (straight down, orthographic, the video's
/// size, no fog: [`Camera::video_view`]).
pub fn render_video_view(
    objects: &[(&TriMesh, Material)],
    projection: Option<&Projection>,
    video: (u32, u32),
) -> Result<RgbImage, RenderError> {
    let camera = Camera::video_view(video, SUPERSAMPLING);
    render(objects, projection, None, &camera, video.0, video.1, f32::INFINITY)
}

/// Renders `objects` (mesh, material) seen by `camera` (made for the supersampled size,
/// `width`·SUPERSAMPLING × `height`·SUPERSAMPLING) into a `width`×`height` image, over
/// `backdrop` (stretched over the image) or the sky. Fog reaches half strength at
/// `fog_distance` \[px\]. Projected materials without a `projection` take their mesh's colour.
pub fn render(
    objects: &[(&TriMesh, Material)],
    projection: Option<&Projection>,
    backdrop: Option<&Projection>,
    camera: &Camera,
    width: u32,
    height: u32,
    fog_distance: f32,
) -> Result<RgbImage, RenderError> {
    let ss = SUPERSAMPLING as usize;
    let (w, h) = (width as usize * ss, height as usize * ss);
    let triangles = project(objects, camera, w, h);
    // Bin the triangles by the bands their rows touch, in index order.
    let bands = h.div_ceil(BAND).max(1);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (i, t) in triangles.iter().enumerate() {
        let (lo, hi) = (min3(t.sy).max(0.0) as usize, (max3(t.sy).max(0.0) as usize).min(h.saturating_sub(1)));
        for bin in &mut bins[lo / BAND..=hi / BAND] {
            bin.push(i as u32);
        }
    }
    let light = Vector3::from(LIGHT).normalize().cast::<f32>();
    let mut samples = vec![[0.0f32; 3]; w * h];
    samples.par_chunks_mut(BAND * w).zip(&bins).enumerate().for_each(|(band, (rows, bin))| {
        let y0 = band * BAND;
        let n_rows = rows.len() / w;
        let mut hits: Vec<Option<Hit>> = vec![None; rows.len()];
        for &ti in bin {
            rasterise(&triangles[ti as usize], ti, y0, n_rows, w, &mut hits);
        }
        for (k, (px, hit)) in rows.iter_mut().zip(&hits).enumerate() {
            *px = match hit {
                Some(hit) => {
                    shade(&triangles[hit.triangle as usize], hit, objects, projection, camera, light, fog_distance)
                }
                None => match backdrop {
                    Some(plate) => {
                        let (x, y) = ((k % w) as f32 + 0.5, (y0 + k / w) as f32 + 0.5);
                        plate.stretched(x / w as f32, y / h as f32)
                    }
                    None => sky((y0 + k / w) as f32 / h as f32),
                },
            };
        }
    });
    if let Some(i) = samples.iter().position(|s| s.iter().any(|v| !v.is_finite())) {
        return Err(RenderError { x: i % w, y: i / w });
    }
    Ok(downsample(&samples, w, h, ss))
}

fn min3(v: [f32; 3]) -> f32 {
    v[0].min(v[1]).min(v[2])
}

fn max3(v: [f32; 3]) -> f32 {
    v[0].max(v[1]).max(v[2])
}

/// Front-facing triangles in front of the camera that touch the image.
fn project(objects: &[(&TriMesh, Material)], camera: &Camera, w: usize, h: usize) -> Vec<Projected> {
    let mut out = Vec::new();
    for (oi, (mesh, _)) in objects.iter().enumerate() {
        let normals = mesh.vertex_normals();
        let screen: Vec<Option<[f64; 3]>> =
            mesh.vertices.iter().map(|v| camera.project(&Vector3::from(v.map(f64::from)))).collect();
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let (Some(pa), Some(pb), Some(pc)) = (screen[a], screen[b], screen[c]) else { continue };
            // Counter-clockwise in the world is clockwise on screen (y points down).
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1]);
            if area >= 0.0 {
                continue;
            }
            let sx = [pa[0], pb[0], pc[0]].map(|v| v as f32);
            let sy = [pa[1], pb[1], pc[1]].map(|v| v as f32);
            if max3(sx) < 0.0 || min3(sx) >= w as f32 || max3(sy) < 0.0 || min3(sy) >= h as f32 {
                continue;
            }
            out.push(Projected {
                sx,
                sy,
                inv_z: [pa[2], pb[2], pc[2]].map(|z| (1.0 / z) as f32),
                world: [a, b, c].map(|i| Vector3::from(mesh.vertices[i])),
                normal: [a, b, c].map(|i| Vector3::from(normals[i])),
                object: oi as u32,
            });
        }
    }
    out
}

/// Writes the samples of `t` (rows y0..y0 + n_rows) that are nearer than what `hits` holds.
fn rasterise(t: &Projected, index: u32, y0: usize, n_rows: usize, w: usize, hits: &mut [Option<Hit>]) {
    let (x0, x1) = (min3(t.sx).floor().max(0.0) as usize, (max3(t.sx).ceil() as usize).min(w));
    let (r0, r1) = (min3(t.sy).floor().max(y0 as f32) as usize, (max3(t.sy).ceil() as usize).min(y0 + n_rows));
    let [ax, bx, cx] = t.sx;
    let [ay, by, cy] = t.sy;
    let area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
    if area == 0.0 || !area.is_finite() {
        return;
    }
    for y in r0..r1 {
        let py = y as f32 + 0.5;
        for x in x0..x1 {
            let px = x as f32 + 0.5;
            // Barycentrics of b and c (a's is the rest); all ≥ 0 inside.
            let wb = ((px - ax) * (cy - ay) - (cx - ax) * (py - ay)) / area;
            let wc = ((bx - ax) * (py - ay) - (px - ax) * (by - ay)) / area;
            let wa = 1.0 - wb - wc;
            if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                continue;
            }
            let inv_z = wa * t.inv_z[0] + wb * t.inv_z[1] + wc * t.inv_z[2];
            let slot = &mut hits[(y - y0) * w + x];
            if slot.is_none_or(|h| inv_z > h.inv_z) {
                *slot = Some(Hit { inv_z, triangle: index, b: [wb, wc] });
            }
        }
    }
}

fn shade(
    t: &Projected,
    hit: &Hit,
    objects: &[(&TriMesh, Material)],
    projection: Option<&Projection>,
    camera: &Camera,
    light: Vector3<f32>,
    fog_distance: f32,
) -> [f32; 3] {
    // Perspective-correct weights from the screen barycentrics.
    let screen = [1.0 - hit.b[0] - hit.b[1], hit.b[0], hit.b[1]];
    let mut b = [0.0f32; 3];
    for k in 0..3 {
        b[k] = screen[k] * t.inv_z[k] / hit.inv_z;
    }
    let p = t.world[0] * b[0] + t.world[1] * b[1] + t.world[2] * b[2];
    let (mesh, material) = objects[t.object as usize];
    let face = (t.world[1] - t.world[0]).cross(&(t.world[2] - t.world[0]));
    let smooth = t.normal[0] * b[0] + t.normal[1] * b[1] + t.normal[2] * b[2];
    let n = if material.smooth { smooth.try_normalize(1e-12) } else { None };
    let n = n.or_else(|| face.try_normalize(1e-12)).unwrap_or(Vector3::z());
    let to_eye = camera.to_eye(&p.cast::<f64>()).cast::<f32>();
    let diffuse = n.dot(&light).max(0.0);
    let half = (light + to_eye).try_normalize(1e-12).unwrap_or(n);
    let highlight = material.specular * n.dot(&half).max(0.0).powf(material.shininess);
    let lambert = AMBIENT + (1.0 - AMBIENT) * diffuse;
    let (base, shading) = match projection.filter(|_| material.projected) {
        // The video's colour, shaded by the facet over flat water.
        Some(video) => {
            let relative = lambert / (AMBIENT + (1.0 - AMBIENT) * light.z.max(0.0));
            (video.at(p.x, p.y), 1.0 + RELIEF * (relative - 1.0))
        }
        None => ([mesh.color[0], mesh.color[1], mesh.color[2]], lambert),
    };
    let distance = (p.cast::<f64>() - camera.eye).norm() as f32;
    let fog = 1.0 - (-(distance / fog_distance) * std::f32::consts::LN_2).exp();
    let mut out = [0.0f32; 3];
    for k in 0..3 {
        let lit = base[k] * shading + highlight;
        out[k] = lit + (FOG[k] - lit) * 0.4 * fog;
    }
    out
}

/// The sky at relative height `v` (0 top, 1 bottom of the image).
fn sky(v: f32) -> [f32; 3] {
    let t = v.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| SKY_TOP[k] + (SKY_HORIZON[k] - SKY_TOP[k]) * t)
}

/// Box-filters `ss`×`ss` samples into one pixel and gamma-encodes to rgb8.
fn downsample(samples: &[[f32; 3]], w: usize, h: usize, ss: usize) -> RgbImage {
    let (ow, oh) = (w / ss, h / ss);
    let mut data = vec![0u8; ow * oh * 3];
    data.par_chunks_mut(ow * 3).enumerate().for_each(|(y, row)| {
        for x in 0..ow {
            let mut sum = [0.0f32; 3];
            for dy in 0..ss {
                for dx in 0..ss {
                    let s = samples[(y * ss + dy) * w + x * ss + dx];
                    for k in 0..3 {
                        sum[k] += s[k];
                    }
                }
            }
            for k in 0..3 {
                let linear = (sum[k] / (ss * ss) as f32).clamp(0.0, 1.0);
                row[3 * x + k] = (linear.powf(1.0 / 2.2) * 255.0).round() as u8;
            }
        }
    });
    RgbImage { width: ow as u32, height: oh as u32, data }
}
