//! Reconstruction (paper §4): per video frame a height field by shape from shading (`sfs`),
//! cleaned (`clean`), shown in the video's colours (`remap`), a shallow-water velocity field
//! (`velocity`) and the volume particles under the surface (`volume`). `stages` adapts each to
//! the pipeline's logged channels; `cg` and `stencil` are the shared least-squares numerics.

pub mod cg;
pub mod clean;
pub mod remap;
pub mod sfs;
pub mod stages;
pub mod stencil;
pub mod velocity;
pub mod volume;
