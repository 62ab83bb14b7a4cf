//! Barrel distortion: Fitzgibbon's one-parameter division model (CVPR 2001), chosen because both
//! directions have a closed form — the renderer needs distorted pixel → ray for every pixel, the
//! ground truth needs ray → distorted pixel for the vanishing point and the median line.
//!
//! In normalised image coordinates (x = (u − c_x)/f_x, y = (v − c_y)/f_y) a distorted point
//! (x_d, y_d) at radius r_d images the pinhole point
//!
//! ```text
//!   (x_u, y_u) = (x_d, y_d) / (1 + k·r_d²)        k < 0: barrel, k = 0: pinhole
//! ```
//!
//! and conversely, for a pinhole point at radius r_u, r_d solves k·r_u·r_d² − r_d + r_u = 0:
//! r_d = (1 − √(1 − 4·k·r_u²)) / (2·k·r_u), which for k < 0 is defined for every r_u and tends to
//! 1/√(−k) as r_u → ∞ (the whole forward half-space maps into a disc of that radius).

/// The division-model coefficient of one image. `k` ≤ 0 (barrel or none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lens {
    pub k: f64,
}

impl Lens {
    pub const PINHOLE: Lens = Lens { k: 0.0 };

    pub fn is_pinhole(&self) -> bool {
        self.k == 0.0
    }

    /// Pinhole (undistorted) normalised point seen at the distorted normalised point.
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        if self.k == 0.0 {
            return (xd, yd);
        }
        let s = 1.0 + self.k * (xd * xd + yd * yd);
        // Past the disc of radius 1/√(−k) no ray maps here; clamp to a far but finite point.
        let s = s.max(1e-6);
        (xd / s, yd / s)
    }

    /// Distorted normalised point where the pinhole point (x_u, y_u) appears.
    pub fn distort(&self, xu: f64, yu: f64) -> (f64, f64) {
        let ru = xu.hypot(yu);
        if self.k == 0.0 || ru == 0.0 {
            return (xu, yu);
        }
        let k = self.k;
        // The root of k·r_u·r_d² − r_d + r_u = 0 that tends to r_u as k → 0, written to avoid
        // cancellation: r_d = 2·r_u / (1 + √(1 − 4·k·r_u²)).
        let rd = 2.0 * ru / (1.0 + (1.0 - 4.0 * k * ru * ru).max(0.0).sqrt());
        (xu * rd / ru, yu * rd / ru)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distort_inverts_undistort() {
        for k in [0.0, -0.02, -0.08, -0.15] {
            let lens = Lens { k };
            for (x, y) in [(0.3, -0.2), (-0.8, 0.6), (1.0, 0.75), (0.0, 0.4)] {
                let (xu, yu) = lens.undistort(x, y);
                let (xd, yd) = lens.distort(xu, yu);
                assert!((xd - x).abs() < 1e-12 && (yd - y).abs() < 1e-12, "k {k}: {x},{y} → {xd},{yd}");
            }
        }
    }

    /// Barrel: a pinhole point moves towards the centre by the factor 1 + k·r_d² of the model,
    /// checked on a hand-solved case. With k = −0.1 and r_u = 1: 0.1·r_d² + r_d − 1 = 0 ⇒
    /// r_d = (−1 + √1.4)/0.2 = 0.916079783…
    #[test]
    fn barrel_pulls_points_inwards_by_the_hand_solved_radius() {
        let lens = Lens { k: -0.1 };
        let (xd, yd) = lens.distort(0.6, 0.8);
        let rd = xd.hypot(yd);
        assert!((rd - (-1.0 + 1.4f64.sqrt()) / 0.2).abs() < 1e-12, "{rd}");
        // Direction is kept (radial model).
        assert!((xd / yd - 0.75).abs() < 1e-12);
        // Infinity maps to the disc edge 1/√(−k).
        let (xd, _) = lens.distort(1e9, 0.0);
        assert!((xd - 10f64.sqrt()).abs() < 1e-3, "{xd}");
    }
}
