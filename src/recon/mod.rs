//! Reconstruction (paper §4): per video frame a height field by shape from shading (`sfs`),
//! cleaned (`clean`), shown in the video's colours (`remap`), a shallow-water velocity field
//! (`velocity`) and the volume particles under the surface (`volume`); `cg` and `stencil` are the
//! shared least-squares numerics. `crate::stages::recon` adapts each to the pipeline's channels.

pub mod cg;
pub mod circulant;
pub mod clean;
pub mod light;
pub mod remap;
pub mod sfs;
pub mod stencil;
pub mod unexplained;
pub mod velocity;
pub mod volume;
