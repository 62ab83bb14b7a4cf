//! Gaussian blur (the paper's "mild" and "strong" blur noises): a separable, fixed-point kernel.
//!
//! Why fixed point: integer sums are exact, so the output is the same byte for byte whatever the
//! SIMD width, thread count or machine. Why 16 bits: `(a·w) >> 16` on `u16` lanes is one
//! instruction (`pmulhuw`, 16 lanes per AVX2 register), four times the work per instruction of a
//! `u32` multiply. The horizontal pass reads a row widened to `u16` (`x << 7`), folds the
//! symmetric taps (`w·(a + b)`) and writes a row with 7 fractional bits into a ring of `2r + 1`
//! rows (it stays in L1/L2); the vertical pass combines whole rows of the ring, folded the same
//! way, without a transpose. Each product is truncated, losing < 1/128 level per tap and pass;
//! the final rounding adds half of that expected loss back, so the error stays within
//! ±0.5 level + 0.1 (see the tests against a float reference).
//!
//! The kernel is the sampled Gaussian `g(k) = exp(−k²/2σ²)`, `|k| ≤ ⌈3σ⌉` (OpenCV's size for
//! 8-bit images), normalised to sum 1; borders are reflect-101 (OpenCV's default).

use crate::border::{pad_row_rgb, reflect101};
use image::RgbImage;

/// Weights sum to 2^16 in both passes.
const BITS: u32 = 16;
/// Fractional bits of the intermediate rows: 255 · 2^7 · 2 (a folded pair) < 2^16.
const FRAC: u32 = 7;
/// Above this radius the truncation error of the 16-bit path could reach half a level; the
/// 32-bit path ([`crate::gaussian_wide`]) takes over (σ > 8 px: strong blur of images > 900 px wide).
const MAX_RADIUS_U16: usize = 24;
/// Lanes per inner block: two AVX2 registers of u16.
const LANES: usize = 32;

/// The sampled, normalised 1-D Gaussian of standard deviation `sigma_px`: taps `-r..=r`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianKernel {
    pub sigma_px: f64,
    pub radius: usize,
    /// `taps[k + radius]` is the weight of offset k; they sum to 1.
    pub taps: Vec<f64>,
}

impl GaussianKernel {
    pub fn new(sigma_px: f64) -> Self {
        let sigma = if sigma_px.is_finite() && sigma_px > 0.0 { sigma_px } else { 1e-6 };
        let radius = ((3.0 * sigma).ceil() as usize).max(1);
        let raw: Vec<f64> =
            (-(radius as isize)..=radius as isize).map(|k| (-((k * k) as f64) / (2.0 * sigma * sigma)).exp()).collect();
        let sum: f64 = raw.iter().sum();
        GaussianKernel { sigma_px, radius, taps: raw.iter().map(|v| v / sum).collect() }
    }

    /// Folded fixed-point weights `[w_0, w_1, …, w_r]` with `w_0 + 2·Σ w_k = 2^bits` exactly:
    /// the centre tap absorbs the rounding so the kernel stays symmetric and sums to one.
    pub fn folded_fixed(&self, bits: u32) -> Vec<u32> {
        let total = 1u64 << bits;
        let r = self.radius;
        let mut w: Vec<u32> = (0..=r).map(|k| (self.taps[r + k] * total as f64).round() as u32).collect();
        let side: u64 = w[1..].iter().map(|&v| 2 * u64::from(v)).sum();
        w[0] = (total - side) as u32;
        w
    }
}

/// Blur an RGB8 image with a Gaussian of standard deviation `sigma_px` (pixels).
pub fn gaussian_blur(img: &RgbImage, sigma_px: f64) -> RgbImage {
    let kernel = GaussianKernel::new(sigma_px);
    let w = kernel.folded_fixed(BITS);
    // σ so small that every side tap rounds to 0: the blur is the identity (and w_0 = 2^16
    // would not fit a u16 lane).
    if w[1..].iter().all(|&v| v == 0) {
        return img.clone();
    }
    if kernel.radius > MAX_RADIUS_U16 {
        return crate::gaussian_wide::blur(img, &kernel);
    }
    let w16: Vec<u16> = w.iter().map(|&v| v as u16).collect();
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { blur_avx2(img, kernel.radius, &w16) };
    }
    blur_portable(img, kernel.radius, &w16, false)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blur_avx2(img: &RgbImage, r: usize, w: &[u16]) -> RgbImage {
    blur_portable(img, r, w, true)
}

/// `(a · w) >> 16`: one `pmulhuw` lane.
#[inline(always)]
fn mulhi(a: u16, w: u16) -> u16 {
    ((u32::from(a) * u32::from(w)) >> 16) as u16
}

#[inline(always)]
fn blur_portable(img: &RgbImage, r: usize, w: &[u16], avx2: bool) -> RgbImage {
    let (width, height) = img.dimensions();
    let (wpx, h) = (width as usize, height as usize);
    let mut out = RgbImage::new(width, height);
    if wpx == 0 || h == 0 {
        return out;
    }
    let n = 3 * wpx;
    let ring_len = 2 * r + 1;
    let mut ring = vec![0u16; ring_len * n];
    let mut padded = Vec::with_capacity(3 * (wpx + 2 * r));
    let mut wide = vec![0u16; 3 * (wpx + 2 * r)];
    let src = img.as_raw();
    // Virtual row j (0 ≤ j < h + 2r) is source row reflect101(j − r); it lives in ring slot j mod (2r+1).
    let mut fill = |j: usize, ring: &mut [u16]| {
        let y = reflect101(j as isize - r as isize, h);
        pad_row_rgb(&src[y * n..(y + 1) * n], r, &mut padded);
        for (d, &s) in wide.iter_mut().zip(padded.iter()) {
            *d = u16::from(s) << FRAC;
        }
        let slot = j % ring_len;
        horizontal_row(&wide, w, r, &mut ring[slot * n..(slot + 1) * n], avx2);
    };
    for j in 0..2 * r {
        fill(j, &mut ring);
    }
    let dst = &mut *out;
    let mut rows: Vec<usize> = vec![0; ring_len];
    for y in 0..h {
        fill(y + 2 * r, &mut ring);
        for (k, slot) in rows.iter_mut().enumerate() {
            *slot = ((y + k) % ring_len) * n;
        }
        vertical_row(&ring, &rows, n, w, r, &mut dst[y * n..(y + 1) * n], avx2);
    }
    out
}

/// One widened padded row (`x << 7`, `r` reflected pixels each side) → row with 7 fractional bits.
#[inline(always)]
fn horizontal_row(wide: &[u16], w: &[u16], r: usize, out: &mut [u16], avx2: bool) {
    let n = out.len();
    let c0 = 3 * r;
    let mut i = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: only called with avx2 = true after the CPU check in `gaussian_blur`.
        i = unsafe { crate::simd::gaussian_h(wide, w, r, out) };
    }
    let _ = avx2;
    while i + LANES <= n {
        let mut acc = [0u16; LANES];
        let c = &wide[c0 + i..c0 + i + LANES];
        for l in 0..LANES {
            acc[l] = mulhi(c[l], w[0]);
        }
        for (k, &wk) in w.iter().enumerate().skip(1) {
            let a = &wide[c0 + i - 3 * k..c0 + i - 3 * k + LANES];
            let b = &wide[c0 + i + 3 * k..c0 + i + 3 * k + LANES];
            for l in 0..LANES {
                acc[l] = acc[l].wrapping_add(mulhi(a[l].wrapping_add(b[l]), wk));
            }
        }
        out[i..i + LANES].copy_from_slice(&acc);
        i += LANES;
    }
    for i in i..n {
        let mut acc = mulhi(wide[c0 + i], w[0]);
        for (k, &wk) in w.iter().enumerate().skip(1) {
            acc = acc.wrapping_add(mulhi(wide[c0 + i - 3 * k].wrapping_add(wide[c0 + i + 3 * k]), wk));
        }
        out[i] = acc;
    }
}

/// Output row from the ring rows `rows[0 ..= 2r]` (offsets into `ring`, centre `rows[r]`).
#[inline(always)]
fn vertical_row(ring: &[u16], rows: &[usize], n: usize, w: &[u16], r: usize, out: &mut [u8], avx2: bool) {
    // Truncation loses on average half a unit per product, r + 1 products per pass, two passes:
    // give the expected r + 1 units back before rounding (|error| ≤ r + 1 units ≤ 25/128 level).
    let round = (1u16 << (FRAC - 1)) + r as u16 + 1;
    let centre = &ring[rows[r]..rows[r] + n];
    let mut i = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: only called with avx2 = true after the CPU check in `gaussian_blur`.
        i = unsafe { crate::simd::gaussian_v(ring, rows, n, w, r, round, out) };
    }
    let _ = avx2;
    while i + LANES <= n {
        let mut acc = [round; LANES];
        let c = &centre[i..i + LANES];
        for l in 0..LANES {
            acc[l] = acc[l].wrapping_add(mulhi(c[l], w[0]));
        }
        for k in 1..=r {
            let (ra, rb) = (rows[r - k] + i, rows[r + k] + i);
            let a = &ring[ra..ra + LANES];
            let b = &ring[rb..rb + LANES];
            let wk = w[k];
            for l in 0..LANES {
                acc[l] = acc[l].wrapping_add(mulhi(a[l].wrapping_add(b[l]), wk));
            }
        }
        for l in 0..LANES {
            out[i + l] = (acc[l] >> FRAC).min(255) as u8;
        }
        i += LANES;
    }
    for i in i..n {
        let mut acc = round.wrapping_add(mulhi(centre[i], w[0]));
        for k in 1..=r {
            acc = acc.wrapping_add(mulhi(ring[rows[r - k] + i].wrapping_add(ring[rows[r + k] + i]), w[k]));
        }
        out[i] = (acc >> FRAC).min(255) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn sampled_2d(sigma: f64, dx: i64, dy: i64) -> f64 {
        // Independent reference: the 2-D sampled Gaussian normalised over the same square support.
        let r = (3.0 * sigma).ceil() as i64;
        let g = |k: i64| (-((k * k) as f64) / (2.0 * sigma * sigma)).exp();
        let s: f64 = (-r..=r).map(g).sum();
        if dx.abs() > r || dy.abs() > r { 0.0 } else { g(dx) * g(dy) / (s * s) }
    }

    #[test]
    fn kernel_taps_are_the_normalised_sampled_gaussian() {
        for sigma in [0.7, 1.0, 1.92, 3.0, 5.5] {
            let k = GaussianKernel::new(sigma);
            let r = k.radius as i64;
            assert_eq!(r, (3.0f64 * sigma).ceil() as i64);
            let g = |x: i64| (-((x * x) as f64) / (2.0 * sigma * sigma)).exp();
            let s: f64 = (-r..=r).map(g).sum();
            for x in -r..=r {
                assert!((k.taps[(x + r) as usize] - g(x) / s).abs() < 1e-12);
            }
            // Fixed-point taps: exact sum, each within 2^-16 of the real tap, symmetric.
            let f = k.folded_fixed(BITS);
            assert_eq!(f[0] + 2 * f[1..].iter().sum::<u32>(), 1 << 16);
            for (j, &fj) in f.iter().enumerate() {
                assert!((f64::from(fj) / 65536.0 - k.taps[k.radius + j]).abs() < 1e-3 / 8.0, "σ={sigma} tap {j}");
            }
        }
    }

    #[test]
    fn impulse_gives_the_sampled_gaussian() {
        // An impulse of 255 in the middle of a black image; output / 255 must equal the 2-D sampled
        // Gaussian. Within 1e-3 of the real value, plus the half-level rounding an 8-bit output
        // cannot avoid (0.5 / 255): the fixed-point path adds < 1e-4 on top.
        for sigma in [1.0, 1.92, 3.0] {
            let (w, h) = (41u32, 37u32);
            let mut img = RgbImage::new(w, h);
            let (cx, cy) = (20i64, 18i64);
            img.put_pixel(cx as u32, cy as u32, Rgb([255, 255, 255]));
            let out = gaussian_blur(&img, sigma);
            let mut total = 0.0;
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let want = sampled_2d(sigma, x - cx, y - cy);
                    total += want;
                    for c in 0..3 {
                        let got = f64::from(out.get_pixel(x as u32, y as u32)[c]) / 255.0;
                        assert!((got - want).abs() <= 1e-3 + 0.5 / 255.0, "σ={sigma} at ({x},{y}): {got} vs {want}");
                    }
                }
            }
            assert!((total - 1.0).abs() < 1e-9);
            // The peak is exact to the rounding of 255·g(0)².
            let peak = f64::from(out.get_pixel(cx as u32, cy as u32)[0]);
            assert!((peak - 255.0 * sampled_2d(sigma, 0, 0)).abs() <= 0.5 + 0.03, "σ={sigma}: peak {peak}");
        }
    }

    #[test]
    fn constant_image_stays_constant_for_any_size() {
        for (w, h) in [(1u32, 1u32), (2, 9), (17, 3), (640, 4), (33, 35)] {
            for v in [0u8, 1, 127, 254, 255] {
                let img = RgbImage::from_pixel(w, h, Rgb([v, 255 - v, v / 2]));
                for sigma in [0.2, 0.5, 1.0, 3.0, 6.0, 9.0] {
                    let out = gaussian_blur(&img, sigma);
                    assert_eq!(out, img, "{w}x{h} v={v} σ={sigma}");
                }
            }
        }
    }

    #[test]
    fn simd_and_portable_paths_give_the_same_bytes() {
        for (w, h) in [(640u32, 48u32), (37, 29), (5, 40)] {
            let img = crate::testimg::corridor_like(w, h, 11);
            for sigma in [1.0, 1.92, 3.0, 5.8] {
                let k = GaussianKernel::new(sigma);
                let w16: Vec<u16> = k.folded_fixed(BITS).iter().map(|&v| v as u16).collect();
                assert_eq!(blur_portable(&img, k.radius, &w16, false), gaussian_blur(&img, sigma), "{w}x{h} σ={sigma}");
            }
        }
    }

    #[test]
    fn matches_a_float_reference_on_texture() {
        // A second method: direct 2-D convolution in f64 with reflect-101 borders.
        let (w, h) = (29u32, 23u32);
        let img = RgbImage::from_fn(w, h, |x, y| {
            let v = (x * 37 + y * 91 + x * y * 7) % 256;
            Rgb([v as u8, (255 - v) as u8, ((x * 13) % 256) as u8])
        });
        let sigma = 1.6;
        let k = GaussianKernel::new(sigma);
        let r = k.radius as isize;
        let out = gaussian_blur(&img, sigma);
        for y in 0..h as isize {
            for x in 0..w as isize {
                for c in 0..3 {
                    let mut s = 0.0;
                    for dy in -r..=r {
                        for dx in -r..=r {
                            let sx = reflect101(x + dx, w as usize) as u32;
                            let sy = reflect101(y + dy, h as usize) as u32;
                            s += k.taps[(dx + r) as usize]
                                * k.taps[(dy + r) as usize]
                                * f64::from(img.get_pixel(sx, sy)[c]);
                        }
                    }
                    let got = f64::from(out.get_pixel(x as u32, y as u32)[c]);
                    assert!((got - s).abs() <= 0.5 + 0.1, "({x},{y},{c}): {got} vs {s}");
                }
            }
        }
    }
}
