//! Solids that enter later (`enter_time` in a `[[solid]]`): absent from the simulation until
//! the first frame at or after their time. At entry a solid's clock starts there (a scripted one
//! goes where its path has it, `sim::script`) and the fluid particles closer than a spacing to
//! its samples make way, the first frame's clearance ([`super::placement`]), here not laid back
//! beside it (the region of interest's band keeps to its path: `sim::region`). The render stage
//! waits for the meshes of the solids present by the same rule ([`present`]).

use super::fluid::Fluid;
use super::grid::clear_of;
use super::solid::RigidBody;
use crate::ids;

/// A solid waiting to enter.
pub struct Waiting {
    /// Its index in the scene (its particle ids name it).
    pub index: usize,
    /// When it enters \[s\].
    pub time: f64,
    pub body: RigidBody,
}

/// Whether a solid entering at `enter_time` is present at `time` \[s\].
pub fn present(enter_time: f64, time: f64) -> bool {
    enter_time <= time + 1e-9
}

/// A solid let in: its index among the fluid's bodies, its scene index, and the fluid particles
/// it displaced.
pub struct Entered {
    pub body: usize,
    pub index: usize,
    pub displaced: usize,
}

/// Lets into `fluid` the solids of `waiting` (in order of their times) present by `time`.
pub fn admit(waiting: &mut Vec<Waiting>, fluid: &mut Fluid, time: f64) -> Vec<Entered> {
    let due = waiting.iter().take_while(|w| present(w.time, time)).count();
    waiting
        .drain(..due)
        .map(|mut w| {
            w.body.start_at(time);
            // It has taken no step yet: the force on it is its weight, the water's nothing.
            let g = nalgebra::Vector3::from(fluid.params.gravity.map(f64::from));
            (w.body.force, w.body.torque) = (g * w.body.mass, nalgebra::Vector3::zeros());
            let clear = clear_of(&w.body.points(), &fluid.state.position, fluid.params.spacing);
            let mut keep: Vec<bool> = fluid.state.id.iter().map(|&id| !ids::is_fluid(id)).collect();
            clear.iter().for_each(|&i| keep[i] = true);
            let displaced = keep.iter().filter(|&&k| !k).count();
            fluid.state.retain(&keep);
            fluid.bodies.push(w.body);
            Entered { body: fluid.bodies.len() - 1, index: w.index, displaced }
        })
        .collect()
}
