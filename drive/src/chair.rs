//! The wheelchair as a unicycle: constant forward speed ν, angular velocity ω from the
//! controller, the camera rigidly mounted `l` ahead of the wheel axle.
//!
//! Same frame as the synth corridor: X right, Z along the corridor. Heading ψ is the angle to the
//! corridor axis, positive = turned **left** (counter-clockwise seen from above), so the chair's
//! forward direction is (−sin ψ, cos ψ) in (x, z), and a clockwise-positive ω (the paper's
//! convention, [`corridor_core::control::OmegaCw`]) turns it by dψ/dt = −ω.

use corridor_core::control::OmegaCw;
use corridor_synth::Pose;

/// Where the wheel axle's midpoint is and where the chair points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChairState {
    pub x_m: f64,
    pub z_m: f64,
    pub heading_rad: f64,
}

/// How the camera sits on the chair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// Distance of the camera ahead of the wheel axle, m (the control law's l).
    pub ahead_m: f64,
    pub height_m: f64,
    pub pitch_rad: f64,
    pub hfov_rad: f64,
}

impl ChairState {
    /// Advance by `dt` at speed `v` and angular velocity `omega`, integrating the unicycle
    /// exactly for a constant ω over the step (an arc, or a straight line when ω = 0).
    pub fn step(&self, v_m_s: f64, omega: OmegaCw, dt: f64) -> ChairState {
        let w_ccw = -omega.0;
        let h0 = self.heading_rad;
        let h1 = h0 + w_ccw * dt;
        let (dx, dz) = if w_ccw.abs() < 1e-12 {
            (-v_m_s * dt * h0.sin(), v_m_s * dt * h0.cos())
        } else {
            // ∫ (−sin ψ, cos ψ) v dt with ψ = ψ0 + w t.
            let r = v_m_s / w_ccw;
            (r * (h1.cos() - h0.cos()), r * (h1.sin() - h0.sin()))
        };
        ChairState { x_m: self.x_m + dx, z_m: self.z_m + dz, heading_rad: h1 }
    }

    /// The camera's pose for the synth renderer.
    pub fn camera_pose(&self, m: &Mount) -> Pose {
        let (s, c) = self.heading_rad.sin_cos();
        Pose {
            x_m: self.x_m - m.ahead_m * s,
            z_m: self.z_m + m.ahead_m * c,
            height_m: m.height_m,
            yaw_rad: self.heading_rad,
            pitch_rad: m.pitch_rad,
            roll_rad: 0.0,
            hfov_rad: m.hfov_rad,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_ahead_and_a_quarter_circle() {
        let s = ChairState { x_m: 0.0, z_m: 0.0, heading_rad: 0.0 };
        let a = s.step(0.2, OmegaCw(0.0), 10.0);
        assert!((a.z_m - 2.0).abs() < 1e-12 && a.x_m.abs() < 1e-12);
        // Turning right (ω > 0) at 0.1 rad/s for π/2 / 0.1 s: a quarter circle of radius 2 m
        // ending 2 m ahead and 2 m to the right, heading −π/2.
        let t = std::f64::consts::FRAC_PI_2 / 0.1;
        let b = s.step(0.2, OmegaCw(0.1), t);
        assert!((b.x_m - 2.0).abs() < 1e-9 && (b.z_m - 2.0).abs() < 1e-9, "{b:?}");
        assert!((b.heading_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Many small steps agree with one exact arc.
        let mut c = s;
        for _ in 0..1000 {
            c = c.step(0.2, OmegaCw(0.1), t / 1000.0);
        }
        assert!((c.x_m - b.x_m).abs() < 1e-9 && (c.z_m - b.z_m).abs() < 1e-9);
    }

    #[test]
    fn the_camera_sits_ahead_of_the_axle_along_the_heading() {
        let m = Mount { ahead_m: 0.4, height_m: 0.5, pitch_rad: 0.0, hfov_rad: 1.0 };
        let s = ChairState { x_m: 0.1, z_m: 3.0, heading_rad: std::f64::consts::FRAC_PI_2 };
        let p = s.camera_pose(&m);
        // Turned 90° left: "ahead" is −x.
        assert!((p.x_m - (0.1 - 0.4)).abs() < 1e-12 && (p.z_m - 3.0).abs() < 1e-12);
        assert_eq!(p.yaw_rad, s.heading_rad);
    }
}
