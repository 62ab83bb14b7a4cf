//! The image-based control law of the paper (eq. 1–4, after Pasteau et al. 2016) and its
//! deep-feature simplification (eq. 9).
//!
//! Signs: the law's natural output ω_ccw is positive for a left (counter-clockwise) turn; the
//! paper — and every file this tool writes — reports ω positive = clockwise, so the label is
//! [`OmegaCw`] = −ω_ccw. A VP right of centre (x_v > 0) gives ω > 0, ω ≈ λ·x_v.

use crate::camera::{Camera, ImageSize, Pixel};
use crate::geometry::{GeometryError, MedianLine};
use serde::Serialize;

/// Angular velocity in rad/s, **clockwise-positive** (turn right > 0), the paper's convention.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize)]
pub struct OmegaCw(pub f64);

/// The visual features e = (x_v, θ_v) plus y_v and ρ, in the profile's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Features {
    pub x_v: f64,
    pub y_v: f64,
    pub theta_v: f64,
    pub rho: f64,
}

/// Which inverse of the 2×1 interaction matrix J_ω turns the error into ω.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// Moore–Penrose pseudo-inverse, −J_ω⁺F = −(J_ω·F)/(J_ω·J_ω): the law itself (eq. 4).
    #[default]
    Pinv,
    /// Transpose, −J_ωᵀF: the paper's expanded eq. 8 (no normalisation).
    Transpose,
}

impl Form {
    pub fn as_str(self) -> &'static str {
        match self {
            Form::Pinv => "pinv",
            Form::Transpose => "transpose",
        }
    }
}

/// Constants of the law. Defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gains {
    /// λ, the error gain.
    pub lambda: f64,
    /// h: camera height above the floor (m).
    pub h: f64,
    /// l: camera position ahead of the wheel axle (m); l > 0 also corrects lateral offset.
    pub l: f64,
    /// w: lateral camera offset (m).
    pub w: f64,
    /// ν*: forward speed (m/s).
    pub v_star: f64,
}

impl Gains {
    pub const PAPER: Gains = Gains { lambda: 100.0, h: 0.5, l: 0.0, w: 0.0, v_star: 0.2 };
}

/// A complete labeling recipe: units, form, constants, and whether the VP must lie in the frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelProfile {
    pub name: String,
    pub units: Units,
    pub form: Form,
    pub gains: Gains,
    /// The paper labels only images whose VP is inside the frame; the rest are "unreliable".
    pub require_vp_inside: bool,
}

/// Units of the features.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// 224×224 resize, 1 m = 5675 px (the authors' released labels).
    Paper,
    /// Normalized image coordinates from intrinsics.
    Normalized,
}

/// λ in normalized units that matches the paper's λ = 100 in paper units (DESIGN §2).
pub const NORMALIZED_LAMBDA: f64 = 2.2;

impl LabelProfile {
    /// The default: reproduces the paper's labels.
    pub fn paper() -> Self {
        LabelProfile {
            name: "paper".into(),
            units: Units::Paper,
            form: Form::Pinv,
            gains: Gains::PAPER,
            require_vp_inside: true,
        }
    }

    /// Normalized coordinates (needs intrinsics per image), λ = 2.2, VP may lie outside.
    pub fn normalized() -> Self {
        LabelProfile {
            name: "normalized".into(),
            units: Units::Normalized,
            form: Form::Pinv,
            gains: Gains { lambda: NORMALIZED_LAMBDA, ..Gains::PAPER },
            require_vp_inside: false,
        }
    }

    pub fn for_units(units: Units) -> Self {
        match units {
            Units::Paper => Self::paper(),
            Units::Normalized => Self::normalized(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("non-finite feature value")]
    NonFinite,
    #[error(
        "the vanishing point ({u:.2}, {v:.2}) lies outside the {width}x{height} frame (the profile requires it inside; mark the image unreliable)"
    )]
    VpOutsideFrame { u: f64, v: f64, width: u32, height: u32 },
    #[error("profile `normalized` needs intrinsics (fx, fy, cx, cy) for this image")]
    MissingIntrinsics,
    #[error(transparent)]
    Geometry(#[from] GeometryError),
}

/// Features from a VP and a second median-line point, in pixels.
pub fn features_from_pixels(
    vp: Pixel,
    median: Pixel,
    size: ImageSize,
    camera: &Camera,
) -> Result<Features, ControlError> {
    if !vp.is_finite() || !median.is_finite() {
        return Err(ControlError::NonFinite);
    }
    let v = camera.to_feature(vp, size);
    let b = camera.to_feature(median, size);
    let line = MedianLine::through(v, b)?;
    Ok(Features { x_v: v.x, y_v: v.y, theta_v: line.theta, rho: line.rho })
}

/// J_ω = [1 + x_v², −λ_θ l cos θ + λ_θ w ρ + ρ sin θ]ᵀ with λ_θ = cos θ / h (eq. 2).
pub fn jacobian_omega(f: &Features, g: &Gains) -> [f64; 2] {
    let lambda_theta = f.theta_v.cos() / g.h;
    [1.0 + f.x_v * f.x_v, -lambda_theta * g.l * f.theta_v.cos() + lambda_theta * g.w * f.rho + f.rho * f.theta_v.sin()]
}

/// J_v = [0, −λ_θ ρ]ᵀ (eq. 3).
pub fn jacobian_v(f: &Features, g: &Gains) -> [f64; 2] {
    [0.0, -(f.theta_v.cos() / g.h) * f.rho]
}

/// ω (clockwise-positive) from the features: ω_ccw = −J_ω⁺F with F = λe + J_v ν* (eq. 4).
pub fn omega(f: &Features, g: &Gains, form: Form) -> Result<OmegaCw, ControlError> {
    if ![f.x_v, f.y_v, f.theta_v, f.rho].iter().all(|v| v.is_finite()) {
        return Err(ControlError::NonFinite);
    }
    let j = jacobian_omega(f, g);
    let jv = jacobian_v(f, g);
    let big_f = [g.lambda * f.x_v + jv[0] * g.v_star, g.lambda * f.theta_v + jv[1] * g.v_star];
    let jf = j[0] * big_f[0] + j[1] * big_f[1];
    let omega_ccw = match form {
        // J_ω·J_ω ≥ 1 since its first entry is 1 + x_v²: never singular.
        Form::Pinv => -jf / (j[0] * j[0] + j[1] * j[1]),
        Form::Transpose => -jf,
    };
    let w = -omega_ccw;
    if w.is_finite() { Ok(OmegaCw(w)) } else { Err(ControlError::NonFinite) }
}

/// Label one image from pixel marks under a profile: features, the frame check, then ω.
pub fn label_pixels(
    vp: Pixel,
    median: Pixel,
    size: ImageSize,
    intrinsics: Option<crate::camera::Intrinsics>,
    profile: &LabelProfile,
) -> Result<(Features, OmegaCw), ControlError> {
    if !vp.is_finite() || !median.is_finite() {
        return Err(ControlError::NonFinite);
    }
    if profile.require_vp_inside && !size.contains(vp) {
        return Err(ControlError::VpOutsideFrame { u: vp.u, v: vp.v, width: size.width, height: size.height });
    }
    let camera = match profile.units {
        Units::Paper => Camera::PaperUnits,
        Units::Normalized => Camera::Normalized(intrinsics.ok_or(ControlError::MissingIntrinsics)?),
    };
    let f = features_from_pixels(vp, median, size, &camera)?;
    Ok((f, omega(&f, &profile.gains, profile.form)?))
}

/// The deep feature's law (eq. 9, our sign): dropping the θ terms, ω = λ(x_v + x_v³).
pub fn deep_feature_omega(x_v: f64, lambda: f64) -> OmegaCw {
    OmegaCw(lambda * (x_v + x_v * x_v * x_v))
}

/// Invert eq. 9 by Cardano's formula: x³ + x − t = 0, t = ω/λ, has one real root (its
/// discriminant is negative), x = ∛(q + √(q² + 1/27)) + ∛(q − √(q² + 1/27)), q = t/2.
///
/// Written so that no intermediate overflows or cancels, for every finite ω and non-zero λ
/// (`corridor deep-feature --omega 1e157` used to square q into infinity and print NaN):
/// - the two cube roots a and b = −1/(3a) (their product is −p/3) are summed as
///   x = (a³ + b³)/(a² − ab + b²) = t / (a² + 1/3 + 1/(9a²)): no difference of nearly equal
///   numbers, so a tiny t keeps its relative precision (x ≈ t);
/// - for |t| ≥ 1 the cubic is solved for y = x/c, c = |t|^(1/3): y³ + εy = 1 with ε = 1/c² ≤ 1,
///   whose terms all stay near 1; c comes from ∛|ω| / ∛|λ| when ω/λ itself overflows (x is
///   still finite: at most ~1e211);
/// - one Newton step on the (scaled) cubic polishes the last bits.
///
/// Returns NaN only for NaN input; ω = 0 gives 0.
pub fn deep_feature_x_v(omega: OmegaCw, lambda: f64) -> f64 {
    let w = omega.0;
    if w == 0.0 {
        return 0.0;
    }
    let t = (w / lambda).abs();
    let c = if t.is_finite() { t.cbrt() } else { w.abs().cbrt() / lambda.abs().cbrt() };
    let x = if c < 1.0 {
        let q = t / 2.0;
        let a2 = (q + (q * q + 1.0 / 27.0).sqrt()).cbrt().powi(2);
        let x = t / (a2 + 1.0 / 3.0 + 1.0 / (9.0 * a2));
        x - (x * x * x + x - t) / (3.0 * x * x + 1.0)
    } else {
        // c² may overflow (c > 1e154): ε is then 0 and y = 1, the asymptote x = c.
        let e = 1.0 / (c * c);
        let a2 = (0.5 + (0.25 + e * e * e / 27.0).sqrt()).cbrt().powi(2);
        let y = 1.0 / (a2 + e / 3.0 + e * e / (9.0 * a2));
        let y = y - (y * y * y + e * y - 1.0) / (3.0 * y * y + e);
        c * y
    };
    if (w < 0.0) != (lambda < 0.0) { -x } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ImageSize;

    /// VP, median point, size, x_v, θ_v, ω(pinv), ω(transpose).
    type Example = ([f64; 2], [f64; 2], [u32; 2], f64, f64, f64, f64);

    /// DESIGN §2's worked examples.
    const EXAMPLES: [Example; 4] = [
        ([150.0, 100.0], [60.0, 224.0], [224, 224], 0.006696, 0.627837, 0.823595, 0.823674),
        ([70.0, 110.0], [70.0, 224.0], [224, 224], -0.007401, 0.0, -0.740048, -0.740129),
        ([220.0, 105.0], [180.0, 224.0], [224, 224], 0.019031, 0.324269, 2.084474, 2.086050),
        ([450.0, 200.0], [120.0, 480.0], [640, 480], 0.008018, 0.723865, 0.985231, 0.985364),
    ];

    fn feats(vp: [f64; 2], m: [f64; 2], s: [u32; 2]) -> Features {
        features_from_pixels(
            Pixel::new(vp[0], vp[1]),
            Pixel::new(m[0], m[1]),
            ImageSize::new(s[0], s[1]),
            &Camera::PaperUnits,
        )
        .unwrap()
    }

    #[test]
    fn worked_examples_of_design_section_2() {
        for (vp, m, s, x_v, theta, w_pinv, w_t) in EXAMPLES {
            let f = feats(vp, m, s);
            assert!((f.x_v - x_v).abs() < 1e-6, "x_v {} vs {x_v}", f.x_v);
            assert!((f.theta_v - theta).abs() < 1e-6, "θ {} vs {theta}", f.theta_v);
            let p = omega(&f, &Gains::PAPER, Form::Pinv).unwrap().0;
            let t = omega(&f, &Gains::PAPER, Form::Transpose).unwrap().0;
            assert!((p - w_pinv).abs() < 1e-6, "pinv {p} vs {w_pinv}");
            assert!((t - w_t).abs() < 1e-6, "transpose {t} vs {w_t}");
        }
    }

    /// The paper's expanded eq. 8 for ω_ccw: −λx − λx³ − ρλθ sinθ + ρ²/h sinθ cosθ ν*.
    fn eq8_ccw(f: &Features, g: &Gains) -> f64 {
        let (x, t, r) = (f.x_v, f.theta_v, f.rho);
        -g.lambda * x - g.lambda * x.powi(3) - r * g.lambda * t * t.sin() + r * r / g.h * t.sin() * t.cos() * g.v_star
    }

    #[test]
    fn transpose_form_equals_expanded_eq8() {
        for (vp, m, s, ..) in EXAMPLES {
            let f = feats(vp, m, s);
            let t = omega(&f, &Gains::PAPER, Form::Transpose).unwrap().0;
            assert!((t - (-eq8_ccw(&f, &Gains::PAPER))).abs() < 1e-12);
        }
        // Also away from the paper's operating point, in normalized-sized features.
        let f = Features { x_v: 0.4, y_v: -0.1, theta_v: -1.1, rho: 0.3 };
        let g = Gains { lambda: 2.2, ..Gains::PAPER };
        assert!((omega(&f, &g, Form::Transpose).unwrap().0 + eq8_ccw(&f, &g)).abs() < 1e-12);
    }

    #[test]
    fn pinv_and_transpose_agree_in_paper_units_to_a_tenth_of_a_percent() {
        for (vp, m, s, ..) in EXAMPLES {
            let f = feats(vp, m, s);
            let p = omega(&f, &Gains::PAPER, Form::Pinv).unwrap().0;
            let t = omega(&f, &Gains::PAPER, Form::Transpose).unwrap().0;
            assert!(((p - t) / t).abs() < 1e-3);
        }
    }

    /// J_ω's x-row is ∂ẋ_v/∂ω_ccw. A corridor direction at angle ψ right of the optical axis
    /// projects to x_v = tan ψ; a left (counter-clockwise) turn by dψ makes it tan(ψ + dψ). The
    /// finite difference of that projection must equal 1 + x_v².
    #[test]
    fn jacobian_first_row_matches_a_finite_difference_of_a_rotated_vp() {
        for psi in [-0.6_f64, -0.1, 0.0, 0.3, 0.9] {
            let d = 1e-6;
            let fd = ((psi + d).tan() - (psi - d).tan()) / (2.0 * d);
            let f = Features { x_v: psi.tan(), y_v: 0.0, theta_v: 0.0, rho: 0.0 };
            let j = jacobian_omega(&f, &Gains::PAPER);
            assert!((j[0] - fd).abs() < 1e-6, "ψ={psi}: J={} fd={fd}", j[0]);
        }
    }

    #[test]
    fn mirroring_the_image_negates_omega() {
        for (vp, m, s, ..) in EXAMPLES {
            let w = f64::from(s[0]);
            let f = feats(vp, m, s);
            let fm = feats([w - vp[0], vp[1]], [w - m[0], m[1]], s);
            for form in [Form::Pinv, Form::Transpose] {
                let a = omega(&f, &Gains::PAPER, form).unwrap().0;
                let b = omega(&fm, &Gains::PAPER, form).unwrap().0;
                assert!((a + b).abs() < 1e-12, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn vp_right_of_centre_turns_right_and_omega_is_about_lambda_x() {
        let f = feats([120.0, 112.0], [120.0, 224.0], [224, 224]);
        let w = omega(&f, &Gains::PAPER, Form::Pinv).unwrap().0;
        assert!(w > 0.0);
        assert!((w - 100.0 * f.x_v).abs() < 1e-3 * w);
    }

    #[test]
    fn cardano_round_trip_to_1e_12() {
        for lambda in [100.0, 2.2, 1.0] {
            for i in -1000..=1000 {
                let w = f64::from(i) / 100.0;
                let x = deep_feature_x_v(OmegaCw(w), lambda);
                let back = deep_feature_omega(x, lambda).0;
                assert!((back - w).abs() < 1e-12, "λ={lambda} ω={w} back={back}");
            }
        }
        assert_eq!(deep_feature_x_v(OmegaCw(0.0), 100.0), 0.0);
    }

    /// The root for ω and λ far from the usual range, where Cardano's q² (or ω/λ itself)
    /// overflows: each x is checked against the law it inverts, in a form that cannot overflow
    /// (x³ + x against t = ω/λ; or, when t overflows, x against the asymptote ∛ω / ∛λ), and
    /// against roots worked out independently (60-digit decimal Newton iteration).
    #[test]
    fn cardano_stays_finite_and_exact_from_tiny_to_huge_omega() {
        for lambda in [1e-300, 1e-10, 0.5, 100.0, 1e10, 1e300, -100.0] {
            for e in -300..=300 {
                for w in [10f64.powi(e), -3.7 * 10f64.powi(e)] {
                    let x = deep_feature_x_v(OmegaCw(w), lambda);
                    assert!(x.is_finite(), "λ={lambda:e} ω={w:e}: {x}");
                    // (x is 0 only where ω/λ underflows: the root is below f64's range too.)
                    let want_negative = (w < 0.0) != (lambda < 0.0);
                    assert!(x == 0.0 || (x < 0.0) == want_negative, "λ={lambda:e} ω={w:e}: sign of {x:e}");
                    let t = w / lambda;
                    if t.is_finite() && t.abs() > 1e-300 {
                        let rel = ((x * x * x + x) - t).abs() / t.abs();
                        assert!(rel < 2e-15, "λ={lambda:e} ω={w:e}: x={x:e} off by {rel:e}");
                    } else if t.is_infinite() {
                        let asym = w.cbrt() / lambda.cbrt();
                        assert!((x / asym - 1.0).abs() < 2e-15, "λ={lambda:e} ω={w:e}: x={x:e} vs {asym:e}");
                    }
                }
            }
        }
        for (w, lambda, want) in [
            (1e157, 100.0, 4.641588833612779e51),
            (1.0, 1e-300, 1e100),
            (1e300, 1e-300, 1e200),
            (1e-8, 100.0, 1e-10),
            (-0.74, 100.0, -7.399594842555621e-3),
            (5.0, 1.0, 1.51598022769282),
        ] {
            let x = deep_feature_x_v(OmegaCw(w), lambda);
            assert!((x / want - 1.0).abs() < 1e-15, "ω={w} λ={lambda}: {x} vs {want}");
        }
    }

    #[test]
    fn singular_and_out_of_frame_cases_are_typed_errors() {
        let p = LabelProfile::paper();
        let size = ImageSize::new(224, 224);
        let e = label_pixels(Pixel::new(-5.0, 100.0), Pixel::new(60.0, 224.0), size, None, &p).unwrap_err();
        assert!(matches!(e, ControlError::VpOutsideFrame { .. }));
        let e = label_pixels(Pixel::new(f64::NAN, 100.0), Pixel::new(60.0, 224.0), size, None, &p).unwrap_err();
        assert_eq!(e, ControlError::NonFinite);
        let e = label_pixels(Pixel::new(60.0, 100.0), Pixel::new(60.0, 100.0), size, None, &p).unwrap_err();
        assert_eq!(e, ControlError::Geometry(GeometryError::CoincidentPoints));
        let e = label_pixels(Pixel::new(60.0, 100.0), Pixel::new(60.0, 200.0), size, None, &LabelProfile::normalized())
            .unwrap_err();
        assert_eq!(e, ControlError::MissingIntrinsics);
        // Outside the frame is fine for the normalized profile.
        let k = crate::camera::Intrinsics { fx: 200.0, fy: 200.0, cx: 112.0, cy: 112.0 };
        let (f, w) = label_pixels(
            Pixel::new(-500.0, 100.0),
            Pixel::new(60.0, 224.0),
            size,
            Some(k),
            &LabelProfile::normalized(),
        )
        .unwrap();
        assert!(f.x_v < -3.0 && w.0 < 0.0);
    }
}
