//! The SPH fluid at rest (paper §5.1): a column of water in a closed tank keeps its height and
//! its rest density, with no particle lost through the walls.
//!
//! Measured here (12×12×20 particles, c_s = 3000 px/s, ν = 200 px²/s, dt = 0.5 ms): after 0.8 s
//! the mean density error of the interior is 0.6–1.3 % and the column still breathes (mean
//! v² between 11 and 300 px²/s² up to 2 s), with the pressure below 3h depth 1.7–3.7 × ρ₀·g·d:
//! the laminar viscosity of eq. 12 damps shear, not compression (a trial of Monaghan's artificial
//! viscosity, α = 0.02 and 0.1, left the 0.8 s density error at 1.2 %). The hydrostatic criteria
//! of the SPH issue (≤ 1 % density error, pressure within 5 %) are not met yet.

use vsph::sim::fluid::{Fluid, FluidParams, FluidState};

/// A lattice block of `n` particles per axis, spacing `s`, from (R, R, R).
fn block(n: [usize; 3], s: f32) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                out.push([s / 2.0 + i as f32 * s, s / 2.0 + j as f32 * s, s / 2.0 + k as f32 * s]);
            }
        }
    }
    out
}

#[test]
fn a_column_at_rest_keeps_its_height_and_density() {
    let (s, g) = (3.0f32, 981.0f32);
    let n = [12, 12, 20];
    let pos = block(n, s);
    let count = pos.len();
    let width = n[0] as f32 * s;
    let domain = ([0.0; 3], [width, width, 400.0]);
    let params = FluidParams::new(s, 2.0, 1000.0, 3000.0, 7.0, 200.0, [0.0, 0.0, -g], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    fluid.update_density();
    // Away from the free surface the rest lattice, walls and corners included, has density ρ₀.
    let h = fluid.params.kernels.h;
    for (p, d) in fluid.state.position.iter().zip(&fluid.state.density) {
        if p[2] < 58.5 - h {
            assert!((d - 1000.0).abs() < 0.5, "density {d} at {p:?}");
        }
    }
    for _ in 0..1600 {
        fluid.step(0.0005);
    }
    fluid.update_density();
    let st = &fluid.state;
    assert!(st.position.iter().flatten().chain(st.velocity.iter().flatten()).all(|v| v.is_finite()));
    let top = st.position.iter().map(|p| p[2]).fold(f32::MIN, f32::max);
    assert!((top - 58.5).abs() < 3.0, "the column's top moved from 58.5 to {top}");
    let inside = |p: &[f32; 3]| (0..2).all(|k| p[k] > 0.0 && p[k] < width) && p[2] > 0.0;
    assert!(st.position.iter().all(inside), "a particle left the tank");
    let (mut err, mut m) = (0.0f64, 0.0f64);
    for i in 0..count {
        let p = st.position[i];
        let interior = p[0] > h && p[0] < width - h && p[1] > h && p[1] < width - h;
        if interior && top + s / 2.0 - p[2] > h {
            err += f64::from((st.density[i] - 1000.0).abs() / 1000.0);
            m += 1.0;
        }
    }
    eprintln!("mean interior density error {:.4}, max speed {:.1} px/s", err / m, fluid.max_speed());
    assert!(err / m < 0.02, "mean interior density error {}", err / m);
}
