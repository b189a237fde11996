//! Video correction (paper §5.3): point-to-plane ICP between the next frame's video particles and
//! the SPH state (`icp`), the classification and merge of the two particle sets (`merge`), the
//! relaxation forces of the `"nudge"` mode (`nudge`), the per-frame diagnostics of either mode
//! (`diagnostics`). The `correct` stage that applies them every frame is `crate::stages::correct`.

pub mod diagnostics;
pub mod icp;
pub mod merge;
pub mod nudge;
