//! Dam break against Martin & Moyce (1952): a water column of width a and height 2a collapses
//! in a tank; the surge front Z = x/a against T = t·sqrt(2g/a).
//!
//! Measured (a = 60 px, 20 × 8 × 40 particles, no-slip walls, the Wendland kernel): the largest
//! deviation for T ≤ 2.5 is −8.9 % at ν = 80 px²/s, the default. With the walls' pressure
//! mirrored (src/sim/fluid.rs) it was −7.8 %, and +9.3 % at ν = 40 and +6.6 % at 60 (the front
//! runs ahead with less dissipation), −10.4 % at 100 (the side walls' drag slows it); with the
//! hydrostatic pressure of each column's level on the walls, +16 % (the column's back wall
//! pushed as if the water stood still).

use crate::common;

use vsph::sim::fluid::{Fluid, FluidParams, FluidState};

/// J. C. Martin, W. J. Moyce, "An experimental study of the collapse of liquid columns on a
/// rigid horizontal plane", Phil. Trans. R. Soc. A 244, 312–324 (1952),
/// doi:10.1098/rsta.1952.0006; n² = 2, a = 2.25 in (their tables 2 and 6 as transcribed in
/// public CFD validation scripts).
const MARTIN_MOYCE: [(f32, f32); 15] = [
    (0.41, 1.11),
    (0.84, 1.22),
    (1.19, 1.44),
    (1.43, 1.67),
    (1.63, 1.89),
    (1.83, 2.11),
    (1.98, 2.33),
    (2.20, 2.56),
    (2.32, 2.78),
    (2.51, 3.00),
    (2.65, 3.22),
    (2.83, 3.44),
    (2.98, 3.67),
    (3.11, 3.89),
    (3.33, 4.11),
];

#[test]
fn surge_front_follows_martin_and_moyce() {
    let (s, g) = (3.0f32, 981.0f32);
    // 20 particles across, 40 high, 8 deep between the tank's side walls.
    let (nx, ny, nz) = (20usize, 8usize, 40usize);
    let a = nx as f32 * s;
    let pos = common::block([nx, ny, nz], s, [s / 2.0; 3]);
    let count = pos.len();
    let domain = ([0.0; 3], [6.0 * a, ny as f32 * s, 400.0]);
    let c = 5000.0; // ≥ 10 × sqrt(2 g · 2a)
    let params = FluidParams::new(s, 2.0, common::water(1000.0, c, 80.0), [0.0, 0.0, -g], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let dt = 0.0004;
    let t_scale = (2.0 * g / a).sqrt();
    let mut measured = Vec::new();
    let mut t = 0.0f32;
    for &(tt, z_ref) in MARTIN_MOYCE.iter().filter(|(tt, _)| *tt <= 2.5) {
        while t * t_scale < tt {
            fluid.step(dt);
            t += dt;
        }
        // The front: the farthest particle that still has fluid neighbours (not a lone drop).
        let mut xs: Vec<f32> = fluid.state.position.iter().map(|p| p[0]).collect();
        xs.sort_by(f32::total_cmp);
        let front = xs[xs.len() - 1 - ny];
        let z = front / a;
        eprintln!("T = {tt:.2}: Z = {z:.3}, Martin & Moyce {z_ref:.2} ({:+.1} %)", 100.0 * (z / z_ref - 1.0));
        measured.push((z, z_ref));
    }
    for (z, z_ref) in measured {
        assert!((z / z_ref - 1.0).abs() <= 0.10, "Z = {z} against {z_ref}");
    }
}
