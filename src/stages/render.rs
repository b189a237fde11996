//! The `render` pipeline stage: once a frame's fluid mesh and the mesh of every solid present
//! then (a solid with `enter_time` is absent before its frame, as the sph stage has it) have arrived,
//! the frame is rendered at `render.scale` × the video size from the scene's camera (scaled to
//! the video), or × the plate's size through the plate's camera when `[video.camera]` declares
//! one (see `camera::Shot`), water shiny and solids matte, and logged as `/render/frame`. With
//! `render.water = "video"` (the default) the water wears that frame's `/video/frame`
//! projected straight down ([`Projection`]); through a plate's camera the frame is drawn over
//! the plate as filmed (`/video/plate`), which stands wherever no water or solid is drawn.

use std::collections::BTreeMap;

use super::interface::{Outbox, Result, Stage, StageError};
use crate::artifact::{Artifact, TriMesh};
use crate::log::reader::RunInfo;
use crate::log::topics::{MESH_FLUID, RENDER_FRAME, RUN_INFO, VIDEO_FRAME, VIDEO_PLATE};
use crate::render::camera::Shot;
use crate::render::raster::{MATTE, Projection, VIDEO_WATER, WATER, render_scene};
use crate::scene::{RenderWater, Scene};

pub struct RenderStage {
    shot: Shot,
    /// Output size over the video's (`render.scale`).
    scale: f64,
    /// When each solid enters \[s\], and the frame rate that turns frames into time.
    enter_times: Vec<f64>,
    fps: f64,
    video: Option<(u32, u32)>,
    /// Whether the water wears the video.
    projected: bool,
    /// Per frame: the video frame (when projected) and the meshes that have arrived.
    pending: BTreeMap<u32, Pending>,
}

/// What has arrived of one frame.
#[derive(Default)]
struct Pending {
    frame: Option<Projection>,
    /// The plate as filmed, under a plate camera: the backdrop.
    plate: Option<Projection>,
    fluid: Option<TriMesh>,
    solids: Vec<TriMesh>,
}

impl RenderStage {
    pub fn new(scene: &Scene) -> Result<Self> {
        let r = &scene.render;
        Ok(Self {
            shot: Shot::of(scene)?,
            scale: r.scale,
            enter_times: scene.solids.iter().map(|s| s.enter_time).collect(),
            fps: scene.video.fps,
            video: None,
            projected: r.water == RenderWater::Video,
            pending: BTreeMap::new(),
        })
    }

    /// Output image size for a video of `video` size.
    pub fn image_size(&self, video: (u32, u32)) -> (u32, u32) {
        self.shot.image_size(self.scale, video)
    }

    /// The solids present at `frame`: those whose time has come by the frame's (the sph stage's
    /// rule).
    fn solids_at(&self, frame: u32) -> usize {
        let time = f64::from(frame) / self.fps;
        self.enter_times.iter().filter(|&&t| crate::sim::entry::present(t, time)).count()
    }

    /// Whether the frames are drawn over the plate as filmed (through the plate's camera).
    fn over_plate(&self) -> bool {
        matches!(self.shot, Shot::Plate(_))
    }

    /// The camera the frames are drawn through.
    pub fn shot(&self) -> &Shot {
        &self.shot
    }

    fn draw(&self, frame: u32, p: &Pending) -> Result<crate::artifact::RgbImage> {
        let Some(video) = self.video else {
            return Err(StageError::input(RUN_INFO, frame, "did not come before the first mesh"));
        };
        let fluid = p.fluid.as_ref().expect("drawn once the fluid mesh is in");
        let mut objects = vec![(fluid, if self.projected { VIDEO_WATER } else { WATER })];
        objects.extend(p.solids.iter().map(|s| (s, MATTE)));
        Ok(render_scene(&objects, p.frame.as_ref(), p.plate.as_ref(), &self.shot, video, self.image_size(video))?)
    }
}

impl Stage for RenderStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        if topic == RUN_INFO {
            let Artifact::Json(j) = artifact else { return Err(StageError::wrong_kind(topic, "JSON")) };
            let info: RunInfo = serde_json::from_value(j.clone())
                .map_err(|e| StageError::input(topic, frame, format!("is not a run record: {e}")))?;
            self.video = Some((info.width, info.height));
            return Ok(());
        }
        if topic == VIDEO_FRAME || topic == VIDEO_PLATE {
            let Artifact::Image(image) = artifact else { return Err(StageError::wrong_kind(topic, "an image")) };
            let wanted = if topic == VIDEO_FRAME { self.projected } else { self.over_plate() };
            if !wanted {
                return Ok(());
            }
            let entry = self.pending.entry(frame).or_default();
            let slot = if topic == VIDEO_FRAME { &mut entry.frame } else { &mut entry.plate };
            *slot = Some(Projection::new(image));
        } else {
            let Artifact::Mesh(m) = artifact else { return Err(StageError::wrong_kind(topic, "a mesh")) };
            let entry = self.pending.entry(frame).or_default();
            if topic == MESH_FLUID {
                entry.fluid = Some(m.clone());
            } else {
                entry.solids.push(m.clone());
            }
            // Frames before this mesh's that never got theirs (the simulation's skipped first
            // frame, with correction) are not waited for.
            self.pending.retain(|&k, p| k >= frame || p.fluid.is_some());
        }
        // Drawn once all of it is in, whichever piece came last.
        let entry = &self.pending[&frame];
        let complete = entry.fluid.is_some() && entry.solids.len() == self.solids_at(frame);
        if complete && (entry.frame.is_some() || !self.projected) && (entry.plate.is_some() || !self.over_plate()) {
            let mut p = self.pending.remove(&frame).expect("present");
            p.solids.sort_by(|a, b| a.name.cmp(&b.name));
            let image = self.draw(frame, &p)?;
            out.push(RENDER_FRAME, frame, Artifact::Image(image));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_info() -> Artifact {
        let info = RunInfo {
            vsph_version: "test".into(),
            input: "test".into(),
            fps: 25.0,
            width: 16,
            height: 12,
            stages: Vec::new(),
            scene_toml: String::new(),
        };
        Artifact::Json(serde_json::to_value(info).unwrap())
    }

    fn plane() -> TriMesh {
        let vertices = vec![[0.0, 0.0, 5.0], [15.0, 0.0, 5.0], [15.0, 11.0, 5.0], [0.0, 11.0, 5.0]];
        TriMesh { name: "fluid".into(), vertices, triangles: vec![[0, 1, 2], [0, 2, 3]], color: [0.1, 0.3, 0.6, 1.0] }
    }

    /// A frame is drawn once its mesh and its video frame are both in, whichever came last,
    /// and only then.
    #[test]
    fn a_frame_is_drawn_when_its_last_piece_arrives() {
        let frame = Artifact::Image(crate::artifact::RgbImage::from_grey(16, 12, &[90; 192]));
        for video_first in [true, false] {
            let mut stage = RenderStage::new(&Scene::default()).unwrap();
            let mut out = Outbox::default();
            stage.on_message(RUN_INFO, 0, &run_info(), &mut out).unwrap();
            let pieces = [(VIDEO_FRAME, frame.clone()), (MESH_FLUID, Artifact::Mesh(plane()))];
            let order: Vec<_> = if video_first { pieces.to_vec() } else { pieces.iter().rev().cloned().collect() };
            stage.on_message(order[0].0, 3, &order[0].1, &mut out).unwrap();
            assert!(out.messages.is_empty(), "nothing before both pieces are in");
            stage.on_message(order[1].0, 3, &order[1].1, &mut out).unwrap();
            assert_eq!(out.messages.len(), 1);
            assert_eq!((out.messages[0].0.as_str(), out.messages[0].1), (RENDER_FRAME, 3));
            assert!(stage.pending.is_empty());
        }
    }
}
