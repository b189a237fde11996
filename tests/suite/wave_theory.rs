//! Linear water waves in a closed rectangular tank: the reference the SPH's waves are held to.
//!
//! A tank with vertical walls, Lx × Ly over a flat bed d deep, has the still-water modes
//! cos(mπx/Lx)·cos(nπy/Ly) of wavenumber k = π·√((m/Lx)² + (n/Ly)²); each is a free standing
//! wave of Airy's frequency ω² = g·k·tanh(k·d) (Lamb 1932, §257) whose amplitude decays as
//! exp(−2νk²t) under a viscosity ν (Lamb §348–349). Sampled at the cells' centres (the column
//! lattice's axes, (i + ½)·spacing from the wall), the modes are the 2-D DCT-II, computed here
//! by its matrices (the tanks are tens of columns wide). Under a surface pressure each mode is a
//! forced oscillator ([`ForcedWaves`]), which gives a moving pressure's wake in the same tank.
//! Linear theory ignores what is not a
//! small wave on uniform water (a solid resting on the bed, a jet): the tests read it where
//! their scenes are that.

use std::f64::consts::PI;

/// The still-water modes of a closed tank of `dims` cells `spacing` apart, `depth` deep.
pub struct TankModes {
    dims: [usize; 2],
    /// Per axis, cos(mπ(i + ½)/n) at index m·n + i.
    basis: [Vec<f64>; 2],
    /// Per mode (index n·nx + m, as the cells' j·nx + i): k and Airy's ω.
    pub wavenumber: Vec<f64>,
    pub frequency: Vec<f64>,
}

impl TankModes {
    pub fn new(dims: [usize; 2], spacing: f64, depth: f64, gravity: f64) -> Self {
        let basis =
            dims.map(|n| (0..n * n).map(|q| (PI * (q / n) as f64 * ((q % n) as f64 + 0.5) / n as f64).cos()).collect());
        let [nx, ny] = dims;
        let wavenumber: Vec<f64> = (0..nx * ny)
            .map(|q| PI * ((q % nx) as f64 / (nx as f64 * spacing)).hypot((q / nx) as f64 / (ny as f64 * spacing)))
            .collect();
        let frequency = wavenumber.iter().map(|&k| (gravity * k * (k * depth).tanh()).sqrt()).collect();
        Self { dims, basis, wavenumber, frequency }
    }

    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    /// The wavelength 2π/k of mode `q` (infinite for the mean).
    pub fn wavelength(&self, q: usize) -> f64 {
        2.0 * PI / self.wavenumber[q]
    }

    /// The modes' amplitudes of `field` (one value per cell, index j·nx + i).
    pub fn amplitudes(&self, field: &[f64]) -> Vec<f64> {
        let [nx, ny] = self.dims;
        let norm = |m: usize, n: usize| if m == 0 { 1.0 / n as f64 } else { 2.0 / n as f64 };
        // Along x for every row, then along y for every x mode.
        let mut rows = vec![0.0; nx * ny];
        for j in 0..ny {
            for m in 0..nx {
                let b = &self.basis[0][m * nx..(m + 1) * nx];
                rows[j * nx + m] = norm(m, nx) * (0..nx).map(|i| b[i] * field[j * nx + i]).sum::<f64>();
            }
        }
        let mut out = vec![0.0; nx * ny];
        for n in 0..ny {
            let b = &self.basis[1][n * ny..(n + 1) * ny];
            for m in 0..nx {
                out[n * nx + m] = norm(n, ny) * (0..ny).map(|j| b[j] * rows[j * nx + m]).sum::<f64>();
            }
        }
        out
    }

    /// The field of `amplitudes` (the inverse of [`Self::amplitudes`]).
    pub fn field(&self, amplitudes: &[f64]) -> Vec<f64> {
        let [nx, ny] = self.dims;
        let mut cols = vec![0.0; nx * ny];
        for j in 0..ny {
            for m in 0..nx {
                cols[j * nx + m] = (0..ny).map(|n| self.basis[1][n * ny + j] * amplitudes[n * nx + m]).sum();
            }
        }
        let mut out = vec![0.0; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                out[j * nx + i] = (0..nx).map(|m| self.basis[0][m * nx + i] * cols[j * nx + m]).sum();
            }
        }
        out
    }

    /// The modes' amplitudes of the field fx(i)·fy(j) (`fx` one value per column along x, `fy`
    /// along y): the product of the two axes' transforms, nx·ny + nx² + ny² operations where
    /// [`Self::amplitudes`] takes nx·ny·(nx + ny).
    pub fn separable_amplitudes(&self, fx: &[f64], fy: &[f64]) -> Vec<f64> {
        let along = |axis: usize, f: &[f64]| -> Vec<f64> {
            let n = self.dims[axis];
            assert_eq!(f.len(), n, "one value per cell along the axis");
            (0..n)
                .map(|m| {
                    let norm = if m == 0 { 1.0 / n as f64 } else { 2.0 / n as f64 };
                    norm * (0..n).map(|i| self.basis[axis][m * n + i] * f[i]).sum::<f64>()
                })
                .collect()
        };
        let (ax, ay) = (along(0, fx), along(1, fy));
        (0..self.len()).map(|q| ax[q % self.dims[0]] * ay[q / self.dims[0]]).collect()
    }

    /// The tank's mean square of mode `q` at unit amplitude (1, ½ or ¼).
    pub fn mean_square(&self, q: usize) -> f64 {
        let half = |m: usize| if m == 0 { 1.0 } else { 0.5 };
        half(q % self.dims[0]) * half(q / self.dims[0])
    }
}

/// The tank's free waves from one instant: per mode a(t) = (A·cos ω't + B·sin ω't)·exp(−γt),
/// ω' = `speed_ratio`·ω (1 for Airy's waves; other ratios for fitting how fast waves run) and
/// Lamb's γ = 2νk².
pub struct FreeWaves<'a> {
    modes: &'a TankModes,
    speed_ratio: f64,
    viscosity: f64,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// Whether a mode turns less than π/2 between samples (the others are left out, at zero).
    pub resolved: Vec<bool>,
}

impl<'a> FreeWaves<'a> {
    /// From the surface's amplitudes at three instants `dt` apart under the viscosity
    /// `viscosity`: A from the middle one, B from a(+dt)·e^{γdt} − a(−dt)·e^{−γdt} = 2B·sin ω'dt,
    /// exact for a free mode while ω'dt < π/2; a mode that turns further between samples is not
    /// resolved by them and is left out.
    pub fn from_three(
        modes: &'a TankModes,
        [before, now, after]: [&[f64]; 3],
        dt: f64,
        speed_ratio: f64,
        viscosity: f64,
    ) -> Self {
        let resolved: Vec<bool> = (0..modes.len()).map(|q| speed_ratio * modes.frequency[q] * dt < PI / 2.0).collect();
        let sin = (0..modes.len())
            .map(|q| match q > 0 && resolved[q] {
                true => {
                    let decay = (2.0 * viscosity * modes.wavenumber[q].powi(2) * dt).exp();
                    (after[q] * decay - before[q] / decay) / (2.0 * (speed_ratio * modes.frequency[q] * dt).sin())
                }
                false => 0.0,
            })
            .collect();
        let cos = (0..modes.len()).map(|q| if resolved[q] { now[q] } else { 0.0 }).collect();
        Self { modes, speed_ratio, viscosity, cos, sin, resolved }
    }

    /// The modes' amplitudes `t` after the middle instant.
    pub fn amplitudes_at(&self, t: f64) -> Vec<f64> {
        (0..self.modes.len())
            .map(|q| {
                let (w, k) = (self.speed_ratio * self.modes.frequency[q] * t, self.modes.wavenumber[q]);
                (self.cos[q] * w.cos() + self.sin[q] * w.sin()) * (-2.0 * self.viscosity * k * k * t).exp()
            })
            .collect()
    }
}

/// The tank's waves under a surface pressure, from still water: per mode
///
///   η̈ + 2γη̇ + ω²η = −ω²·h(t),
///
/// h the mode's amplitude of the pressure head p/(ρg) (linearised Bernoulli at the surface with
/// the kinematic condition, ∂φ/∂z = k·tanh(kd)·φ there: a head held still sets the surface down
/// by itself, Lamb 1932 §242), γ = 2νk² Lamb's decay of a free mode's amplitude. Stepped by
/// semi-implicit Euler, which keeps a mode's energy while ω·dt ≪ 1 (0.04 for the 3 px modes at
/// dt = 1 ms).
pub struct ForcedWaves<'a> {
    modes: &'a TankModes,
    viscosity: f64,
    /// The modes' amplitudes and their rates.
    pub amplitude: Vec<f64>,
    rate: Vec<f64>,
}

impl<'a> ForcedWaves<'a> {
    pub fn still(modes: &'a TankModes, viscosity: f64) -> Self {
        Self { modes, viscosity, amplitude: vec![0.0; modes.len()], rate: vec![0.0; modes.len()] }
    }

    /// One step of `dt` under the head's modal amplitudes `head`.
    pub fn step(&mut self, head: &[f64], dt: f64) {
        assert_eq!(head.len(), self.modes.len(), "one head amplitude a mode");
        let modes = self.modes.frequency.iter().zip(&self.modes.wavenumber).zip(head);
        for ((a, r), ((&w, &k), &h)) in self.amplitude.iter_mut().zip(&mut self.rate).zip(modes) {
            let damping = 2.0 * (2.0 * self.viscosity * k * k);
            *r += dt * (-w * w * (*a + h) - damping * *r);
            *a += dt * *r;
        }
    }
}

/// How fast a tank's waves of wavelengths in `band` run against Airy's: the speed ratio (0.80 to
/// 1.40 in steps of 0.01) whose free waves from `series[t0 − 1..=t0 + 1]` best follow
/// `series[t0 + 2..]` (modes' amplitudes, one instant `dt` apart), and that fit's misfit (RMS of
/// the difference over RMS of the waves, over the band's modes).
pub fn speed_ratio_in_band(
    modes: &TankModes,
    series: &[Vec<f64>],
    t0: usize,
    dt: f64,
    viscosity: f64,
    band: (f64, f64),
) -> (f64, f64) {
    let in_band: Vec<usize> = (1..modes.len()).filter(|&q| (band.0..band.1).contains(&modes.wavelength(q))).collect();
    let misfit = |ratio: f64| {
        let free = FreeWaves::from_three(modes, [&series[t0 - 1], &series[t0], &series[t0 + 1]], dt, ratio, viscosity);
        assert!(in_band.iter().all(|&q| free.resolved[q]), "the band's waves turn too far between samples");
        let (mut error, mut total) = (0.0, 0.0);
        for (f, seen) in series.iter().enumerate().skip(t0 + 2) {
            let predicted = free.amplitudes_at((f - t0) as f64 * dt);
            for &q in &in_band {
                error += modes.mean_square(q) * (predicted[q] - seen[q]).powi(2);
                total += modes.mean_square(q) * seen[q].powi(2);
            }
        }
        (error / total).sqrt()
    };
    (80..=140)
        .map(|r| f64::from(r) / 100.0)
        .map(|ratio| (ratio, misfit(ratio)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("ratios to try")
}

#[test]
fn the_tank_s_modes_invert_and_a_mode_keeps_airy_s_period() {
    let (dims, s, d, g) = ([12, 9], 3.0, 20.0, 981.0);
    let modes = TankModes::new(dims, s, d, g);
    // A field of known modes: amplitudes round-trip and the fields' mean squares add.
    let mut a = vec![0.0; modes.len()];
    a[3 * 12 + 2] = 0.7;
    a[5] = -0.4;
    let f = modes.field(&a);
    let back = modes.amplitudes(&f);
    assert!(a.iter().zip(&back).all(|(x, y)| (x - y).abs() < 1e-12), "the modes do not invert");
    let ms = f.iter().map(|v| v * v).sum::<f64>() / f.len() as f64;
    assert!((ms - (0.49 * 0.25 + 0.16 * 0.5)).abs() < 1e-12, "mean square {ms}");
    // Mode (2, 3) is cos(2πx/36)·cos(3πy/27) with k = π·√((2/36)² + (3/27)²); sampled three
    // times it turns back after Airy's period, damped by exp(−2νk²T).
    let q = 3 * 12 + 2;
    let k = PI * (2.0f64 / 36.0).hypot(3.0 / 27.0);
    assert!((modes.wavenumber[q] - k).abs() < 1e-12);
    let omega = (g * k * (k * d).tanh()).sqrt();
    let dt = 0.01;
    let at = |t: f64| modes.amplitudes(&modes.field(&a.iter().map(|v| v * (omega * t).cos()).collect::<Vec<_>>()));
    let (before, now, after) = (at(-dt), at(0.0), at(dt));
    let period = 2.0 * PI / omega;
    let free = FreeWaves::from_three(&modes, [&before, &now, &after], dt, 1.0, 0.0);
    assert!((free.amplitudes_at(period / 2.0)[q] + 0.7).abs() < 1e-9, "half a period turns it over");
    let nu = 5.0;
    let damped = FreeWaves::from_three(&modes, [&before, &now, &after], dt, 1.0, nu);
    let later = damped.amplitudes_at(period)[q];
    assert!((later - 0.7 * (-2.0 * nu * k * k * period).exp()).abs() < 1e-9, "after a period: {later}");
}

#[test]
fn the_band_fit_finds_how_fast_synthetic_waves_run() {
    let modes = TankModes::new([20, 20], 3.0, 30.0, 981.0);
    let (dt, nu) = (0.04, 20.0);
    // Every mode with an amplitude, running 1.12 × Airy's speed, damped by Lamb's rate.
    let a: Vec<f64> = (0..modes.len()).map(|q| if q == 0 { 0.0 } else { 1.0 / (1.0 + q as f64) }).collect();
    let series: Vec<Vec<f64>> = (0..30)
        .map(|f| {
            let t = f as f64 * dt;
            (0..modes.len())
                .map(|q| {
                    let k = modes.wavenumber[q];
                    a[q] * (1.12 * modes.frequency[q] * t).cos() * (-2.0 * nu * k * k * t).exp()
                })
                .collect()
        })
        .collect();
    let (ratio, misfit) = speed_ratio_in_band(&modes, &series, 5, dt, nu, (20.0, 60.0));
    assert!((ratio - 1.12).abs() < 0.005 && misfit < 1e-6, "fitted {ratio} (misfit {misfit})");
}

#[test]
fn a_held_pressure_sets_the_surface_down_by_its_head() {
    let (dims, s) = ([16, 10], 3.0);
    let modes = TankModes::new(dims, s, 20.0, 981.0);
    let gauss = |n: usize, c: f64| -> Vec<f64> {
        (0..n).map(|i| (-((i as f64 + 0.5) * s - c).powi(2) / 64.0).exp()).collect::<Vec<f64>>()
    };
    let (fx, fy) = (gauss(dims[0], 20.0), gauss(dims[1], 14.0));
    // The separable transform is the full one of the product field.
    let product: Vec<f64> = (0..modes.len()).map(|c| fx[c % dims[0]] * fy[c / dims[0]]).collect();
    let (fast, full) = (modes.separable_amplitudes(&fx, &fy), modes.amplitudes(&product));
    assert!(fast.iter().zip(&full).all(|(a, b)| (a - b).abs() < 1e-12), "separable against full transform");
    // Held on under a viscosity, the waves it starts die and the surface rests at −head; the
    // mean (k = 0) does not move: the pressure pushes water aside, it removes none.
    let head: Vec<f64> = fast.iter().map(|a| 2.0 * a).collect();
    let mut waves = ForcedWaves::still(&modes, 200.0);
    for _ in 0..20_000 {
        waves.step(&head, 0.001);
    }
    let level = modes.field(&waves.amplitude);
    let mean = product.iter().sum::<f64>() / product.len() as f64;
    for (c, (l, p)) in level.iter().zip(&product).enumerate() {
        assert!((l + 2.0 * (p - mean)).abs() < 1e-3, "cell {c}: level {l} under head {}", 2.0 * p);
    }
}
