//! The SPH simulation (paper §5.1–5.2): kernels (`kernels`), the uniform-grid neighbour
//! search (`grid`), the Verlet lists kept across steps (`neighbours`), the pair sums over them eight lanes at a
//! time (`pairs`), the weakly compressible fluid with its walls (`fluid`), rigid solids coupled
//! to it two ways (`solid`, with OBJ meshes from `obj`), the first water placed around them (`placement`), the
//! lattice of the water's columns and its levels by volume (`columns`), the column forcing of the
//! coupling (`forcing`), the surface gauges (`gauge`), the compression of resting
//! water that hydrostatic columns start with (`compression`) and the region of interest that
//! simulates only the water near the solids (`region`), the paths of scripted solids
//! (`script`), the solids that enter later (`entry`) and the exact surfaces on which solids
//! touch each other (`outline`; the contact itself is in `fluid`); the `sph` stage that
//! runs them is `crate::stages::sph`.

pub mod columns;
pub mod compression;
pub mod entry;
pub mod fluid;
pub mod forcing;
pub mod gauge;
pub mod grid;
pub mod kernels;
pub mod neighbours;
pub mod obj;
pub mod outline;
pub mod pairs;
pub mod placement;
pub mod prescribed;
pub mod region;
pub mod script;
pub mod solid;
