//! The four noises of the paper with their parameters (DESIGN §7): sampled relative to the image
//! width, recorded as a JSON object in `noise_params`, applied to an RGB8 image.

use crate::gaussian::gaussian_blur;
use crate::jpeg::{JpegError, jpeg_round_trip};
use crate::motion::motion_blur;
use corridor_schema::Noise;
use image::RgbImage;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Parameter ranges, relative to the image width W where a size is meant (so a 320-px and a
/// 1920-px image get the same look). Each range is `[low, high]`, sampled uniformly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseConfig {
    /// Mild Gaussian blur: σ / W.
    pub mild_sigma_rel: [f64; 2],
    /// Strong Gaussian blur: σ / W.
    pub strong_sigma_rel: [f64; 2],
    /// Motion blur: segment length / W.
    pub motion_length_rel: [f64; 2],
    /// Motion blur direction, degrees counter-clockwise from horizontal ([0, 180) covers all lines).
    pub motion_angle_deg: [f64; 2],
    /// JPEG quality, integers, both ends included.
    pub jpeg_quality: [u8; 2],
}

impl Default for NoiseConfig {
    fn default() -> Self {
        NoiseConfig {
            mild_sigma_rel: [0.0015, 0.003],
            strong_sigma_rel: [0.005, 0.009],
            motion_length_rel: [0.015, 0.035],
            motion_angle_deg: [0.0, 180.0],
            jpeg_quality: [8, 25],
        }
    }
}

impl NoiseConfig {
    /// Reject ranges that are reversed, non-finite or out of their domain.
    pub fn validate(&self) -> Result<(), String> {
        for (name, [lo, hi]) in [
            ("mild_sigma_rel", self.mild_sigma_rel),
            ("strong_sigma_rel", self.strong_sigma_rel),
            ("motion_length_rel", self.motion_length_rel),
            ("motion_angle_deg", self.motion_angle_deg),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(format!("{name}: need finite low ≤ high, got [{lo}, {hi}]"));
            }
            if name != "motion_angle_deg" && lo < 0.0 {
                return Err(format!("{name}: must not be negative, got [{lo}, {hi}]"));
            }
        }
        let [qlo, qhi] = self.jpeg_quality;
        if !(1 <= qlo && qlo <= qhi && qhi <= 100) {
            return Err(format!("jpeg_quality: need 1 ≤ low ≤ high ≤ 100, got [{qlo}, {qhi}]"));
        }
        Ok(())
    }
}

/// One noise with its concrete parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseParams {
    Clean,
    GaussianMild { sigma_px: f64 },
    GaussianStrong { sigma_px: f64 },
    Motion { length_px: f64, angle_deg: f64 },
    Jpeg { quality: u8 },
}

fn uniform<R: Rng>(rng: &mut R, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo { rng.random_range(lo..hi) } else { lo }
}

/// Round to `digits` decimals, so `noise_params` shows a short number and records exactly the value
/// that was applied.
fn round_to(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

impl NoiseParams {
    /// Draw the parameters of `noise` for an image `width_px` wide.
    pub fn sample<R: Rng>(noise: Noise, width_px: u32, cfg: &NoiseConfig, rng: &mut R) -> NoiseParams {
        let w = f64::from(width_px);
        match noise {
            Noise::Clean => NoiseParams::Clean,
            Noise::GaussianMild => {
                NoiseParams::GaussianMild { sigma_px: round_to(uniform(rng, cfg.mild_sigma_rel) * w, 3) }
            }
            Noise::GaussianStrong => {
                NoiseParams::GaussianStrong { sigma_px: round_to(uniform(rng, cfg.strong_sigma_rel) * w, 3) }
            }
            Noise::Motion => {
                let length_px = round_to(uniform(rng, cfg.motion_length_rel) * w, 2);
                let angle_deg = round_to(uniform(rng, cfg.motion_angle_deg), 2);
                NoiseParams::Motion { length_px, angle_deg }
            }
            Noise::Jpeg => {
                let [lo, hi] = cfg.jpeg_quality;
                NoiseParams::Jpeg { quality: rng.random_range(lo..=hi) }
            }
        }
    }

    pub fn noise(&self) -> Noise {
        match self {
            NoiseParams::Clean => Noise::Clean,
            NoiseParams::GaussianMild { .. } => Noise::GaussianMild,
            NoiseParams::GaussianStrong { .. } => Noise::GaussianStrong,
            NoiseParams::Motion { .. } => Noise::Motion,
            NoiseParams::Jpeg { .. } => Noise::Jpeg,
        }
    }

    /// The `noise_params` column: a JSON object, `{}` for clean.
    pub fn to_json(&self) -> String {
        let v = match *self {
            NoiseParams::Clean => serde_json::json!({}),
            NoiseParams::GaussianMild { sigma_px } | NoiseParams::GaussianStrong { sigma_px } => {
                serde_json::json!({ "sigma_px": sigma_px })
            }
            NoiseParams::Motion { length_px, angle_deg } => {
                serde_json::json!({ "length_px": length_px, "angle_deg": angle_deg })
            }
            NoiseParams::Jpeg { quality } => serde_json::json!({ "quality": quality }),
        };
        v.to_string()
    }

    /// Apply the noise to `img`.
    pub fn apply(&self, img: &RgbImage) -> Result<RgbImage, JpegError> {
        Ok(match *self {
            NoiseParams::Clean => img.clone(),
            NoiseParams::GaussianMild { sigma_px } | NoiseParams::GaussianStrong { sigma_px } => {
                gaussian_blur(img, sigma_px)
            }
            NoiseParams::Motion { length_px, angle_deg } => motion_blur(img, length_px, angle_deg),
            NoiseParams::Jpeg { quality } => jpeg_round_trip(img, quality)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn samples_stay_in_the_width_relative_ranges() {
        let cfg = NoiseConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            match NoiseParams::sample(Noise::GaussianMild, 640, &cfg, &mut rng) {
                NoiseParams::GaussianMild { sigma_px } => assert!((0.96..=1.92).contains(&sigma_px), "{sigma_px}"),
                p => panic!("{p:?}"),
            }
            match NoiseParams::sample(Noise::GaussianStrong, 1000, &cfg, &mut rng) {
                NoiseParams::GaussianStrong { sigma_px } => assert!((5.0..=9.0).contains(&sigma_px)),
                p => panic!("{p:?}"),
            }
            match NoiseParams::sample(Noise::Motion, 640, &cfg, &mut rng) {
                NoiseParams::Motion { length_px, angle_deg } => {
                    assert!((9.6..=22.4).contains(&length_px) && (0.0..=180.0).contains(&angle_deg))
                }
                p => panic!("{p:?}"),
            }
            match NoiseParams::sample(Noise::Jpeg, 640, &cfg, &mut rng) {
                NoiseParams::Jpeg { quality } => assert!((8..=25).contains(&quality)),
                p => panic!("{p:?}"),
            }
        }
    }

    #[test]
    fn params_serialise_as_json_objects() {
        assert_eq!(NoiseParams::GaussianMild { sigma_px: 1.92 }.to_json(), r#"{"sigma_px":1.92}"#);
        assert_eq!(
            NoiseParams::Motion { length_px: 15.5, angle_deg: 30.0 }.to_json(),
            r#"{"angle_deg":30.0,"length_px":15.5}"#
        );
        assert_eq!(NoiseParams::Jpeg { quality: 12 }.to_json(), r#"{"quality":12}"#);
        assert_eq!(NoiseParams::Clean.to_json(), "{}");
    }

    #[test]
    fn config_validation_names_the_bad_range() {
        let cfg = NoiseConfig { jpeg_quality: [30, 20], ..NoiseConfig::default() };
        assert!(cfg.validate().unwrap_err().starts_with("jpeg_quality"));
        let cfg = NoiseConfig { mild_sigma_rel: [0.01, f64::NAN], ..NoiseConfig::default() };
        assert!(cfg.validate().unwrap_err().starts_with("mild_sigma_rel"));
        assert!(NoiseConfig::default().validate().is_ok());
    }
}
