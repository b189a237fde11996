//! Video correction (paper §5.3): point-to-plane ICP between the next frame's video particles and
//! the SPH state (`icp`), the classification and merge of the two particle sets (`merge`), and
//! the pipeline stage that applies both every frame (`stage`, Algorithm 1's correction step).

pub mod icp;
pub mod merge;
pub mod stage;
