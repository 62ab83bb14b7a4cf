//! From `DATASET/` to tensors: read metadata.csv, decode and resize every image once (in
//! parallel, through `corridor_schema::image_io::load_rgb`), keep the small RGB8 copies in memory,
//! and build normalised batches from them, with optional train-time augmentation.

use crate::error::TrainerError;
use burn::tensor::{Device, Tensor, TensorData};
use corridor_schema::{MetadataRow, Split};
use image::RgbImage;
use image::imageops::FilterType;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// torchvision's ImageNet normalisation (what the pretrained weights expect).
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// One decoded, resized image and its label.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Path relative to the dataset folder (metadata.csv's `file_name`).
    pub file_name: String,
    /// `size × size × 3` RGB8, row-major.
    pub pixels: Vec<u8>,
    /// Clockwise-positive ω (rad/s).
    pub omega: f32,
}

/// Resize to `size × size` (bilinear, like torchvision's `Resize((S, S))`), as raw RGB8.
pub fn resize_rgb(img: &RgbImage, size: u32) -> Vec<u8> {
    if img.dimensions() == (size, size) {
        img.as_raw().clone()
    } else {
        image::imageops::resize(img, size, size, FilterType::Triangle).into_raw()
    }
}

/// Load the rows of one split, decoded and resized, in metadata order. Errors name the file.
pub fn load_split(
    dataset_dir: &Path,
    rows: &[MetadataRow],
    split: Split,
    size: u32,
    progress: &indicatif::ProgressBar,
) -> Result<Vec<Sample>, TrainerError> {
    let metadata = dataset_dir.join("metadata.csv");
    rows.par_iter()
        .filter(|r| r.split == split)
        .map(|r| {
            let omega = r.omega.ok_or_else(|| {
                TrainerError::file(&metadata, format!("`{}` ({} split) has no omega", r.file_name, r.split))
            })?;
            let img = corridor_schema::image_io::load_rgb(&dataset_dir.join(&r.file_name))?;
            progress.inc(1);
            Ok(Sample { file_name: r.file_name.clone(), pixels: resize_rgb(&img, size), omega: omega as f32 })
        })
        .collect()
}

/// Train-time augmentation the paper lacks (all off by default).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Augment {
    /// Mirror half the images left–right and negate their ω. Valid by the control law's
    /// symmetry: mirroring moves the VP to −x_v and the median angle to −θ_v, and ω is odd in
    /// both (DESIGN §2; the foundation's tests prove it).
    pub hflip: bool,
    /// Brightness and contrast factors drawn from U(1 − j, 1 + j) (torchvision `ColorJitter`
    /// semantics); 0 disables.
    pub jitter: f32,
}

impl Augment {
    pub const NONE: Augment = Augment { hflip: false, jitter: 0.0 };
    pub fn is_none(&self) -> bool {
        !self.hflip && self.jitter <= 0.0
    }
}

/// The random stream of one image in one epoch: a function of (seed, epoch, index) only, so a
/// resumed run and any thread count see the same augmentation.
fn item_rng(seed: u64, epoch: usize, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6175_676d_656e_7421);
    rng.set_stream(((epoch as u64) << 32) ^ index as u64);
    rng
}

/// The order of the training set in `epoch`: a Fisher–Yates shuffle seeded by (seed, epoch).
pub fn epoch_order(n: usize, seed: u64, epoch: usize) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7368_7566_666c_6521);
    rng.set_stream(epoch as u64);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order
}

/// Write one RGB8 image as normalised CHW floats into `out` (length 3·S·S).
pub fn normalise_into(pixels: &[u8], size: usize, out: &mut [f32]) {
    let plane = size * size;
    for (i, px) in pixels.chunks_exact(3).enumerate() {
        for c in 0..3 {
            out[c * plane + i] = (f32::from(px[c]) / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        }
    }
}

/// Apply flip + jitter to an RGB8 image; returns the augmented pixels and the sign ω takes.
fn augment_pixels(pixels: &[u8], size: usize, aug: &Augment, rng: &mut ChaCha8Rng) -> (Vec<u8>, f32) {
    let mut out = pixels.to_vec();
    let mut sign = 1.0;
    if aug.hflip && rng.random::<bool>() {
        for row in out.chunks_exact_mut(size * 3) {
            for x in 0..size / 2 {
                for c in 0..3 {
                    row.swap(x * 3 + c, (size - 1 - x) * 3 + c);
                }
            }
        }
        sign = -1.0;
    }
    if aug.jitter > 0.0 {
        let j = aug.jitter.min(0.99);
        let brightness = rng.random_range(1.0 - j..=1.0 + j);
        let contrast = rng.random_range(1.0 - j..=1.0 + j);
        // Contrast blends with the mean grey of the brightened image (ColorJitter's order).
        let grey_mean = out
            .chunks_exact(3)
            .map(|p| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]))
            .sum::<f32>()
            / (size * size) as f32
            * brightness;
        for v in out.iter_mut() {
            let b = f32::from(*v) * brightness;
            *v = (contrast * b + (1.0 - contrast) * grey_mean).round().clamp(0.0, 255.0) as u8;
        }
    }
    (out, sign)
}

/// A batch: images `[B, 3, S, S]` and targets `[B, 1]`.
pub struct Batch {
    pub images: Tensor<4>,
    pub targets: Tensor<2>,
}

/// Build a batch from samples. `augment` = (settings, seed, epoch, dataset indices of the items).
pub fn make_batch(
    samples: &[&Sample],
    size: usize,
    augment: Option<(&Augment, u64, usize, &[usize])>,
    device: &Device,
) -> Batch {
    let per = 3 * size * size;
    let mut x = vec![0f32; samples.len() * per];
    let mut y = vec![0f32; samples.len()];
    x.par_chunks_mut(per).zip(y.par_iter_mut()).enumerate().for_each(|(i, (out, target))| {
        let s = samples[i];
        match augment {
            Some((aug, seed, epoch, indices)) if !aug.is_none() => {
                let mut rng = item_rng(seed, epoch, indices[i]);
                let (px, sign) = augment_pixels(&s.pixels, size, aug, &mut rng);
                normalise_into(&px, size, out);
                *target = sign * s.omega;
            }
            _ => {
                normalise_into(&s.pixels, size, out);
                *target = s.omega;
            }
        }
    });
    let n = samples.len();
    Batch {
        images: Tensor::from_data(TensorData::new(x, [n, 3, size, size]), device),
        targets: Tensor::from_data(TensorData::new(y, [n, 1]), device),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalisation_matches_imagenet_constants() {
        // A pixel of (255, 0, 124): channel c → (v/255 − mean_c)/std_c, worked by hand.
        let mut out = vec![0f32; 3];
        normalise_into(&[255, 0, 124], 1, &mut out);
        assert!((out[0] - (1.0 - 0.485) / 0.229).abs() < 1e-6);
        assert!((out[1] - (0.0 - 0.456) / 0.224).abs() < 1e-6);
        assert!((out[2] - (124.0 / 255.0 - 0.406) / 0.225).abs() < 1e-6);
    }

    #[test]
    fn shuffle_is_a_seeded_permutation() {
        let a = epoch_order(100, 5, 3);
        assert_eq!(a, epoch_order(100, 5, 3));
        assert_ne!(a, epoch_order(100, 5, 4));
        let mut sorted = a.clone();
        sorted.sort();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn flip_mirrors_pixels_and_negates_omega() {
        // 2×2 image, left column red, right column blue.
        let px = [255, 0, 0, 0, 0, 255, 255, 0, 0, 0, 0, 255];
        let aug = Augment { hflip: true, jitter: 0.0 };
        let (mut flipped, mut seen) = (false, false);
        for i in 0..32 {
            let mut rng = item_rng(1, 0, i);
            let (out, sign) = augment_pixels(&px, 2, &aug, &mut rng);
            if sign < 0.0 {
                assert_eq!(out, vec![0, 0, 255, 255, 0, 0, 0, 0, 255, 255, 0, 0]);
                flipped = true;
            } else {
                assert_eq!(out, px.to_vec());
                seen = true;
            }
        }
        assert!(flipped && seen, "a fair coin over 32 images gives both outcomes");
    }

    #[test]
    fn jitter_keeps_grey_images_grey_and_scales_them() {
        let px = vec![100u8; 4 * 4 * 3];
        let aug = Augment { hflip: false, jitter: 0.4 };
        let mut rng = item_rng(2, 1, 7);
        let (out, sign) = augment_pixels(&px, 4, &aug, &mut rng);
        assert_eq!(sign, 1.0);
        // A uniform image has no contrast to change: every pixel is 100·brightness.
        assert!(out.iter().all(|&v| v == out[0]));
        assert!((60..=140).contains(&out[0]), "{}", out[0]);
    }
}
