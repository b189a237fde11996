//! Video correction (paper §5.3): point-to-plane ICP between the next frame's video particles and
//! the SPH state (`icp`). The merge of the two particle sets and Algorithm 1's loop come next.

pub mod icp;
