//! The SPH fluid at rest (paper §5.1): a column of water in a closed tank settles to the rest
//! density and to the hydrostatic pressure ρ₀·g·d at depth d, with no particle lost.

mod common;

use vsph::sim::fluid::{Fluid, FluidParams, FluidState};

#[test]
fn hydrostatic_column() {
    let (s, g, rho0) = (3.0f32, 981.0f32, 1000.0f32);
    let n = [12, 12, 20];
    let pos = common::block(n, s, [s / 2.0; 3]);
    let count = pos.len();
    let width = n[0] as f32 * s;
    let domain = ([0.0; 3], [width, width, 400.0]);
    // c_s = 3000 px/s ≥ 10 × sqrt(2 g · 60 px); dt = 0.5 ms below 0.4 h / c_s = 0.8 ms.
    let params = FluidParams::new(s, 2.0, common::water(rho0, 3000.0, 200.0), [0.0, 0.0, -g], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let h = fluid.params.kernels.h;
    fluid.update_density();
    // Away from the free surface the rest lattice, walls and corners included, has density ρ₀.
    for (p, d) in fluid.state.position.iter().zip(&fluid.state.density) {
        if p[2] < 58.5 - h {
            assert!((d - rho0).abs() < 0.5, "density {d} at {p:?}");
        }
    }
    // Settling: 0.8 s with the velocities damped by 1 % a step, then 0.2 s free.
    for step in 0..2000 {
        fluid.step(0.0005);
        if step < 1600 {
            fluid.state.velocity.iter_mut().flatten().for_each(|v| *v *= 0.99);
        }
    }
    fluid.update_density();
    let st = &fluid.state;
    assert!(st.position.iter().flatten().chain(st.velocity.iter().flatten()).all(|v| v.is_finite()));
    let inside = |p: &[f32; 3]| (0..2).all(|k| p[k] > 0.0 && p[k] < width) && p[2] > 0.0;
    assert!(st.position.iter().all(inside), "a particle left the tank");
    let top = st.position.iter().map(|p| p[2]).fold(f32::MIN, f32::max) + s / 2.0;
    let (mut density_error, mut pressure_ratio, mut m, mut mp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..count {
        let p = st.position[i];
        let depth = top - p[2];
        if p[0] > h && p[0] < width - h && p[1] > h && p[1] < width - h && depth > h {
            density_error += f64::from((st.density[i] - rho0).abs() / rho0);
            m += 1.0;
            if depth > 2.0 * h {
                pressure_ratio += f64::from(st.pressure[i] / (rho0 * g * depth));
                mp += 1.0;
            }
        }
    }
    let (density_error, pressure_ratio) = (density_error / m, pressure_ratio / mp);
    eprintln!(
        "mean density error {density_error:.4}, mean p/(ρ₀·g·d) below 2h {pressure_ratio:.4}, max speed {:.1} px/s",
        fluid.max_speed()
    );
    assert!(density_error <= 0.01, "mean density error {density_error}");
    assert!((pressure_ratio - 1.0).abs() <= 0.05, "pressure / hydrostatic = {pressure_ratio}");
}
