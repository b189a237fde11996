//! The video's look kept (`render.water = "video"`): a clip of water without solids, rendered
//! from the video's own viewpoint (straight down, orthographic, the video's size), against its
//! input frames, wearing the video and in the flat water blue. Run with `--nocapture` for the
//! figures.

use vsph::artifact::{Artifact, RgbImage, TriMesh};
use vsph::log::reader::LogReader;
use vsph::log::topics::{MESH_FLUID, VIDEO_FRAME, kind_of};
use vsph::pipeline::{self, Input, Output};
use vsph::render::fidelity::{psnr, ssim};
use vsph::render::raster::{Projection, VIDEO_WATER, WATER, render_video_view};
use vsph::scene::Scene;
use vsph::synth::{Preset, SynthSpec, scene_light};

fn by_frame<T>(log: &LogReader, topic: &str, pick: impl Fn(Artifact) -> T) -> Vec<(u32, T)> {
    log.read(topic, &kind_of(topic).unwrap()).unwrap().into_iter().map(|(k, a)| (k, pick(a))).collect()
}

#[test]
fn water_wearing_the_video_reproduces_its_frames_from_the_video_viewpoint() {
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height, spec.frames) = (96, 64, 4);
    let mut scene = Scene::default();
    scene.sfs.light = scene_light(&spec);
    let dir = crate::common::scratch("render-look");
    let out = Output { path: dir.join("run.mcap"), ..Default::default() };
    pipeline::record(&Input::Synth(spec), &scene, Some(vsph::log::topics::StageId::Mesh), &out).unwrap();
    let log = LogReader::open(&out.path).unwrap();
    let frames = by_frame(&log, VIDEO_FRAME, |a| match a {
        Artifact::Image(i) => i,
        _ => panic!("an image"),
    });
    let meshes: Vec<(u32, TriMesh)> = by_frame(&log, MESH_FLUID, |a| match a {
        Artifact::Mesh(m) => m,
        _ => panic!("a mesh"),
    });
    let (mut video, mut flat) = (Vec::new(), Vec::new());
    for (k, mesh) in &meshes {
        let frame: &RgbImage = &frames.iter().find(|(j, _)| j == k).unwrap().1;
        let size = (frame.width, frame.height);
        let worn = render_video_view(&[(mesh, VIDEO_WATER)], Some(&Projection::new(frame)), size).unwrap();
        let blue = render_video_view(&[(mesh, WATER)], None, size).unwrap();
        let score = |im: &RgbImage| (psnr(im, frame).unwrap(), ssim(im, frame).unwrap());
        let (v, f) = (score(&worn), score(&blue));
        eprintln!("frame {k}: video {:.2} dB SSIM {:.3}; flat {:.2} dB SSIM {:.3}", v.0, v.1, f.0, f.1);
        video.push(v);
        flat.push(f);
    }
    assert_eq!(meshes.len(), 4);
    let mean =
        |v: &[(f64, f64)], k: usize| v.iter().map(|s| if k == 0 { s.0 } else { s.1 }).sum::<f64>() / v.len() as f64;
    let (vp, vs, fp, fs) = (mean(&video, 0), mean(&video, 1), mean(&flat, 0), mean(&flat, 1));
    eprintln!("mean: video {vp:.2} dB SSIM {vs:.3}; flat {fp:.2} dB SSIM {fs:.3}");
    // Measured: 28.66 dB and SSIM 0.698 wearing the video, 10.79 dB and 0.182 in flat blue.
    assert!(vp > 26.0 && vs > 0.6, "the video's look: {vp} dB, SSIM {vs}");
    assert!(vp > fp + 12.0 && vs > fs + 0.35, "against the flat blue's {fp} dB, SSIM {fs}");
}
