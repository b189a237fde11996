//! The preview renderer (paper §5.4: the rendered animation): a pinhole camera (`camera`), a
//! z-buffered triangle rasteriser with smooth shading, a light, fog as a depth cue and 2×2
//! supersampling (`raster`), the video's look measured (`look`), and the animation files
//! (`animation`). The `render` stage that turns
//! each frame's meshes into `/render/frame` is `crate::stages::render`; PNG files and the MP4
//! come from the recording (`vsph export --frames`), so the stage itself only logs.

pub mod animation;
pub mod camera;
pub mod fidelity;
pub mod raster;
