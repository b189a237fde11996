//! The SPH simulation (paper §5.1–5.2): kernels (`kernels`), the uniform-grid neighbour
//! search (`grid`), the weakly compressible fluid with its walls (`fluid`) and the pipeline
//! stage (`stage`). Rigid solids (eq. 13–18) are not simulated yet.

pub mod fluid;
pub mod grid;
pub mod kernels;
pub mod stage;
