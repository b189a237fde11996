//! Rigid solids (paper §5.2): a `[[solid]]` is sampled into particles at the fluid's spacing
//! 2R; its rigid state is the centroid x_o (eq. 13), velocity v_o, orientation quaternion and
//! angular velocity ω, with the inertia tensor from the samples, I = m_s Σ (|q|²E − q qᵀ) (the
//! tensor form of eq. 14, whose printed qᵀq is its trace). The samples are re-placed rigidly
//! from x_o, the orientation and their stored offsets every step, so the shape is kept exactly.
//!
//! Coupling follows Akinci et al. (2012): each sample b is a boundary particle with a
//! fluid-equivalent mass ψ_b; it adds ψ_b·W to the density of the fluid around it and pushes
//! fluid particle i with the mirrored pressure, −2·ψ_b·pᵢ/ρᵢ²·∇W_ib, and the fluid pushes back
//! on b with the opposite force, so momentum is conserved. On top of that pressure coupling,
//! a fluid particle closer than 2R to a sample and moving into it gets the paper's contact
//! impulse (eq. 15–17, [`RigidBody::contact`]), which keeps it out of the solid. Akinci's ψ_b = ρ₀/Σ_k W_bk is made
//! for a single layer of boundary samples; a solid sampled full at the fluid's spacing continues
//! the fluid's rest lattice, so ψ_b is the fluid particle's mass (with Akinci's ψ, which doubles
//! on the surface layer, a box of density 0.5 floated only 0.375 submerged: measured). The paper's contact
//! impulses (eq. 15–17) are not used: carried by contacts alone, pressure does not reach the
//! solid, and Archimedes' buoyancy needs it.

use anyhow::{Result, bail};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::scene::{Solid, SolidShape};

/// Whether a body-frame point lies inside a shape.
type Inside = Box<dyn Fn(&Vector3<f64>) -> bool>;

/// One rigid solid.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub name: String,
    /// Sample offsets from the centroid in the body frame [px].
    pub offsets: Vec<Vector3<f64>>,
    /// Fluid-equivalent mass ψ_b per sample.
    pub psi: Vec<f32>,
    /// Total mass (density × volume of the shape).
    pub mass: f64,
    pub inertia_body: Matrix3<f64>,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub angular_velocity: Vector3<f64>,
    /// Force and torque of the last step (gravity included).
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl RigidBody {
    /// Samples `solid` at `spacing` [px] in a fluid of rest density ρ₀ whose particles weigh
    /// `fluid_mass`.
    pub fn sample(solid: &Solid, spacing: f64, rest_density: f64, fluid_mass: f32) -> Result<Self> {
        let (extent, volume, inside): (Vector3<f64>, f64, Inside) = match solid.shape {
            SolidShape::Box => {
                let s = Vector3::from(solid.size.unwrap_or([0.0; 3]));
                (s / 2.0, s.x * s.y * s.z, Box::new(move |p: &Vector3<f64>| (0..3).all(|k| p[k].abs() <= s[k] / 2.0)))
            }
            SolidShape::Sphere => {
                let r = solid.radius.unwrap_or(0.0);
                (
                    Vector3::repeat(r),
                    4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
                    Box::new(move |p: &Vector3<f64>| p.norm() <= r),
                )
            }
            SolidShape::Mesh => {
                bail!("solid `{}`: mesh solids are not sampled yet (use a box or a sphere)", solid.name)
            }
        };
        // A lattice centred on the shape's centre.
        let n = extent.map(|e| ((2.0 * e / spacing).floor() as i64).max(1));
        let mut offsets = Vec::new();
        for k in 0..n.z {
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
        let mass = solid.relative_density * rest_density * volume.max(spacing.powi(3));
        let m = mass / offsets.len() as f64;
        let inertia_body = offsets
            .iter()
            .fold(Matrix3::zeros(), |acc, q| acc + m * (Matrix3::identity() * q.norm_squared() - q * q.transpose()));
        let psi = vec![fluid_mass; offsets.len()];
        let [roll, pitch, yaw] = solid.orientation_deg.map(f64::to_radians);
        Ok(Self {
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
        })
    }

    /// Sample positions in the world.
    pub fn points(&self) -> Vec<[f32; 3]> {
        self.offsets.iter().map(|q| (self.position + self.orientation * q).map(|v| v as f32).into()).collect()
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
    /// the impulse P = K⁻¹ v_i with K = (1/m_f + 1/M)·E − [r]× I⁻¹ [r]× — the physically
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
        let v_r = v_f - (self.velocity + self.angular_velocity.cross(&r));
        let vn = v_r.dot(&n);
        if vn >= 0.0 {
            return None;
        }
        let v_i = beta * (v_r - vn * n) - v_r;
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
    pub fn integrate(&mut self, force: Vector3<f64>, torque: Vector3<f64>, dt: f64) {
        (self.force, self.torque) = (force, torque);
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
