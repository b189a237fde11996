//! The SPH stage at the extremes: a time step beyond the CFL bound is detected (substepped or
//! refused by name), and one particle, particles piled in one cell, zero viscosity and zero
//! gravity give finite states or a named blow-up, never a panic or a silent NaN.

use crate::common;
use vsph::artifact::{Artifact, ParticleSet};
use vsph::scene::{OnCflViolation, Scene};
use vsph::stages::StageError;
use vsph::stages::sph::SphStage;

fn volume(positions: Vec<[f32; 3]>) -> Artifact {
    let n = positions.len();
    Artifact::Particles(ParticleSet {
        id: (0..n as u32).collect(),
        position: positions,
        velocity: vec![[0.0; 3]; n],
        acceleration: Some(vec![[0.0; 3]; n]),
        ..Default::default()
    })
}

fn lattice(n: usize) -> Vec<[f32; 3]> {
    common::block([n; 3], 3.0, [1.5, 1.5, -20.0])
}

/// Runs `frames` frames from `start`; the states it logged, or the error.
fn run(scene: &Scene, start: Vec<[f32; 3]>, frames: u32) -> Result<Vec<ParticleSet>, StageError> {
    let v = volume(start);
    let inputs: Vec<_> = (0..frames).map(|k| ("/recon/volume", k, &v)).collect();
    let states = common::run_stage(&mut SphStage::new(scene), &inputs)?
        .into_iter()
        .filter_map(|(t, _, a)| match a {
            Artifact::Particles(p) if t == "/sph/state" => Some(p),
            _ => None,
        })
        .collect();
    Ok(states)
}

fn finite(states: &[ParticleSet]) -> bool {
    states.iter().all(|p| {
        p.position.iter().chain(&p.velocity).flatten().all(|v| v.is_finite())
            && p.density.iter().flatten().chain(p.pressure.iter().flatten()).all(|v| v.is_finite())
    })
}

#[test]
fn a_time_step_beyond_the_cfl_bound_is_detected() {
    let mut scene = Scene::default();
    scene.sph.dt = 0.004; // the acoustic bound at c_s = 2000 px/s, h = 6 px is 1.2 ms
    scene.sph.on_cfl_violation = OnCflViolation::Error;
    let e = run(&scene, lattice(6), 2).unwrap_err().to_string();
    assert!(e.contains("sph.dt = 0.004 exceeds the acoustic bound"), "{e}");
    scene.sph.on_cfl_violation = OnCflViolation::Substep;
    let states = run(&scene, lattice(6), 3).unwrap();
    assert!(finite(&states));
    // At the bound itself the frame runs as configured.
    scene.sph.dt = 0.0012;
    assert!(finite(&run(&scene, lattice(6), 2).unwrap()));
}

#[test]
fn degenerate_scenes_stay_finite_or_fail_by_name() {
    let scene = Scene::default();
    assert!(finite(&run(&scene, vec![[5.0, 5.0, 5.0]], 3).unwrap()), "one particle");
    let mut free = Scene::default();
    free.sph.viscosity = 0.0;
    free.sph.gravity = [0.0; 3];
    assert!(finite(&run(&free, lattice(5), 3).unwrap()), "no viscosity, no gravity");
    // 64 particles inside one cell, 8 of them on the same spot.
    let mut pile: Vec<[f32; 3]> = (0..56)
        .map(|i| [3.0 + 0.05 * (i % 4) as f32, 3.0 + 0.05 * (i / 4 % 4) as f32, 3.0 + 0.05 * (i / 16) as f32])
        .collect();
    pile.extend(std::iter::repeat_n([3.1, 3.1, 3.1], 8));
    match run(&scene, pile, 3) {
        Ok(states) => assert!(finite(&states)),
        Err(e) => assert!(e.to_string().contains("blew up: particle id"), "{e}"),
    }
}

#[test]
fn a_missing_mesh_is_named_and_extreme_solid_densities_stay_finite() {
    let scene = Scene::from_toml_str(
        "[[solid]]\nname = \"duck\"\nshape = \"mesh\"\npath = \"duck.obj\"\nrelative_density = 0.5\nposition = [5.0, 5.0, 0.0]\n",
    )
    .unwrap();
    // As the CLI prints it: the error and its sources.
    let e = format!("{:#}", anyhow::Error::from(run(&scene, lattice(3), 1).unwrap_err()));
    assert!(e.contains("solid `duck`: cannot read mesh duck.obj"), "{e}");
    for density in [1e-3, 1e3] {
        let scene = Scene::from_toml_str(&format!(
            "[[solid]]\nname = \"b\"\nshape = \"box\"\nsize = [6.0, 6.0, 6.0]\nrelative_density = {density}\nposition = [8.0, 8.0, -5.0]\n"
        ))
        .unwrap();
        match run(&scene, lattice(6), 3) {
            Ok(states) => assert!(finite(&states), "density {density}"),
            Err(e) => assert!(e.to_string().contains("the simulation blew up: "), "density {density}: {e}"),
        }
    }
}
