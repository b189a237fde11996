//! The `render` pipeline stage: once a frame's fluid mesh and every solid's mesh have arrived,
//! the frame is rendered at `render.scale` × the video size from the scene's camera (scaled to
//! the video, see `camera`), water shiny and solids matte, and logged as `/render/frame`.

use std::collections::BTreeMap;

use super::interface::{Outbox, Result, Stage, StageError};
use crate::artifact::{Artifact, TriMesh};
use crate::log::reader::RunInfo;
use crate::log::topics::{MESH_FLUID, RENDER_FRAME, RUN_INFO};
use crate::render::camera::View;
use crate::render::raster::{MATTE, WATER, render_scene};
use crate::scene::Scene;

pub struct RenderStage {
    view: View,
    /// Output size over the video's (`render.scale`).
    scale: f64,
    solids: usize,
    video: Option<(u32, u32)>,
    /// Per frame: the fluid mesh and the solids' meshes that have arrived.
    pending: BTreeMap<u32, (Option<TriMesh>, Vec<TriMesh>)>,
}

impl RenderStage {
    pub fn new(scene: &Scene) -> Self {
        let r = &scene.render;
        Self {
            view: View { eye: r.eye, target: r.target, fov_deg: r.fov_deg },
            scale: r.scale,
            solids: scene.solids.len(),
            video: None,
            pending: BTreeMap::new(),
        }
    }

    /// Output image size for a video of `video` size at `scale` times it.
    pub fn image_size(scale: f64, video: (u32, u32)) -> (u32, u32) {
        let size = |v: u32| ((f64::from(v) * scale).round() as u32).max(1);
        (size(video.0), size(video.1))
    }

    /// The scene's camera, `[render]` eye, target and field of view.
    pub fn view(&self) -> &View {
        &self.view
    }

    fn draw(&self, frame: u32, fluid: &TriMesh, solids: &[TriMesh]) -> Result<crate::artifact::RgbImage> {
        let Some(video) = self.video else {
            return Err(StageError::input(RUN_INFO, frame, "did not come before the first mesh"));
        };
        let mut objects = vec![(fluid, WATER)];
        objects.extend(solids.iter().map(|s| (s, MATTE)));
        Ok(render_scene(&objects, &self.view, video, Self::image_size(self.scale, video))?)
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
        let Artifact::Mesh(m) = artifact else { return Err(StageError::wrong_kind(topic, "a mesh")) };
        let entry = self.pending.entry(frame).or_default();
        if topic == MESH_FLUID {
            entry.0 = Some(m.clone());
        } else {
            entry.1.push(m.clone());
        }
        if entry.0.is_some() && entry.1.len() == self.solids {
            let (fluid, mut solids) = self.pending.remove(&frame).expect("present");
            solids.sort_by(|a, b| a.name.cmp(&b.name));
            let image = self.draw(frame, &fluid.expect("present"), &solids)?;
            out.push(RENDER_FRAME, frame, Artifact::Image(image));
        }
        Ok(())
    }
}
