//! Video correction (paper §5.3): point-to-plane ICP between the next frame's video particles and
//! the SPH state (`icp`), and the classification and merge of the two particle sets (`merge`).
//! Algorithm 1's loop in the runner comes next.

pub mod icp;
pub mod merge;
