//! Gaussian blur (the paper's "mild" and "strong" blur noises): a separable, fixed-point kernel.
//!
//! Why fixed point: integer sums are exact, so the output is the same byte for byte whatever the
//! SIMD width, thread count or machine, and `u8 → u32` multiply-adds over contiguous rows are what
//! the compiler vectorises best. The horizontal pass writes a `u16` row with 8 fractional bits
//! into a ring of `2r + 1` rows (it stays in L1/L2), the vertical pass combines whole rows of the
//! ring without a transpose. Both kernels are folded (`w·(a + b)`) because a Gaussian is symmetric.
//!
//! The kernel is the sampled Gaussian `g(k) = exp(−k²/2σ²)`, `|k| ≤ ⌈3σ⌉` (OpenCV's size for
//! 8-bit images), normalised to sum 1; borders are reflect-101 (OpenCV's default).

use crate::border::{pad_row_rgb, reflect101};
use image::RgbImage;

/// Horizontal weights sum to 2^16; the intermediate keeps 8 fractional bits (≤ 255·256 < 2^16).
const H_BITS: u32 = 16;
/// Vertical weights sum to 2^15: 65280 · 2^15 + rounding < 2^32, so the u32 sum cannot overflow.
const V_BITS: u32 = 15;
/// Lanes per inner block: two AVX2 registers of u32.
const LANES: usize = 16;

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
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { blur_avx2(img, &kernel) };
    }
    blur_portable(img, &kernel)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn blur_avx2(img: &RgbImage, kernel: &GaussianKernel) -> RgbImage {
    blur_portable(img, kernel)
}

#[inline(always)]
fn blur_portable(img: &RgbImage, kernel: &GaussianKernel) -> RgbImage {
    let (width, height) = img.dimensions();
    let (w, h) = (width as usize, height as usize);
    let mut out = RgbImage::new(width, height);
    if w == 0 || h == 0 {
        return out;
    }
    let r = kernel.radius;
    let wh = kernel.folded_fixed(H_BITS);
    let wv = kernel.folded_fixed(V_BITS);
    let n = 3 * w;
    let ring_len = 2 * r + 1;
    let mut ring = vec![0u16; ring_len * n];
    let mut padded = Vec::with_capacity(3 * (w + 2 * r));
    let src = img.as_raw();
    // Virtual row j (0 ≤ j < h + 2r) is source row reflect101(j − r); it lives in ring slot j mod (2r+1).
    let mut fill = |j: usize, ring: &mut [u16]| {
        let y = reflect101(j as isize - r as isize, h);
        pad_row_rgb(&src[y * n..(y + 1) * n], r, &mut padded);
        let slot = j % ring_len;
        horizontal_row(&padded, &wh, r, &mut ring[slot * n..(slot + 1) * n]);
    };
    for j in 0..2 * r {
        fill(j, &mut ring);
    }
    let dst = &mut *out;
    for y in 0..h {
        fill(y + 2 * r, &mut ring);
        vertical_row(&ring, n, ring_len, y, &wv, r, &mut dst[y * n..(y + 1) * n]);
    }
    out
}

/// One padded row (`r` reflected pixels each side) → `u16` with 8 fractional bits.
#[inline(always)]
fn horizontal_row(padded: &[u8], w: &[u32], r: usize, out: &mut [u16]) {
    let n = out.len();
    let c0 = 3 * r;
    let shift = H_BITS - 8;
    let round = 1u32 << (shift - 1);
    let mut i = 0;
    while i + LANES <= n {
        let mut acc = [0u32; LANES];
        let c: &[u8; LANES] = padded[c0 + i..c0 + i + LANES].try_into().unwrap_or(&[0; LANES]);
        for l in 0..LANES {
            acc[l] = w[0] * u32::from(c[l]);
        }
        for (k, &wk) in w.iter().enumerate().skip(1) {
            let a: &[u8; LANES] = padded[c0 + i - 3 * k..][..LANES].try_into().unwrap_or(&[0; LANES]);
            let b: &[u8; LANES] = padded[c0 + i + 3 * k..][..LANES].try_into().unwrap_or(&[0; LANES]);
            for l in 0..LANES {
                acc[l] += wk * (u32::from(a[l]) + u32::from(b[l]));
            }
        }
        for l in 0..LANES {
            out[i + l] = ((acc[l] + round) >> shift) as u16;
        }
        i += LANES;
    }
    for i in i..n {
        let mut acc = w[0] * u32::from(padded[c0 + i]);
        for (k, &wk) in w.iter().enumerate().skip(1) {
            acc += wk * (u32::from(padded[c0 + i - 3 * k]) + u32::from(padded[c0 + i + 3 * k]));
        }
        out[i] = ((acc + round) >> shift) as u16;
    }
}

/// Output row `y` from the ring rows of virtual rows `y ..= y + 2r` (centre `y + r`).
#[inline(always)]
fn vertical_row(ring: &[u16], n: usize, ring_len: usize, y: usize, w: &[u32], r: usize, out: &mut [u8]) {
    let row = |j: usize| &ring[(j % ring_len) * n..(j % ring_len + 1) * n];
    let centre = row(y + r);
    let pairs: Vec<(&[u16], &[u16])> = (1..=r).map(|k| (row(y + r - k), row(y + r + k))).collect();
    let shift = V_BITS + 8;
    let round = 1u32 << (shift - 1);
    let mut i = 0;
    while i + LANES <= n {
        let mut acc = [0u32; LANES];
        let c: &[u16; LANES] = centre[i..i + LANES].try_into().unwrap_or(&[0; LANES]);
        for l in 0..LANES {
            acc[l] = w[0] * u32::from(c[l]);
        }
        for (k, (ra, rb)) in pairs.iter().enumerate() {
            let wk = w[k + 1];
            let a: &[u16; LANES] = ra[i..i + LANES].try_into().unwrap_or(&[0; LANES]);
            let b: &[u16; LANES] = rb[i..i + LANES].try_into().unwrap_or(&[0; LANES]);
            for l in 0..LANES {
                acc[l] += wk * (u32::from(a[l]) + u32::from(b[l]));
            }
        }
        for l in 0..LANES {
            out[i + l] = ((acc[l] + round) >> shift) as u8;
        }
        i += LANES;
    }
    for i in i..n {
        let mut acc = w[0] * u32::from(centre[i]);
        for (k, (ra, rb)) in pairs.iter().enumerate() {
            acc += w[k + 1] * (u32::from(ra[i]) + u32::from(rb[i]));
        }
        out[i] = ((acc + round) >> shift) as u8;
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
            let f = k.folded_fixed(16);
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
                for sigma in [0.5, 1.0, 3.0, 6.0] {
                    let out = gaussian_blur(&img, sigma);
                    assert_eq!(out, img, "{w}x{h} v={v} σ={sigma}");
                }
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
                    assert!((got - s).abs() <= 0.5 + 0.02, "({x},{y},{c}): {got} vs {s}");
                }
            }
        }
    }
}
