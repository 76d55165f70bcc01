//! Mecanum kinematics and odometry (ros2_control `mecanum_drive_controller` conventions).
//!
//! REP-103 body frame: x forward, y left, yaw counter-clockwise. Wheel order everywhere:
//! front-left, front-right, rear-left, rear-right; a positive wheel speed drives the car
//! forward. With wheel radius `r` and `k = lx + ly` (half wheelbase + half track):
//!
//! ```text
//!  inverse                                   forward
//!  w_fl = (vx - vy - k wz) / r               vx = r/4     ( w_fl + w_fr + w_rl + w_rr)
//!  w_fr = (vx + vy + k wz) / r               vy = r/4     (-w_fl + w_fr + w_rl - w_rr)
//!  w_rl = (vx + vy - k wz) / r               wz = r/(4k)  (-w_fl + w_fr - w_rl + w_rr)
//!  w_rr = (vx - vy + k wz) / r
//! ```
//!
//! The forward map is the pseudo-inverse of the inverse map, so `forward(inverse(t)) == t`.

use crate::config::CarConfig;
use nalgebra::{Matrix3x4, Matrix4x3, Vector3, Vector4};

/// Body twist (vx m/s, vy m/s, wz rad/s).
pub type Twist = Vector3<f64>;
/// Wheel speeds, rad/s, order FL, FR, RL, RR.
pub type WheelSpeeds = Vector4<f64>;

/// Inverse and forward kinematics of a four-wheel Mecanum base.
#[derive(Debug, Clone, PartialEq)]
pub struct Mecanum {
    inverse: Matrix4x3<f64>,
    forward: Matrix3x4<f64>,
    max_wheel: f64,
}

impl Mecanum {
    /// From radius, wheelbase (x) and track (y), metres; `max_wheel` rad/s.
    pub fn new(wheel_radius: f64, separation_x: f64, separation_y: f64, max_wheel: f64) -> Self {
        let r = wheel_radius;
        let k = separation_x / 2.0 + separation_y / 2.0;
        #[rustfmt::skip]
        let inverse = Matrix4x3::new(
            1.0 / r, -1.0 / r, -k / r,
            1.0 / r,  1.0 / r,  k / r,
            1.0 / r,  1.0 / r, -k / r,
            1.0 / r, -1.0 / r,  k / r,
        );
        #[rustfmt::skip]
        let forward = Matrix3x4::new(
             r / 4.0,        r / 4.0,       r / 4.0,        r / 4.0,
            -r / 4.0,        r / 4.0,       r / 4.0,       -r / 4.0,
            -r / (4.0 * k),  r / (4.0 * k), -r / (4.0 * k), r / (4.0 * k),
        );
        Self {
            inverse,
            forward,
            max_wheel,
        }
    }

    pub fn from_config(cfg: &CarConfig) -> Self {
        let g = &cfg.geometry;
        Self::new(
            g.wheel_radius_m,
            g.wheel_separation_x_m,
            g.wheel_separation_y_m,
            cfg.limits.max_wheel_rad_s,
        )
    }

    /// Body twist → wheel speeds (no limits applied).
    pub fn inverse(&self, twist: &Twist) -> WheelSpeeds {
        self.inverse * twist
    }

    /// Wheel speeds → body twist.
    pub fn forward(&self, wheels: &WheelSpeeds) -> Twist {
        self.forward * wheels
    }

    /// Scale all four wheels together so none exceeds the wheel-speed limit: the direction of
    /// motion is kept, only its magnitude shrinks. Returns the speeds and whether it scaled.
    pub fn saturate(&self, wheels: &WheelSpeeds) -> (WheelSpeeds, bool) {
        let peak = wheels.amax();
        if peak > self.max_wheel {
            (wheels * (self.max_wheel / peak), true)
        } else {
            (*wheels, false)
        }
    }

    pub fn max_wheel(&self) -> f64 {
        self.max_wheel
    }
}

/// Clamp a body twist to the per-axis limits, scaling the whole vector so its direction is kept
/// (a diagonal command stays diagonal). Non-finite components become zero.
pub fn clamp_twist(twist: &Twist, cfg: &CarConfig) -> (Twist, bool) {
    let l = &cfg.limits;
    let t = twist.map(|v| if v.is_finite() { v } else { 0.0 });
    let limits = [l.max_vx_m_s, l.max_vy_m_s, l.max_wz_rad_s];
    let mut scale = 1.0f64;
    for i in 0..3 {
        if t[i].abs() > limits[i] {
            scale = scale.min(limits[i] / t[i].abs());
        }
    }
    (t * scale, scale < 1.0 || t != *twist)
}

/// Planar pose in the odometry frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    /// rad, wrapped to (-π, π].
    pub yaw: f64,
}

/// Wrap an angle to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut w = a.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

impl Pose2 {
    /// Integrate a body twist held constant for `dt` seconds, exactly on SE(2) (the car moves
    /// along a circular arc), which keeps odometry drift-free under pure rotation + translation.
    pub fn integrate(&mut self, twist: &Twist, dt: f64) {
        let (vx, vy, wz) = (twist[0], twist[1], twist[2]);
        let dtheta = wz * dt;
        // Body-frame displacement: V(dtheta) * v * dt, with the usual series near zero.
        let (a, b) = if dtheta.abs() < 1e-9 {
            (1.0 - dtheta * dtheta / 6.0, dtheta / 2.0)
        } else {
            (dtheta.sin() / dtheta, (1.0 - dtheta.cos()) / dtheta)
        };
        let dx_body = (a * vx - b * vy) * dt;
        let dy_body = (b * vx + a * vy) * dt;
        let (s, c) = self.yaw.sin_cos();
        self.x += c * dx_body - s * dy_body;
        self.y += s * dx_body + c * dy_body;
        self.yaw = wrap_angle(self.yaw + dtheta);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn kin() -> Mecanum {
        // r = 0.05, lx = 0.1, ly = 0.15 -> k = 0.25
        Mecanum::new(0.05, 0.2, 0.3, 100.0)
    }

    #[test]
    fn pure_forward_spins_all_wheels_equally() {
        let w = kin().inverse(&Twist::new(0.5, 0.0, 0.0));
        assert!(
            (w - WheelSpeeds::new(10.0, 10.0, 10.0, 10.0)).amax() < 1e-12,
            "{w}"
        );
    }

    #[test]
    fn pure_strafe_left_uses_the_x_pattern() {
        // Strafing left: front-left and rear-right backwards, the other two forwards.
        let w = kin().inverse(&Twist::new(0.0, 0.5, 0.0));
        assert!(
            (w - WheelSpeeds::new(-10.0, 10.0, 10.0, -10.0)).amax() < 1e-12,
            "{w}"
        );
    }

    #[test]
    fn pure_ccw_rotation_spins_left_back_right_forward() {
        // wz = 1 rad/s, k = 0.25, r = 0.05 -> 5 rad/s per wheel.
        let w = kin().inverse(&Twist::new(0.0, 0.0, 1.0));
        assert!(
            (w - WheelSpeeds::new(-5.0, 5.0, -5.0, 5.0)).amax() < 1e-12,
            "{w}"
        );
    }

    #[test]
    fn forward_of_known_wheel_speeds() {
        let t = kin().forward(&WheelSpeeds::new(-5.0, 5.0, -5.0, 5.0));
        assert!((t - Twist::new(0.0, 0.0, 1.0)).amax() < 1e-12);
        let t = kin().forward(&WheelSpeeds::new(-10.0, 10.0, 10.0, -10.0));
        assert!((t - Twist::new(0.0, 0.5, 0.0)).amax() < 1e-12);
    }

    proptest! {
        #[test]
        fn forward_after_inverse_is_identity(vx in -2.0f64..2.0, vy in -2.0f64..2.0, wz in -5.0f64..5.0,
                                             r in 0.02f64..0.2, sx in 0.1f64..1.0, sy in 0.1f64..1.0) {
            let k = Mecanum::new(r, sx, sy, 1e9);
            let t = Twist::new(vx, vy, wz);
            let back = k.forward(&k.inverse(&t));
            prop_assert!((back - t).amax() < 1e-9, "{} vs {}", back, t);
        }

        #[test]
        fn saturation_keeps_direction(vx in -2.0f64..2.0, vy in -2.0f64..2.0, wz in -5.0f64..5.0) {
            let k = Mecanum::new(0.05, 0.2, 0.3, 10.0);
            let t = Twist::new(vx, vy, wz);
            let (w, _) = k.saturate(&k.inverse(&t));
            prop_assert!(w.amax() <= 10.0 + 1e-9);
            let got = k.forward(&w);
            // Parallel and same orientation: got = s * t with 0 < s <= 1.
            if t.norm() > 1e-6 {
                let s = got.dot(&t) / t.norm_squared();
                prop_assert!(s > 0.0 && s <= 1.0 + 1e-9);
                prop_assert!((got - t * s).amax() < 1e-9);
            }
        }
    }

    #[test]
    fn clamp_twist_scales_all_axes_together() {
        let cfg = CarConfig::embedded_default();
        let (t, clamped) = clamp_twist(&Twist::new(1.0, 0.5, 0.0), &cfg); // max 0.5 m/s per axis
        assert!(clamped);
        assert!((t - Twist::new(0.5, 0.25, 0.0)).amax() < 1e-12, "{t}");
        let (t, clamped) = clamp_twist(&Twist::new(f64::NAN, 0.1, 0.0), &cfg);
        assert!(clamped && t == Twist::new(0.0, 0.1, 0.0));
    }

    #[test]
    fn integrate_circle_returns_home() {
        let mut p = Pose2::default();
        // One full circle at 1 rad/s in 1000 steps.
        let dt = 2.0 * std::f64::consts::PI / 1000.0;
        for _ in 0..1000 {
            p.integrate(&Twist::new(0.5, 0.0, 1.0), dt);
        }
        assert!(
            p.x.abs() < 1e-9 && p.y.abs() < 1e-9 && p.yaw.abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn integrate_straight_in_heading() {
        let mut p = Pose2 {
            x: 0.0,
            y: 0.0,
            yaw: std::f64::consts::FRAC_PI_2,
        };
        p.integrate(&Twist::new(1.0, 0.0, 0.0), 2.0);
        assert!((p.x).abs() < 1e-12 && (p.y - 2.0).abs() < 1e-12);
        p.integrate(&Twist::new(0.0, 1.0, 0.0), 1.0); // left of +y heading is -x
        assert!((p.x + 1.0).abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
    }
}
