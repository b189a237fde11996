//! The reconstruction of an oblique plate (src/video/plate.rs): eq. 1's waves filmed through a
//! pinhole camera pitched below the horizon (each plate pixel shades the surface at the plane
//! point it sees, the sky above the horizon), rectified through the declared camera and
//! reconstructed by the default SFS, against the same waves filmed straight down and against
//! the plate read as if it were straight down (the reconstruction without `[video.camera]`).
//! Eq. 1 is Lambertian, so the plate's shading does not depend on the view: what the camera
//! changes is only where each pixel looks, which is what the rectification undoes.

use crate::common;

use vsph::recon::remap::pearson;
use vsph::recon::sfs::height_field;
use vsph::scene::{PlateCamera, Scene, SfsMethod};
use vsph::shading::reflectance;
use vsph::video::plate::Plate;

const PLATE: (u32, u32) = (176, 144);
const FRAMES: [u32; 3] = [0, 12, 24];

/// Per frame: the rectified frame's RMS difference from the straight-down one (luma, 0–1), and
/// the heights' correlation with the truth straight down, rectified and from the plate as is.
fn measure(tilt_deg: f64) -> Vec<(f64, [f64; 3])> {
    let camera = PlateCamera { tilt_deg: Some(tilt_deg), horizon_row: None, fov_deg: 45.0, plate_size: None };
    let plate = Plate::new(&camera, PLATE).unwrap();
    // The waves over the rectified rectangle: its pixel (c, r) is the clip's pixel (c, r).
    let mut spec = vsph::synth::SynthSpec::preset(vsph::synth::Preset::Waves);
    (spec.width, spec.height) = plate.rectified;
    let (w, h) = (f64::from(plate.rectified.0), f64::from(plate.rectified.1));
    let clip_point = |g: [f64; 2]| (g[0] + w / 2.0 - 0.5, plate.centre_distance() + h / 2.0 - 0.5 - g[1]);
    let mut scene = Scene::default();
    scene.sfs.light = vsph::synth::scene_light(&spec);
    scene.sfs.method = SfsMethod::Global;
    let params = vsph::stages::recon::sfs_params(&scene.sfs).expect("a given light");
    let solve = |luma: &[f32], size: (u32, u32)| -> Vec<f64> {
        let (z, _) = height_field(luma, None, size.0 as usize, size.1 as usize, &params);
        z.iter().map(|&v| f64::from(v)).collect()
    };
    FRAMES
        .iter()
        .map(|&k| {
            let t = f64::from(k) / spec.fps;
            let down = spec.render(k);
            let truth: Vec<f64> = down.height.planes[0].iter().map(|&v| f64::from(v)).collect();
            // The plate: each pixel shades the surface at the plane point it sees.
            let mut grey = Vec::with_capacity((PLATE.0 * PLATE.1) as usize);
            let mut plate_truth = Vec::new();
            for y in 0..PLATE.1 {
                for x in 0..PLATE.0 {
                    let e = match plate.ground(f64::from(x) + 0.5, f64::from(y) + 0.5) {
                        Some(g) => {
                            let (cx, cy) = clip_point(g);
                            let s = spec.waves.sample(cx, cy, t);
                            plate_truth.push(Some(s.height));
                            reflectance(s.p, s.q, spec.light)
                        }
                        None => {
                            plate_truth.push(None);
                            1.0
                        }
                    };
                    grey.push((e * 255.0).round().clamp(0.0, 255.0) as u8);
                }
            }
            let filmed = vsph::artifact::RgbImage::from_grey(PLATE.0, PLATE.1, &grey);
            let rectified = plate.rectify(&filmed);
            assert_eq!((rectified.width, rectified.height), plate.rectified);
            let difference = common::rms(rectified.luma().iter().zip(down.image.luma()).map(|(a, b)| f64::from(a - b)));
            let r_down = pearson(&solve(&down.image.luma(), plate.rectified), &truth);
            let r_rect = pearson(&solve(&rectified.luma(), plate.rectified), &truth);
            // The plate read as straight down, against the truth each of its water pixels sees.
            let as_is = solve(&filmed.luma(), PLATE);
            let (z, truth): (Vec<f64>, Vec<f64>) =
                as_is.iter().zip(&plate_truth).filter_map(|(&z, t)| t.map(|t| (z, t))).unzip();
            (difference, [r_down, r_rect, pearson(&z, &truth)])
        })
        .collect()
}

/// Rectified, an oblique plate is the straight-down clip within a third of a grey level and
/// reconstructs as it does, above the plate read as it is. Measured 2026-12-21 (frames 0, 12,
/// 24; the rectangles 110×157 at 35° below the horizon and 142×134 at 60°): the frames differ
/// by 0.00117–0.00139 RMS (0.30–0.35 grey levels; the plane put half a pixel off reads
/// 0.00170–0.00208); r = 0.953–0.966 straight down and rectified alike (to three decimals) at
/// 35°, the plate as is 0.848–0.887; at 60°, 0.981–0.991 against 0.959–0.979.
#[test]
fn a_rectified_oblique_plate_reconstructs_as_the_straight_down_clip_does() {
    for tilt in [35.0, 60.0] {
        for (k, (difference, [down, rectified, as_is])) in FRAMES.iter().zip(measure(tilt)) {
            eprintln!(
                "tilt {tilt}°, frame {k}: frames differ by {difference:.5}; r straight down {down:.3}, rectified {rectified:.3}, as is {as_is:.3}"
            );
            assert!(difference < 0.0016, "tilt {tilt}°, frame {k}: the rectified frame is {difference:.5} off");
            assert!(down > 0.9, "frame {k}: the straight-down clip itself reconstructs at r = {down:.3}");
            assert!(
                rectified > down - 0.005,
                "tilt {tilt}°, frame {k}: rectified r = {rectified:.3} against {down:.3}"
            );
            assert!(rectified > as_is + 0.005, "tilt {tilt}°, frame {k}: rectified {rectified:.3}, as is {as_is:.3}");
        }
    }
}
