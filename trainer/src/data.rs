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

/// Load the rows of one split, decoded, equalized (`clahe`, as `predict` does) and resized, in
/// metadata order, and how many were too small for `clahe` (left as they are). Errors name the
/// file.
pub fn load_split(
    dataset_dir: &Path,
    rows: &[MetadataRow],
    split: Split,
    size: u32,
    clahe: Option<crate::contrast::Clahe>,
    progress: &indicatif::ProgressBar,
) -> Result<(Vec<Sample>, usize), TrainerError> {
    let metadata = dataset_dir.join("metadata.csv");
    let small = std::sync::atomic::AtomicUsize::new(0);
    let samples = rows
        .par_iter()
        .filter(|r| r.split == split)
        .map(|r| {
            let omega = r.omega.ok_or_else(|| {
                TrainerError::file(&metadata, format!("`{}` ({} split) has no omega", r.file_name, r.split))
            })?;
            let mut img = corridor_schema::image_io::load_rgb(&dataset_dir.join(&r.file_name))?;
            if let Some(c) = clahe {
                if c.equalizes(&img) {
                    img = c.apply(&img);
                } else {
                    small.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            }
            progress.inc(1);
            Ok(Sample { file_name: r.file_name.clone(), pixels: resize_rgb(&img, size), omega: omega as f32 })
        })
        .collect::<Result<Vec<_>, TrainerError>>()?;
    Ok((samples, small.into_inner()))
}

/// Train-time augmentation the paper lacks (all off by default). None of it moves the vanishing
/// point: the flip mirrors it *and* negates ω (the control law is odd in x_v and θ_v), and every
/// other operation is photometric — per pixel, or (blur) a symmetric kernel — so the geometry the
/// label was computed from stays where it was. Missing fields read as off, so the config.json of a
/// run made before a field existed still loads.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Augment {
    /// Mirror half the images left–right and negate their ω. Valid by the control law's
    /// symmetry: mirroring moves the VP to −x_v and the median angle to −θ_v, and ω is odd in
    /// both (DESIGN §2; the foundation's tests prove it).
    pub hflip: bool,
    /// Brightness and contrast factors drawn from U(1 − j, 1 + j) (torchvision `ColorJitter`
    /// semantics); 0 disables.
    pub jitter: f32,
    /// Saturation factor from U(1 − s, 1 + s): blends each pixel with its own grey (ColorJitter).
    pub saturation: f32,
    /// Hue shift from U(−h, h), in turns of the colour wheel (ColorJitter; h ≤ 0.5).
    pub hue: f32,
    /// Gamma: v ↦ v^γ on the 0–1 scale with γ = (1 + g)^U(−1, 1) (log-uniform, so darkening
    /// and brightening are equally likely).
    pub gamma: f32,
    /// Probability of turning the image grey (torchvision `RandomGrayscale`).
    pub grayscale: f32,
    /// Sensor noise: Gaussian, independent per pixel and channel, σ from U(0, n) on the 0–1 scale.
    pub noise: f32,
    /// Defocus: a Gaussian blur with σ from U(0, b) pixels of the training input (skipped below
    /// 0.25 px, where the kernel is a near-identity).
    pub blur: f32,
    /// Probability of a JPEG round trip at quality U(8, 25) — DESIGN §7's JPEG noise, the test
    /// set where the bundled model scored lowest — after every other operation, at the training
    /// input size. Block artefacts are photometric: the 8×8 grid does not move the VP.
    pub jpeg: f32,
}

impl Default for Augment {
    fn default() -> Self {
        Augment::NONE
    }
}

impl Augment {
    pub const NONE: Augment = Augment {
        hflip: false,
        jitter: 0.0,
        saturation: 0.0,
        hue: 0.0,
        gamma: 0.0,
        grayscale: 0.0,
        noise: 0.0,
        blur: 0.0,
        jpeg: 0.0,
    };

    pub fn is_none(&self) -> bool {
        !self.hflip && !self.photometric()
    }

    /// Any operation besides the flip.
    fn photometric(&self) -> bool {
        [self.jitter, self.saturation, self.hue, self.gamma, self.grayscale, self.noise, self.blur, self.jpeg]
            .iter()
            .any(|&v| v > 0.0)
    }

    /// Each strength in its range, the error naming the flag.
    pub fn validate(&self) -> Result<(), String> {
        let checks: [(&str, f32, f32, bool); 8] = [
            ("--jitter", self.jitter, 1.0, false),
            ("--saturation", self.saturation, 1.0, true),
            ("--hue", self.hue, 0.5, true),
            ("--gamma", self.gamma, 2.0, true),
            ("--grayscale", self.grayscale, 1.0, true),
            ("--noise", self.noise, 0.5, true),
            ("--blur", self.blur, 10.0, true),
            ("--jpeg", self.jpeg, 1.0, true),
        ];
        for (flag, v, max, inclusive) in checks {
            let ok = v >= 0.0 && if inclusive { v <= max } else { v < max };
            if !ok {
                let close = if inclusive { ']' } else { ')' };
                return Err(format!("{flag} must be in [0, {max}{close}, got {v}"));
            }
        }
        Ok(())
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

/// Standard normal pair by Box–Muller (f32: the noise is quantised to 8 bits anyway).
fn normal_pair(rng: &mut ChaCha8Rng) -> (f32, f32) {
    let u1 = rng.random::<f32>().max(f32::MIN_POSITIVE);
    let u2 = rng.random::<f32>();
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

/// ITU-R 601 luma (what ColorJitter and RandomGrayscale use, and predict-time CLAHE).
pub(crate) fn luma(r: f32, g: f32, b: f32) -> f32 {
    0.299 * r + 0.587 * g + 0.114 * b
}

/// Rotate the hue of one RGB pixel (0–255 floats) by `shift` turns, through HSV.
fn shift_hue(px: &mut [f32], shift: f32) {
    let (r, g, b) = (px[0], px[1], px[2]);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let chroma = max - min;
    if chroma <= 0.0 {
        return; // grey: no hue to turn
    }
    let h = if max == r {
        ((g - b) / chroma).rem_euclid(6.0)
    } else if max == g {
        (b - r) / chroma + 2.0
    } else {
        (r - g) / chroma + 4.0
    } / 6.0;
    let h = (h + shift).rem_euclid(1.0) * 6.0;
    let x = chroma * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r1, g1, b1) = match h as u32 {
        0 => (chroma, x, 0.0),
        1 => (x, chroma, 0.0),
        2 => (0.0, chroma, x),
        3 => (0.0, x, chroma),
        4 => (x, 0.0, chroma),
        _ => (chroma, 0.0, x),
    };
    px[0] = r1 + min;
    px[1] = g1 + min;
    px[2] = b1 + min;
}

/// Separable Gaussian blur of a `size × size × 3` float image, edges replicated. The kernel is
/// symmetric, so the blur moves no edge and no vanishing point.
fn gaussian_blur(img: &mut [f32], size: usize, sigma: f32) {
    let radius = (3.0 * sigma).ceil() as usize;
    let mut k: Vec<f32> = (0..=2 * radius)
        .map(|i| {
            let d = i as f32 - radius as f32;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let total: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= total);
    let clamp = |i: isize| i.clamp(0, size as isize - 1) as usize;
    let mut tmp = vec![0f32; img.len()];
    // Rows, then columns.
    for y in 0..size {
        for x in 0..size {
            for c in 0..3 {
                let mut acc = 0.0;
                for (j, w) in k.iter().enumerate() {
                    let xx = clamp(x as isize + j as isize - radius as isize);
                    acc += w * img[(y * size + xx) * 3 + c];
                }
                tmp[(y * size + x) * 3 + c] = acc;
            }
        }
    }
    for y in 0..size {
        for x in 0..size {
            for c in 0..3 {
                let mut acc = 0.0;
                for (j, w) in k.iter().enumerate() {
                    let yy = clamp(y as isize + j as isize - radius as isize);
                    acc += w * tmp[(yy * size + x) * 3 + c];
                }
                img[(y * size + x) * 3 + c] = acc;
            }
        }
    }
}

/// Mirror interleaved images (rows `width` pixels of `c` channels) left–right, in place: the
/// training's `--hflip` and the predictor's mirror averaging use this one symmetry.
pub(crate) fn mirror_rows<T>(data: &mut [T], width: usize, c: usize) {
    for row in data.chunks_exact_mut(width * c) {
        for x in 0..width / 2 {
            for k in 0..c {
                row.swap(x * c + k, (width - 1 - x) * c + k);
            }
        }
    }
}

/// Apply the augmentation to an RGB8 image; returns the augmented pixels and the sign ω takes
/// (−1 when mirrored). The draws happen in a fixed order, each only when its operation is on,
/// so a run with only `hflip`/`jitter` sees the same stream as before the other operations
/// existed.
pub(crate) fn augment_pixels(pixels: &[u8], size: usize, aug: &Augment, rng: &mut ChaCha8Rng) -> (Vec<u8>, f32) {
    let mut out = pixels.to_vec();
    let mut sign = 1.0;
    if aug.hflip && rng.random::<bool>() {
        mirror_rows(&mut out, size, 3);
        sign = -1.0;
    }
    if !aug.photometric() {
        return (out, sign);
    }
    let mut f: Vec<f32> = out.iter().map(|&v| f32::from(v)).collect();
    if aug.jitter > 0.0 {
        let j = aug.jitter.min(0.99);
        let brightness = rng.random_range(1.0 - j..=1.0 + j);
        let contrast = rng.random_range(1.0 - j..=1.0 + j);
        // Contrast blends with the mean grey of the brightened image (ColorJitter's order).
        let grey_mean =
            f.chunks_exact(3).map(|p| luma(p[0], p[1], p[2])).sum::<f32>() / (size * size) as f32 * brightness;
        for v in f.iter_mut() {
            let b = *v * brightness;
            *v = (contrast * b + (1.0 - contrast) * grey_mean).clamp(0.0, 255.0);
        }
    }
    if aug.saturation > 0.0 {
        let s = rng.random_range(1.0 - aug.saturation..=1.0 + aug.saturation);
        for p in f.chunks_exact_mut(3) {
            let g = luma(p[0], p[1], p[2]);
            p.iter_mut().for_each(|v| *v = (g + s * (*v - g)).clamp(0.0, 255.0));
        }
    }
    if aug.hue > 0.0 {
        let shift = rng.random_range(-aug.hue..=aug.hue);
        f.chunks_exact_mut(3).for_each(|p| shift_hue(p, shift));
    }
    if aug.gamma > 0.0 {
        let gamma = (1.0 + aug.gamma).powf(rng.random_range(-1.0f32..=1.0));
        f.iter_mut().for_each(|v| *v = 255.0 * (*v / 255.0).clamp(0.0, 1.0).powf(gamma));
    }
    if aug.grayscale > 0.0 && rng.random::<f32>() < aug.grayscale {
        for p in f.chunks_exact_mut(3) {
            let g = luma(p[0], p[1], p[2]);
            p.fill(g);
        }
    }
    if aug.blur > 0.0 {
        let sigma = rng.random_range(0.0..=aug.blur);
        if sigma >= 0.25 {
            gaussian_blur(&mut f, size, sigma);
        }
    }
    if aug.noise > 0.0 {
        let sigma = 255.0 * rng.random_range(0.0..=aug.noise);
        for pair in f.chunks_mut(2) {
            let (a, b) = normal_pair(rng);
            pair[0] += sigma * a;
            if let Some(v) = pair.get_mut(1) {
                *v += sigma * b;
            }
        }
    }
    for (o, v) in out.iter_mut().zip(&f) {
        *o = v.round().clamp(0.0, 255.0) as u8;
    }
    if aug.jpeg > 0.0 && rng.random::<f32>() < aug.jpeg {
        let quality: u8 = rng.random_range(JPEG_QUALITY);
        if let Some(compressed) = jpeg_round_trip(&out, size, quality) {
            out = compressed;
        }
    }
    (out, sign)
}

/// DESIGN §7's JPEG qualities (the build's JPEG noise).
pub(crate) const JPEG_QUALITY: std::ops::RangeInclusive<u8> = 8..=25;

/// `pixels` (size × size RGB8) through a JPEG encode and decode at `quality`; `None` if the
/// codec refuses (it does not for the sizes a training input has: the image stays as it was).
pub(crate) fn jpeg_round_trip(pixels: &[u8], size: usize, quality: u8) -> Option<Vec<u8>> {
    let img = image::RgbImage::from_raw(size as u32, size as u32, pixels.to_vec())?;
    corridor_augment::jpeg_round_trip(&img, quality).ok().map(|done| done.into_raw())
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
        let aug = Augment { hflip: true, ..Augment::NONE };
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
        let aug = Augment { jitter: 0.4, ..Augment::NONE };
        let mut rng = item_rng(2, 1, 7);
        let (out, sign) = augment_pixels(&px, 4, &aug, &mut rng);
        assert_eq!(sign, 1.0);
        // A uniform image has no contrast to change: every pixel is 100·brightness.
        assert!(out.iter().all(|&v| v == out[0]));
        assert!((60..=140).contains(&out[0]), "{}", out[0]);
    }

    /// The test datasets' column image (trainer/tests/common): a bright 3-px column centred on
    /// u over a dark background, ω = (u − 15.5)/10 — so the mirror image, a column at 31 − u,
    /// has ω = −ω(u) by construction, not by the code under test.
    fn column(u: usize) -> Vec<u8> {
        let mut px = vec![40u8; 32 * 32 * 3];
        for y in 0..32 {
            for x in u - 1..=u + 1 {
                px[(y * 32 + x) * 3..(y * 32 + x) * 3 + 3].fill(230);
            }
        }
        px
    }
    fn omega_of_column(u: usize) -> f32 {
        (u as f32 - 15.5) / 10.0
    }

    fn all_photometric() -> Augment {
        Augment {
            jitter: 0.4,
            saturation: 0.5,
            hue: 0.2,
            gamma: 0.5,
            grayscale: 0.3,
            noise: 0.04,
            blur: 1.5,
            jpeg: 0.5,
            hflip: false,
        }
    }

    #[test]
    fn jpeg_is_the_builds_round_trip_at_a_quality_of_its_range() {
        // A textured 32×32 image: the JPEG noise must change it, exactly as the augment crate's
        // round trip does at one quality of DESIGN §7's U(8, 25).
        let px: Vec<u8> = (0..32 * 32 * 3).map(|i| ((i * 37 + (i / 96) * 11) % 256) as u8).collect();
        let aug = Augment { jpeg: 1.0, ..Augment::NONE };
        for seed in 0..6 {
            let (out, sign) = augment_pixels(&px, 32, &aug, &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(sign, 1.0);
            assert_ne!(out, px, "seed {seed}: the image came back unchanged");
            let img = image::RgbImage::from_raw(32, 32, px.clone()).expect("32×32×3");
            let matches: Vec<u8> = JPEG_QUALITY
                .filter(|&q| corridor_augment::jpeg_round_trip(&img, q).expect("codec").into_raw() == out)
                .collect();
            assert!(!matches.is_empty(), "seed {seed}: no quality in 8..=25 gives this output");
        }
        // Probability 0 leaves the stream and the image alone.
        let (out, _) = augment_pixels(&px, 32, &Augment::NONE, &mut ChaCha8Rng::seed_from_u64(0));
        assert_eq!(out, px);
        assert!(Augment { jpeg: 1.5, ..Augment::NONE }.validate().unwrap_err().contains("--jpeg"));
    }

    fn host_batch(b: &Batch) -> (Vec<f32>, Vec<f32>) {
        (crate::model::host(&b.images), crate::model::host(&b.targets))
    }

    #[test]
    fn a_mirrored_image_gets_the_mirrored_omega() {
        let d = Device::flex();
        let us: Vec<usize> = (2..=29).collect();
        let samples: Vec<Sample> = us
            .iter()
            .map(|&u| Sample { file_name: format!("{u}"), pixels: column(u), omega: omega_of_column(u) })
            .collect();
        let refs: Vec<&Sample> = samples.iter().collect();
        let idx: Vec<usize> = (0..samples.len()).collect();
        let aug = Augment { hflip: true, ..Augment::NONE };
        let (x, y) = host_batch(&make_batch(&refs, 32, Some((&aug, 9, 1, &idx)), &d));
        let per = 3 * 32 * 32;
        let mut mirrored = 0;
        for (i, &u) in us.iter().enumerate() {
            let img = &x[i * per..(i + 1) * per];
            let mut plain = vec![0f32; per];
            normalise_into(&column(u), 32, &mut plain);
            let mut mirror = vec![0f32; per];
            normalise_into(&column(31 - u), 32, &mut mirror);
            if img == mirror.as_slice() && u != 31 - u {
                assert_eq!(y[i], omega_of_column(31 - u), "u = {u}");
                assert_eq!(y[i], -omega_of_column(u));
                mirrored += 1;
            } else {
                assert_eq!(img, plain.as_slice(), "u = {u}: neither the image nor its mirror");
                assert_eq!(y[i], omega_of_column(u));
            }
        }
        assert!((5..=23).contains(&mirrored), "{mirrored} of 28 mirrored: not a fair coin");
    }

    #[test]
    fn photometric_augmentation_never_changes_the_label_or_moves_the_column() {
        let d = Device::flex();
        let aug = all_photometric();
        for u in [3usize, 9, 16, 22, 28] {
            let s = Sample { file_name: "c".into(), pixels: column(u), omega: omega_of_column(u) };
            for index in 0..20 {
                let (x, y) = host_batch(&make_batch(&[&s], 32, Some((&aug, 4, 2, &[index])), &d));
                assert_eq!(y, vec![omega_of_column(u)]);
                // The column profile (summed over rows and channels) above the background (its
                // median) has its centroid on u, in a window symmetric about u: saturated,
                // blurred, noisy or not, the column did not move.
                let profile: Vec<f32> = (0..32)
                    .map(|c| (0..3).map(|ch| (0..32).map(|r| x[ch * 1024 + r * 32 + c]).sum::<f32>()).sum())
                    .collect();
                let mut sorted = profile.clone();
                sorted.sort_by(f32::total_cmp);
                let background = sorted[16];
                let window = u - 3..=u + 3;
                let mass: f32 = window.clone().map(|c| profile[c] - background).sum();
                let centre = window.map(|c| c as f32 * (profile[c] - background)).sum::<f32>() / mass;
                assert!((centre - u as f32).abs() < 0.25, "u = {u}, item {index}: centroid {centre}, {profile:?}");
            }
        }
    }

    #[test]
    fn augmentation_is_a_function_of_seed_epoch_and_index_only() {
        let d = Device::flex();
        let aug = Augment { hflip: true, ..all_photometric() };
        let samples: Vec<Sample> = (2..12)
            .map(|u| Sample { file_name: String::new(), pixels: column(u), omega: omega_of_column(u) })
            .collect();
        let refs: Vec<&Sample> = samples.iter().collect();
        let idx: Vec<usize> = (0..10).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| host_batch(&make_batch(&refs, 32, Some((&aug, 5, 3, &idx)), &d)))
        };
        let one = run(1);
        assert_eq!(one, run(3));
        // A different epoch draws differently.
        let other = host_batch(&make_batch(&refs, 32, Some((&aug, 5, 4, &idx)), &d));
        assert_ne!(one.0, other.0);
    }

    #[test]
    fn colour_operations_by_hand() {
        // Hue: red turned by 1/3 turn is green, by 1/6 yellow; grey has no hue.
        let mut p = [255.0, 0.0, 0.0];
        shift_hue(&mut p, 1.0 / 3.0);
        assert!((p[0] - 0.0).abs() < 1e-3 && (p[1] - 255.0).abs() < 1e-3 && p[2].abs() < 1e-3, "{p:?}");
        let mut p = [255.0, 0.0, 0.0];
        shift_hue(&mut p, 1.0 / 6.0);
        assert!((p[0] - 255.0).abs() < 1e-3 && (p[1] - 255.0).abs() < 1e-3 && p[2].abs() < 1e-3, "{p:?}");
        let mut p = [90.0, 90.0, 90.0];
        shift_hue(&mut p, 0.3);
        assert_eq!(p, [90.0, 90.0, 90.0]);
        // Blur: a constant image stays constant; a 1-px line spreads symmetrically, keeping its sum.
        let mut flat = vec![77.0f32; 8 * 8 * 3];
        gaussian_blur(&mut flat, 8, 1.0);
        assert!(flat.iter().all(|v| (v - 77.0).abs() < 1e-3));
        let mut line = vec![0.0f32; 16 * 16 * 3];
        for y in 0..16 {
            line[(y * 16 + 8) * 3..(y * 16 + 8) * 3 + 3].fill(255.0);
        }
        gaussian_blur(&mut line, 16, 1.0);
        let row: Vec<f32> = (0..16).map(|x| line[(5 * 16 + x) * 3]).collect();
        assert!((row[7] - row[9]).abs() < 1e-3 && row[8] > row[7] && (row.iter().sum::<f32>() - 255.0).abs() < 0.1);
        // Gamma, grayscale, noise: 0 and 255 are gamma's fixed points; grey = luma; noise has
        // mean ≈ 0 and its σ within the asked range.
        let mut rng = item_rng(1, 1, 1);
        let black_white: Vec<u8> = (0..64 * 64 * 3).map(|i| if i % 2 == 0 { 0 } else { 255 }).collect();
        let (out, _) = augment_pixels(&black_white, 64, &Augment { gamma: 0.8, ..Augment::NONE }, &mut rng);
        assert_eq!(out, black_white);
        let (out, _) = augment_pixels(&[255, 0, 0], 1, &Augment { grayscale: 1.0, ..Augment::NONE }, &mut rng);
        assert_eq!(out, vec![76, 76, 76]); // 0.299 · 255 = 76.2
        let grey = vec![128u8; 64 * 64 * 3];
        let (out, _) = augment_pixels(&grey, 64, &Augment { noise: 0.05, ..Augment::NONE }, &mut rng);
        let n = out.len() as f64;
        let mean = out.iter().map(|&v| f64::from(v) - 128.0).sum::<f64>() / n;
        let sd = (out.iter().map(|&v| (f64::from(v) - 128.0 - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 0.5 && sd <= 0.05 * 255.0 + 0.5, "mean {mean}, sd {sd}");
    }
}
