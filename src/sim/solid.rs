//! Rigid solids (paper §5.2): a solid ([`SolidSpec`]: a box, a sphere, or a closed triangle
//! mesh from an OBJ file, `sim::obj`) is sampled into particles at the fluid's spacing 2R on a lattice centred on the shape; its rigid state is the centroid x_o (eq. 13), velocity v_o, orientation quaternion and
//! angular velocity ω, with the inertia tensor from the samples, I = m_s Σ (|q|²E − q qᵀ) (the
//! tensor form of eq. 14, whose printed qᵀq is its trace). The samples are re-placed rigidly
//! from x_o, the orientation and their stored offsets every step, so the shape is kept exactly.
//!
//! Coupling follows Akinci et al. (2012): each sample b is a boundary particle with a
//! fluid-equivalent mass ψ_b; it adds ψ_b·W to the density of the fluid around it. Akinci's
//! ψ_b = ρ₀/Σ_k W_bk is made for a single layer of boundary samples; a solid sampled full at the
//! fluid's spacing continues the fluid's rest lattice, so ψ_b is the fluid particle's mass (with
//! Akinci's ψ, which doubles on the surface layer, a box of density 0.5 floated only 0.375
//! submerged: measured). A sample pushes fluid particle i with the symmetric pressure force
//! −ψ_b (pᵢ/ρᵢ² + p_b/ρ_b²) ∇W_ib, and the fluid pushes back on b with the opposite force, so
//! momentum is conserved. The sample's pressure p_b is extrapolated from the fluid around it
//! (Adami, Hu & Adams 2012), not mirrored (p_b = pᵢ, Akinci's): the mirror gives the solid the
//! pressure of the fluid particle's depth, R below the solid's face, and so ρ₀gR too much
//! buoyancy per area. Fluid particles closer than
//! `sph.contact_distance` to a sample and moving into it also get the paper's contact impulse
//! (eq. 15–17, [`RigidBody::contact`]), which keeps them out of the solid where the pressure near
//! the free surface is too small to. With the mirror and contacts at the paper's 2R, 15 px boxes
//! of density 0.36 / 0.5 / 0.8 floated 0.329 / 0.456 / 0.737 submerged with 7–14 % of their
//! weight carried by the impulses; with both changed, 0.344 / 0.509 / 0.807 with the fluid's
//! pressure carrying 99–101.5 % (tests/suite/sph_solids.rs, measured against the level by volume).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

pub use super::obj::ObjMesh;
use super::outline::Outline;
use super::script::Script;

/// A solid's shape, centred on its centre in the body frame (a mesh's centre is the middle of
/// its bounding box).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Edge lengths along the body axes \[px\].
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
    Mesh(ObjMesh),
}

/// A solid as the simulation takes it: its shape, density and initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct SolidSpec {
    pub name: String,
    pub shape: Shape,
    /// Density over the fluid's rest density.
    pub relative_density: f64,
    /// Initial centre \[px\].
    pub position: [f64; 3],
    /// Initial roll, pitch, yaw \[deg\].
    pub orientation_deg: [f64; 3],
    /// Initial velocity [px/s].
    pub velocity: [f64; 3],
    /// Initial angular velocity [rad/s].
    pub angular_velocity: [f64; 3],
    /// The path of a scripted solid ([`super::script`]); none: the water and gravity move it.
    pub script: Option<Script>,
    /// When it enters \[s\] (0: from the start).
    pub enter_time: f64,
}

impl SolidSpec {
    /// A solid named `solid`, at rest and unrotated at `position`.
    pub fn at_rest(shape: Shape, relative_density: f64, position: [f64; 3]) -> Self {
        Self {
            name: "solid".into(),
            shape,
            relative_density,
            position,
            orientation_deg: [0.0; 3],
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            script: None,
            enter_time: 0.0,
        }
    }
}

/// Whether a body-frame point lies inside a shape.
type Inside = Box<dyn Fn(&Vector3<f64>) -> bool>;

/// One rigid solid.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub name: String,
    /// Sample offsets from the centroid in the body frame \[px\].
    pub offsets: Vec<Vector3<f64>>,
    /// Fluid-equivalent mass ψ_b per sample.
    pub psi: Vec<f32>,
    /// Total mass: the relative density times ρ₀ times the samples' volume (one spacing cubed
    /// each), the volume the fluid sees displaced.
    pub mass: f64,
    pub inertia_body: Matrix3<f64>,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub angular_velocity: Vector3<f64>,
    /// Force and torque of the last step (gravity included); a scripted solid's are logged,
    /// not applied.
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    /// The other solids' push of the last step (part of `force`; `sim::fluid::touch`).
    pub contact_force: Vector3<f64>,
    /// The exact surface the other solids touch (none: a mesh parry could not index).
    pub outline: Option<Outline>,
    /// A scripted solid's path, and the simulated time it has run.
    pub script: Option<Script>,
    pub clock: f64,
}

impl RigidBody {
    /// Samples `solid` at `spacing` \[px\] in a fluid of rest density ρ₀ whose particles weigh
    /// `fluid_mass`.
    pub fn sample(solid: &SolidSpec, spacing: f64, rest_density: f64, fluid_mass: f32) -> Self {
        let (extent, inside): (Vector3<f64>, Inside) = match &solid.shape {
            &Shape::Box { size } => {
                let s = Vector3::from(size);
                (s / 2.0, Box::new(move |p: &Vector3<f64>| (0..3).all(|k| p[k].abs() <= s[k] / 2.0)))
            }
            &Shape::Sphere { radius: r } => (Vector3::repeat(r), Box::new(move |p: &Vector3<f64>| p.norm() <= r)),
            Shape::Mesh(mesh) => {
                let mesh = mesh.clone();
                let (lo, hi) = mesh.bounds();
                let centre = (lo + hi) / 2.0;
                ((hi - lo) / 2.0, Box::new(move |p: &Vector3<f64>| mesh.contains(&(p + centre))))
            }
        };
        // A lattice centred on the shape's centre.
        let n = extent.map(|e| ((2.0 * e / spacing).floor() as i64).max(1));
        let mut offsets = Vec::new();
        for k in 0..n.z {
            if crate::stop::requested() {
                break; // the run stops at the frame's end; the samples are not used
            }
            for j in 0..n.y {
                for i in 0..n.x {
                    let p = Vector3::new(
                        (i as f64 - (n.x - 1) as f64 / 2.0) * spacing,
                        (j as f64 - (n.y - 1) as f64 / 2.0) * spacing,
                        (k as f64 - (n.z - 1) as f64 / 2.0) * spacing,
                    );
                    if inside(&p) {
                        offsets.push(p);
                    }
                }
            }
        }
        if offsets.is_empty() {
            offsets.push(Vector3::zeros());
        }
        // The fluid sees the samples, each a cube of one spacing: the body displaces their volume,
        // not the shape's. A 7.5 px sphere at 3 px holds more sample volume than its own and,
        // weighed by its own, floated 0.49–0.62 submerged for a relative density of 0.7; weighed
        // by its samples, 0.65–0.70 (still-water clip, measured).
        let mass = solid.relative_density * rest_density * offsets.len() as f64 * spacing.powi(3);
        let m = mass / offsets.len() as f64;
        let inertia_body = offsets
            .iter()
            .fold(Matrix3::zeros(), |acc, q| acc + m * (Matrix3::identity() * q.norm_squared() - q * q.transpose()));
        let psi = vec![fluid_mass; offsets.len()];
        let [roll, pitch, yaw] = solid.orientation_deg.map(f64::to_radians);
        let mut body = Self {
            name: solid.name.clone(),
            offsets,
            psi,
            mass,
            inertia_body,
            position: Vector3::from(solid.position),
            velocity: Vector3::from(solid.velocity),
            orientation: UnitQuaternion::from_euler_angles(roll, pitch, yaw),
            angular_velocity: Vector3::from(solid.angular_velocity),
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            contact_force: Vector3::zeros(),
            outline: Outline::of(&solid.shape),
            script: solid.script.clone(),
            clock: 0.0,
        };
        body.follow_script();
        body
    }

    /// Starts the body's clock at `time` \[s\]: a scripted solid goes where its path has it then.
    pub fn start_at(&mut self, time: f64) {
        self.clock = time;
        self.follow_script();
    }

    /// A scripted solid put where its path has it at its clock (a dynamic one left as it is).
    fn follow_script(&mut self) {
        if let Some(p) = self.script.as_ref().map(|s| s.pose(self.clock)) {
            (self.position, self.velocity, self.orientation, self.angular_velocity) =
                (p.position, p.velocity, p.orientation, p.angular_velocity);
        }
    }

    /// The body's linear acceleration: its path's if scripted, else its last force over its mass.
    pub fn acceleration(&self) -> Vector3<f64> {
        match &self.script {
            Some(s) => s.pose(self.clock).acceleration,
            None => self.force / self.mass,
        }
    }

    /// Sample positions in the world.
    pub fn points(&self) -> Vec<[f32; 3]> {
        self.offsets.iter().map(|q| (self.position + self.orientation * q).map(|v| v as f32).into()).collect()
    }

    /// The velocity v_o + ω × r of the body's point at `x` (r = x − x_o).
    pub fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.angular_velocity.cross(&(x - self.position))
    }

    /// Sample velocities v_o + ω × r.
    pub fn point_velocities(&self) -> Vec<[f32; 3]> {
        self.offsets
            .iter()
            .map(|q| (self.velocity + self.angular_velocity.cross(&(self.orientation * q))).map(|v| v as f32).into())
            .collect()
    }

    /// The paper's contact impulse (eq. 15–17) between this body and a fluid particle of mass
    /// `fluid_mass` and velocity `v_f` touching it at `x_c` with normal `n` (from the solid to
    /// the fluid). The relative velocity v_r = v_f − v_c, v_c = v_o + ω × r, r = x_c − x_o, is set
    /// to its tangential part times β (eq. 17's v_i = β(v_r − (v_r·n)n) − v_r is the change) by
    /// the impulse P = K⁻¹ v_i with K = (1/m_f + 1/M)·E − \[r\]× I⁻¹ \[r\]× — the physically
    /// consistent reading of eq. 15, whose printed sum of a scalar and a matrix is this
    /// effective-mass matrix, and whose 1/Δt turns the impulse into a force. P goes to the fluid
    /// particle and −P to the body, so momentum is conserved. Returns the fluid particle's velocity
    /// change, or `None` when they are separating.
    pub fn contact(
        &mut self,
        x_c: Vector3<f64>,
        n: Vector3<f64>,
        v_f: Vector3<f64>,
        fluid_mass: f64,
        beta: f64,
    ) -> Option<Vector3<f64>> {
        let r = x_c - self.position;
        let v_r = v_f - self.velocity_at(&x_c);
        let vn = v_r.dot(&n);
        if vn >= 0.0 {
            return None;
        }
        let v_i = beta * (v_r - vn * n) - v_r;
        if self.script.is_some() {
            // A scripted solid is a body of infinite mass: the fluid particle takes it all.
            return Some(v_i);
        }
        let rot = self.orientation.to_rotation_matrix();
        let inv_inertia = (rot.matrix() * self.inertia_body * rot.matrix().transpose()).try_inverse()?;
        let rx = r.cross_matrix();
        let k = Matrix3::identity() * (1.0 / fluid_mass + 1.0 / self.mass) - rx * inv_inertia * rx;
        let impulse = k.try_inverse()? * v_i;
        self.velocity -= impulse / self.mass;
        self.angular_velocity -= inv_inertia * r.cross(&impulse);
        Some(impulse / fluid_mass)
    }

    /// One semi-implicit Euler step under `force` and `torque` (world frame, about x_o).
    /// A scripted solid records the force and moves on its path instead.
    pub fn integrate(&mut self, force: Vector3<f64>, torque: Vector3<f64>, dt: f64) {
        (self.force, self.torque) = (force, torque);
        if self.script.is_some() {
            self.clock += dt;
            self.follow_script();
            return;
        }
        self.velocity += force / self.mass * dt;
        self.position += self.velocity * dt;
        let r = self.orientation.to_rotation_matrix();
        let inertia = r.matrix() * self.inertia_body * r.matrix().transpose();
        if let Some(inv) = inertia.try_inverse() {
            let w = self.angular_velocity;
            self.angular_velocity += inv * (torque - w.cross(&(inertia * w))) * dt;
        }
        let w = self.angular_velocity;
        if w.norm() > 0.0 {
            self.orientation = UnitQuaternion::from_scaled_axis(w * dt) * self.orientation;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::obj::tests::CUBE;

    #[test]
    fn a_mesh_box_samples_like_a_box() {
        // A 15 px cube.
        let scaled: String = CUBE
            .lines()
            .map(|l| match l.strip_prefix("v ") {
                Some(c) => format!(
                    "v {}\n",
                    c.split(' ').map(|x| (x.parse::<f64>().unwrap() * 7.5).to_string()).collect::<Vec<_>>().join(" ")
                ),
                None => format!("{l}\n"),
            })
            .collect();
        let spec = |shape| SolidSpec { name: "c".into(), ..SolidSpec::at_rest(shape, 0.5, [0.0; 3]) };
        let mesh = ObjMesh::parse(&scaled).unwrap();
        let a = RigidBody::sample(&spec(Shape::Mesh(mesh)), 3.0, 1000.0, 1.0);
        let b = RigidBody::sample(&spec(Shape::Box { size: [15.0; 3] }), 3.0, 1000.0, 1.0);
        assert_eq!(a.offsets.len(), 125);
        assert_eq!(a.offsets, b.offsets);
        assert!((a.mass - b.mass).abs() < 1e-6 * b.mass);
    }
}
