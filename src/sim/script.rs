//! Scripted (kinematic) solids (`motion = "scripted"` in a `[[solid]]`): a solid that follows a
//! path whatever the water does. The water feels it as a moving boundary (its samples push the
//! fluid as a dynamic solid's do, and its contact impulses act as of a body of infinite mass);
//! the forces the water gives it are logged and not applied.
//!
//! The path is a constant motion (the solid's position and orientation carried on at its
//! velocity and angular velocity) or keyframes of time, position and orientation: positions by
//! a cubic Hermite spline through the keys whose tangents are the finite differences of the
//! neighbouring keys (Catmull–Rom for unequal times) and zero at the first and last, so that the
//! solid starts and stops smoothly and its velocity is continuous everywhere (C¹), before the
//! first key and after the last, where it holds still, included; orientations by spherical
//! linear interpolation between keys (a constant angular velocity within a segment).

use nalgebra::{UnitQuaternion, Vector3};

/// One key of a path: time \[s\] from the clip's start, centre \[px\], orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    pub time: f64,
    pub position: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

/// A scripted solid's path.
#[derive(Clone, Debug, PartialEq)]
pub enum Script {
    /// From `position` and `orientation` at time 0 on at `velocity` [px/s] and
    /// `angular_velocity` [rad/s].
    Constant {
        position: Vector3<f64>,
        orientation: UnitQuaternion<f64>,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    },
    /// Keys in increasing time (at least two).
    Keys(Vec<Key>),
}

/// A scripted solid's state at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub angular_velocity: Vector3<f64>,
}

impl Script {
    /// The pose at time `t` \[s\].
    pub fn pose(&self, t: f64) -> Pose {
        match self {
            Script::Constant { position, orientation, velocity, angular_velocity } => Pose {
                position: position + velocity * t,
                velocity: *velocity,
                acceleration: Vector3::zeros(),
                orientation: UnitQuaternion::from_scaled_axis(angular_velocity * t) * orientation,
                angular_velocity: *angular_velocity,
            },
            Script::Keys(keys) => keyed(keys, t),
        }
    }
}

/// The pose on keys at `t`.
fn keyed(keys: &[Key], t: f64) -> Pose {
    let (first, last) = (&keys[0], &keys[keys.len() - 1]);
    let still = |k: &Key| Pose {
        position: k.position,
        velocity: Vector3::zeros(),
        acceleration: Vector3::zeros(),
        orientation: k.orientation,
        angular_velocity: Vector3::zeros(),
    };
    if t <= first.time {
        return still(first);
    }
    if t >= last.time {
        return still(last);
    }
    let k = keys.windows(2).position(|w| t < w[1].time).expect("t lies before the last key");
    let (a, b) = (&keys[k], &keys[k + 1]);
    let span = b.time - a.time;
    let tangent = |i: usize| {
        if i == 0 || i + 1 == keys.len() {
            return Vector3::zeros();
        }
        (keys[i + 1].position - keys[i - 1].position) / (keys[i + 1].time - keys[i - 1].time)
    };
    let (ma, mb) = (tangent(k) * span, tangent(k + 1) * span);
    let u = (t - a.time) / span;
    let (u2, u3) = (u * u, u * u * u);
    // The cubic Hermite basis, its first and second derivatives in u.
    let h = [2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2];
    let dh = [6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u];
    let ddh = [12.0 * u - 6.0, 6.0 * u - 4.0, -12.0 * u + 6.0, 6.0 * u - 2.0];
    let combine = |w: [f64; 4]| a.position * w[0] + ma * w[1] + b.position * w[2] + mb * w[3];
    let turn = a.orientation.rotation_to(&b.orientation).scaled_axis();
    Pose {
        position: combine(h),
        velocity: combine(dh) / span,
        acceleration: combine(ddh) / (span * span),
        orientation: a.orientation.slerp(&b.orientation, u),
        angular_velocity: turn / span,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys() -> Script {
        let key = |time: f64, x: f64, y: f64, yaw: f64| Key {
            time,
            position: Vector3::new(x, y, 10.0),
            orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        };
        Script::Keys(vec![
            key(0.5, 0.0, 0.0, 0.0),
            key(1.0, 20.0, 5.0, 0.3),
            key(2.5, 30.0, 40.0, 1.0),
            key(3.0, 10.0, 40.0, 1.2),
        ])
    }

    /// The path passes through its keys and holds still before and after them.
    #[test]
    fn a_path_passes_through_its_keys() {
        let Script::Keys(k) = keys() else { unreachable!() };
        let s = keys();
        for key in &k[..k.len() - 1] {
            let p = s.pose(key.time);
            assert!((p.position - key.position).norm() < 1e-12, "{:?} at {}", p.position, key.time);
            assert!(p.orientation.angle_to(&key.orientation) < 1e-9);
        }
        assert_eq!(s.pose(0.0).position, k[0].position);
        assert_eq!(s.pose(9.0).position, k[3].position);
        assert_eq!(s.pose(9.0).velocity, Vector3::zeros());
    }

    /// The velocity and acceleration are the position's derivatives (central differences, the
    /// brute-force twin), and the velocity is continuous through every key.
    #[test]
    fn the_velocity_is_the_positions_derivative() {
        let s = keys();
        let e = 1e-6;
        for i in 1..250 {
            let t = 0.5 + 2.5 * f64::from(i) / 250.0;
            if [1.0, 2.5].iter().any(|k| (t - k).abs() < 2.0 * e) {
                continue;
            }
            let (lo, mid, hi) = (s.pose(t - e), s.pose(t), s.pose(t + e));
            let v = (hi.position - lo.position) / (2.0 * e);
            assert!((v - mid.velocity).norm() < 1e-4 * (1.0 + v.norm()), "t {t}: {v:?} against {:?}", mid.velocity);
            let a = (hi.velocity - lo.velocity) / (2.0 * e);
            assert!(
                (a - mid.acceleration).norm() < 1e-3 * (1.0 + a.norm()),
                "t {t}: {a:?} against {:?}",
                mid.acceleration
            );
            let w = lo.orientation.rotation_to(&hi.orientation).scaled_axis() / (2.0 * e);
            assert!((w - mid.angular_velocity).norm() < 1e-5, "t {t}: {w:?} against {:?}", mid.angular_velocity);
        }
        // Through every key, the first and last (where the solid starts and stops) included.
        for key in [0.5, 1.0, 2.5, 3.0] {
            let (before, after) = (s.pose(key - 1e-9), s.pose(key + 1e-9));
            assert!((before.velocity - after.velocity).norm() < 1e-5, "at {key}: {before:?} {after:?}");
        }
    }

    /// A constant script carries the solid on at its velocity and turns it at its angular velocity.
    #[test]
    fn a_constant_script_moves_on_at_its_velocity() {
        let s = Script::Constant {
            position: Vector3::new(1.0, 2.0, 3.0),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::new(10.0, 0.0, -1.0),
            angular_velocity: Vector3::new(0.0, 0.0, 0.5),
        };
        let p = s.pose(2.0);
        assert!((p.position - Vector3::new(21.0, 2.0, 1.0)).norm() < 1e-12);
        assert!((p.orientation.angle() - 1.0).abs() < 1e-12);
    }
}
