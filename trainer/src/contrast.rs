//! Predict-time lightness normalisation: CLAHE (contrast-limited adaptive histogram
//! equalization, Zuiderveld 1994, as OpenCV's `createCLAHE`) of each image's luma before it is
//! resized for the network.
//!
//! Why: a photograph's exposure is the camera's choice, not the corridor's. models/synth, trained
//! on renders with photometric augmentation, still loses R² on dim images (held-out renders at
//! 0.4× exposure: 0.827 → 0.789), and equalizing the lightness tile by tile brings out the
//! floor–wall and ceiling edges the vanishing point rests on. CLAHE moves no pixel, so the VP
//! and ω stay where they were; it changes only how bright each region looks. Measured on
//! held-out renders of many looks (models/synth/README.md).

use image::{GrayImage, RgbImage};
use serde::{Deserialize, Serialize};

/// config.json's `predict_clahe`: CLAHE of the luma on a `tiles × tiles` grid, each tile's
/// histogram clipped at `clip_limit` × its mean bin count (OpenCV's clipLimit; 256 bins).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clahe {
    pub clip_limit: f32,
    pub tiles: u32,
}

/// The smallest tile side (pixels) CLAHE equalizes: below, a tile's 256-bin histogram has
/// about two pixels per bin, and JPEG's 8-px blocks are a third of the tile, so equalizing
/// amplifies the blocking. Measured with models/synth on its own test split at 160 × 120 (20 × 15
/// px tiles): JPEG R² 0.810 → 0.769 with CLAHE, clean 0.851 → 0.828; at 320 × 240 (40 × 30 px)
/// JPEG 0.823 → 0.810 and every other set up (its README).
pub const MIN_TILE_PX: u32 = 24;

impl Clahe {
    /// OpenCV's usual settings, what models/synth answers with and `train --clahe` trains on:
    /// clip 2 on 8 × 8 tiles (its README: clip 2 changes the answers least of 2–4).
    pub const USUAL: Clahe = Clahe { clip_limit: 2.0, tiles: 8 };

    /// Why a config.json's values cannot be used, if they cannot.
    pub fn check(&self) -> Result<(), String> {
        if !(self.clip_limit.is_finite() && self.clip_limit >= 1.0 && self.clip_limit <= 100.0) {
            return Err(format!(
                "clip_limit must be within 1–100 (1 = almost no change, OpenCV's default 40), got {}",
                self.clip_limit
            ));
        }
        if !(1..=64).contains(&self.tiles) {
            return Err(format!("tiles must be within 1–64 (a tiles × tiles grid), got {}", self.tiles));
        }
        Ok(())
    }

    /// Whether [`Clahe::apply`] changes an image of this size: its tiles are at least
    /// [`MIN_TILE_PX`] on a side.
    pub fn equalizes(&self, img: &RgbImage) -> bool {
        img.width().min(img.height()) >= MIN_TILE_PX * self.tiles
    }

    /// `img` with its luma equalized and its chroma kept: each pixel's three channels move by
    /// the change of its luma Y (BT.601, JPEG's), which is what equalizing Y of YCbCr and
    /// converting back does (OpenCV's YCrCb round trip, up to rounding). Unchanged where a tile
    /// would be under [`MIN_TILE_PX`] on a side.
    pub fn apply(&self, img: &RgbImage) -> RgbImage {
        if !self.equalizes(img) {
            return img.clone();
        }
        let (w, h) = img.dimensions();
        let y = GrayImage::from_fn(w, h, |x, v| {
            let p = img.get_pixel(x, v);
            image::Luma([crate::data::luma(f32::from(p[0]), f32::from(p[1]), f32::from(p[2])).round() as u8])
        });
        let t = self.tiles as usize;
        // Only fails for a zero grid, which check() and the size test above rule out.
        let Ok(eq) = clahe::clahe_u8_to_u8(t, t, self.clip_limit, &y) else {
            return img.clone();
        };
        let mut out = img.clone();
        for ((p, y0), y1) in out.pixels_mut().zip(y.as_raw()).zip(eq.as_raw()) {
            let d = i16::from(*y1) - i16::from(*y0);
            for c in p.0.iter_mut() {
                *c = (i16::from(*c) + d).clamp(0, 255) as u8;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lightness(p: &image::Rgb<u8>) -> f64 {
        // Rec. 601 luma: enough to compare contrast before and after.
        0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])
    }

    /// A dim image (levels 20–40) with a 10-level step: CLAHE stretches the step (the edge the
    /// network needs; by how much, the clip limit bounds, and the OpenCV test below pins) and
    /// lifts the mean, keeps the step where it was, and keeps grey grey.
    #[test]
    fn a_dim_step_gets_contrast_in_place() {
        let img = RgbImage::from_fn(128, 96, |x, y| {
            let v = if x < 64 { 20 } else { 30 } + ((x + 3 * y) % 11) as u8;
            image::Rgb([v, v, v])
        });
        let out = Clahe { clip_limit: 2.0, tiles: 4 }.apply(&img);
        let row = 48;
        let mean = |im: &RgbImage, xs: std::ops::Range<u32>| {
            xs.clone().map(|x| lightness(im.get_pixel(x, row))).sum::<f64>() / xs.len() as f64
        };
        let step_before = mean(&img, 64..72) - mean(&img, 56..64);
        let step_after = mean(&out, 64..72) - mean(&out, 56..64);
        assert!(step_after > 1.4 * step_before, "step {step_before} → {step_after}");
        assert!(mean(&out, 0..128) > mean(&img, 0..128) + 10.0, "a dim image gets brighter");
        // The largest jump along the row stays at the step.
        let jumps: Vec<f64> = (1..128).map(|x| mean(&out, x..x + 1) - mean(&out, x - 1..x)).collect();
        let at = jumps.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i + 1);
        assert!(at.is_some_and(|x| (60..=68).contains(&x)), "largest jump at {at:?}");
        assert!(out.pixels().all(|p| p[0] == p[1] && p[1] == p[2]), "grey stays grey");
    }

    /// Against OpenCV: `tests/fixtures/clahe_opencv.py` wrote a 160×120 corridor render's
    /// CLAHE by cv2 (YCrCb, Y equalized with clipLimit 2 on 4 × 4 tiles, back to RGB). Ours is
    /// within rounding of it: the crate truncates where OpenCV rounds, and the YCrCb round trip
    /// quantizes the chroma.
    #[test]
    fn matches_opencv_within_rounding() {
        // The folder from Cargo at run time (a binary reused from another checkout of the same
        // tree, as a shared CARGO_TARGET_DIR allows, still finds this one's fixtures).
        let manifest = std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into());
        let dir = std::path::Path::new(&manifest).join("tests/fixtures");
        let input = image::open(dir.join("clahe_in.png")).unwrap().to_rgb8();
        let opencv = image::open(dir.join("clahe_opencv.png")).unwrap().to_rgb8();
        let ours = Clahe { clip_limit: 2.0, tiles: 4 }.apply(&input);
        let diffs: Vec<u8> = ours.as_raw().iter().zip(opencv.as_raw()).map(|(a, b)| a.abs_diff(*b)).collect();
        let changed = input.as_raw().iter().zip(opencv.as_raw()).map(|(a, b)| f64::from(a.abs_diff(*b))).sum::<f64>();
        let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
        let max = diffs.iter().copied().max().unwrap_or(0);
        // OpenCV changes the render by several levels on average; we are within ~1 of it.
        assert!(changed / diffs.len() as f64 > 5.0, "the fixture must exercise CLAHE");
        assert!(max <= 4 && mean <= 1.5, "max |Δ| {max}, mean {mean:.3}");
    }

    #[test]
    fn images_whose_tiles_would_be_under_24_px_pass_unchanged() {
        let img = RgbImage::from_fn(160, 120, |x, y| image::Rgb([(x % 97) as u8, (y * 2) as u8, 77]));
        assert_eq!(Clahe { clip_limit: 2.0, tiles: 8 }.apply(&img), img, "15-px tiles");
        assert_ne!(Clahe { clip_limit: 2.0, tiles: 4 }.apply(&img), img, "30-px tiles");
        // One pixel wide: no panic either.
        let line = RgbImage::from_pixel(1, 300, image::Rgb([10, 20, 30]));
        assert_eq!(Clahe { clip_limit: 2.0, tiles: 8 }.apply(&line), line);
    }

    #[test]
    fn out_of_range_settings_are_named() {
        assert!(Clahe { clip_limit: 2.0, tiles: 8 }.check().is_ok());
        assert!(Clahe { clip_limit: 0.5, tiles: 8 }.check().unwrap_err().contains("clip_limit"));
        assert!(Clahe { clip_limit: f32::NAN, tiles: 8 }.check().unwrap_err().contains("clip_limit"));
        assert!(Clahe { clip_limit: 2.0, tiles: 0 }.check().unwrap_err().contains("tiles"));
    }
}
