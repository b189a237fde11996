//! Contact between solids (paper §5.2 couples solids to the fluid only; a scene with several
//! solids needs them to touch). Each solid is its samples ([`crate::sim::solid`]), spheres of
//! radius R on the fluid's lattice, and its exact surface ([`crate::sim::outline`]). A sample
//! of solid A at x whose signed distance from solid B's surface is s < R (n the surface's
//! outward normal there) is pushed out as a sample and a wall are ([`super::walls`]), with
//! penetration δ = R − s and the relative velocity v = v_A(x) − v_B(x), split into v_n = v·n
//! and the sliding v_t:
//!
//!   F_n = m_f (k δ − c min(v_n, 0)),   F = F_n n − min(m_f c |v_t|, μ F_n) v_t/|v_t|,
//!
//! on A at x and −F on B at the same point; m_f the fluid particle's mass, k and c half the
//! walls' spring and damper (`sph.wall_stiffness`, `sph.wall_damping`: each side's samples
//! push against the other's surface, so two faces pressed together hold as one face against a
//! wall), μ = [`FRICTION`] Coulomb's bound on the sliding damper. This is the discrete-element
//! contact (Cundall & Strack 1979, without the tangential spring) that SPH codes use between
//! solids (Canelas et al. 2016, DualSPHysics' DCDEM), measured against the exact surface
//! instead of the other solid's samples: sample against sample, two flat faces whose lattices
//! are offset meet as egg boxes, and a box dropped on another was kicked sideways at half its
//! falling speed (measured). The forces are equal, opposite and at one point, so the solids'
//! momentum and angular momentum are conserved to rounding; the normal damper acts only while
//! they close and the sliding one against the sliding, so a collision loses energy and never
//! gains it. A scripted solid moves on its path and logs what it is given (infinite mass, as
//! against the fluid). The pairs are visited in body order, sample by sample: deterministic.
//! The walls and the bed touch a solid's samples by the same law ([`wall_contact`]), with the
//! walls' full spring and damper, so a solid slides on the bed only as far as friction lets it.

use nalgebra::Vector3;

use super::*;

/// Coulomb's friction coefficient between solids (wood on wood is about 0.3–0.5).
pub const FRICTION: f64 = 0.5;

/// The contact force of penetration `depth` along the normal `n` at relative velocity `v`:
/// `scale`·(k δ − c min(v_n, 0)) along n and the sliding damper, at most μ times that.
pub(super) fn contact_force(
    n: Vector3<f64>,
    depth: f64,
    v: Vector3<f64>,
    stiffness: f64,
    damping: f64,
    scale: f64,
) -> Vector3<f64> {
    let vn = v.dot(&n);
    let push = scale * (stiffness * depth - damping * vn.min(0.0));
    let vt = v - vn * n;
    let slide = vt.norm();
    let drag = if slide > 0.0 { (scale * damping * slide).min(FRICTION * push) / slide } else { 0.0 };
    n * push - vt * drag
}

/// The walls' push on a sample of a solid at `x` moving at `v`: each wall within R is a solid
/// of infinite mass with the walls' full spring and damper, and the same friction.
pub(super) fn wall_contact(p: &FluidParams, x: [f32; 3], v: [f32; 3]) -> Vector3<f64> {
    let (radius, k, c, m) =
        (f64::from(p.radius), f64::from(p.wall_stiffness), f64::from(p.wall_damping), f64::from(p.mass));
    let (x, v) = (Vector3::from(x.map(f64::from)), Vector3::from(v.map(f64::from)));
    let mut f = Vector3::zeros();
    for axis in 0..3 {
        // The bed and the four sides; the top is open.
        let walls = [(f64::from(p.domain_lo[axis]), 1.0), (f64::from(p.domain_hi[axis]), -1.0)];
        for &(at, inward) in &walls[..if axis < 2 { 2 } else { 1 }] {
            let depth = radius - inward * (x[axis] - at);
            if depth > 0.0 {
                f += contact_force(Vector3::ith(axis, inward), depth, v, k, c, m);
            }
        }
    }
    f
}

impl Fluid {
    /// The force and torque (about each centre) that the solids give each other this step.
    /// `cull` skips the samples beyond the other solid's reach (false: every sample is
    /// measured, the brute-force twin).
    pub(super) fn solid_contacts(&self, cull: bool) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let bodies = &self.bodies;
        let mut out = vec![(Vector3::zeros(), Vector3::zeros()); bodies.len()];
        if bodies.len() < 2 {
            return out;
        }
        let p = &self.params;
        let (radius, k, c, m) = (
            f64::from(p.radius),
            0.5 * f64::from(p.wall_stiffness),
            0.5 * f64::from(p.wall_damping),
            f64::from(p.mass),
        );
        for (ia, a) in bodies.iter().enumerate() {
            for (ib, b) in bodies.iter().enumerate() {
                let Some(outline) = b.outline.as_ref().filter(|_| ia != ib) else { continue };
                let reach = outline.reach() + radius;
                for q in &a.offsets {
                    let x = a.position + a.orientation * q;
                    if cull && (x - b.position).norm() > reach {
                        continue;
                    }
                    let Some(near) = outline.nearest(&b.position, &b.orientation, &x) else { continue };
                    if near.distance >= radius {
                        continue;
                    }
                    let v = a.velocity_at(&x) - b.velocity_at(&x);
                    let f = contact_force(near.normal, radius - near.distance, v, k, c, m);
                    out[ia].0 += f;
                    out[ia].1 += (x - a.position).cross(&f);
                    out[ib].0 -= f;
                    out[ib].1 -= (x - b.position).cross(&f);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::solid::{Shape, SolidSpec};

    #[test]
    fn a_contact_pushes_out_and_damps_only_while_closing() {
        let (k, c, n) = (1e5, 100.0, Vector3::x());
        let rest = contact_force(n, 0.5, Vector3::zeros(), k, c, 2.0);
        assert_eq!(rest, Vector3::new(1e5, 0.0, 0.0));
        let closing = contact_force(n, 0.5, Vector3::new(-10.0, 0.0, 0.0), k, c, 2.0);
        assert!((closing.x - (1e5 + 2e3)).abs() < 1e-9, "{closing:?}");
        assert_eq!(contact_force(n, 0.5, Vector3::new(10.0, 0.0, 0.0), k, c, 2.0), rest, "no pull while parting");
        let slow = contact_force(n, 0.5, Vector3::new(0.0, 1.0, 0.0), k, c, 2.0);
        assert!((slow.y + 200.0).abs() < 1e-9 && slow.x == 1e5, "{slow:?}");
        let fast = contact_force(n, 0.5, Vector3::new(0.0, 0.0, -1e5), k, c, 2.0);
        assert!((fast.z - FRICTION * 1e5).abs() < 1e-6, "Coulomb's bound: {fast:?}");
    }

    /// The walls push a solid's sample as they push a fluid particle, and the friction they add
    /// opposes the sliding: nothing for a sample moving straight into a wall, against the
    /// motion along every axis at a corner.
    #[test]
    fn the_walls_touch_a_sample_as_a_fluid_particle_and_hold_its_sliding() {
        let water = Water { rest_density: 1000.0, speed_of_sound: 2000.0, gamma: 7.0, viscosity: 80.0 };
        let p = FluidParams::new(3.0, 2.0, water, [0.0, 0.0, -981.0], ([0.0; 3], [60.0, 50.0, 70.0]), (2e5, 200.0));
        for (x, v, slides) in [
            ([0.5, 20.0, 30.0], [-4.0, 0.0, 0.0], false),
            ([30.0, 20.0, 1.0], [0.0, 0.0, 3.0], false),
            ([59.2, 49.0, 0.7], [3.0, -2.0, 5.0], true),
            ([30.0, 1.0, 1.0], [7.0, -1.0, -1.0], true),
        ] {
            let mut a = [0.0f32; 3];
            wall_acceleration(&p, x, v, &mut a);
            let friction = wall_contact(&p, x, v) / f64::from(p.mass) - Vector3::from(a.map(f64::from));
            for k in 0..3 {
                assert!(friction[k] * f64::from(v[k]) <= 1e-9, "{x:?}: friction {friction:?} along the motion {v:?}");
            }
            assert_eq!(friction.norm() > 1e-3, slides, "{x:?} at {v:?}: friction {friction:?}");
        }
    }

    /// The brute-force twin of the reach cull: three overlapping solids (two turned boxes and a
    /// sphere, moving and spinning), every sample measured against every other solid; and the
    /// forces sum to nothing, their torques about one point too.
    #[test]
    fn the_culled_contacts_match_every_sample_measured() {
        let water = Water { rest_density: 1000.0, speed_of_sound: 2000.0, gamma: 7.0, viscosity: 80.0 };
        let params =
            FluidParams::new(3.0, 2.0, water, [0.0, 0.0, -981.0], ([0.0; 3], [90.0, 90.0, 90.0]), (2e5, 200.0));
        let mass = params.mass;
        let mut fluid = Fluid::new(params, FluidState::new(vec![[85.0, 85.0, 85.0]], vec![[0.0; 3]]));
        let mut a = SolidSpec::at_rest(Shape::Box { size: [15.0, 12.0, 9.0] }, 0.5, [40.0, 40.0, 40.0]);
        a.orientation_deg = [10.0, 20.0, 30.0];
        a.velocity = [20.0, 0.0, -5.0];
        a.angular_velocity = [0.0, 2.0, 1.0];
        let mut b = SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 2.0, [49.0, 43.0, 41.0]);
        b.orientation_deg = [-25.0, 5.0, 40.0];
        b.velocity = [-30.0, 4.0, 0.0];
        let c = SolidSpec::at_rest(Shape::Sphere { radius: 7.0 }, 1.0, [45.0, 50.0, 50.0]);
        let far = SolidSpec::at_rest(Shape::Sphere { radius: 4.0 }, 1.0, [10.0, 80.0, 10.0]);
        for s in [a, b, c, far] {
            fluid.bodies.push(RigidBody::sample(&s, 3.0, 1000.0, mass));
        }
        let (culled, every) = (fluid.solid_contacts(true), fluid.solid_contacts(false));
        assert_eq!(culled, every);
        let total: Vector3<f64> = every.iter().map(|f| f.0).sum();
        let scale = every.iter().map(|f| f.0.norm()).fold(0.0, f64::max);
        assert!(scale > 0.0 && total.norm() < 1e-9 * scale, "forces {every:?}");
        let about_origin: Vector3<f64> =
            fluid.bodies.iter().zip(&every).map(|(b, f)| f.1 + b.position.cross(&f.0)).sum();
        assert!(about_origin.norm() < 1e-9 * scale * 100.0, "torques about the origin sum to {about_origin:?}");
        assert_eq!(every[3], (Vector3::zeros(), Vector3::zeros()), "the far sphere touches nothing");
    }
}
