//! Surfaces (paper §5.4): the fluid's marching-cubes mesh from its particles (`fluid`), the
//! solids' own exact meshes moved by their pose (`solid`), the spray of a state (`spray`), and the export of recorded meshes to
//! PLY / OBJ files (`export`) and to one USD stage (`usd`). The `mesh` stage is `crate::stages::mesh`.

pub mod export;
pub mod fluid;
pub mod solid;
pub mod spray;
pub mod usd;
