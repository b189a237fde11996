//! The SPH simulation (paper §5.1–5.2): kernels (`kernels`), the uniform-grid neighbour
//! search (`grid`) and the weakly compressible fluid with spring–damper walls (`fluid`).

pub mod fluid;
pub mod grid;
pub mod kernels;
