//! The 32-bit path of the Gaussian blur, for large kernels (radius > 24) where the 16-bit path's
//! truncation could add up: u8 × u32 weights summing to 2^16, u16 intermediate with 8 fractional
//! bits, u32 vertical sums. Slower (u32 lanes), exact to ±0.5 level + 0.01 at any radius.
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
use crate::gaussian::GaussianKernel;
use image::RgbImage;

/// Horizontal weights sum to 2^16; the intermediate keeps 8 fractional bits (≤ 255·256 < 2^16).
const H_BITS: u32 = 16;
/// Vertical weights sum to 2^15: 65280 · 2^15 + rounding < 2^32, so the u32 sum cannot overflow.
const V_BITS: u32 = 15;
/// Lanes per inner block: two AVX2 registers of u32.
const LANES: usize = 16;

/// Blur with `kernel` (any radius).
pub fn blur(img: &RgbImage, kernel: &GaussianKernel) -> RgbImage {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { blur_avx2(img, kernel) };
    }
    blur_portable(img, kernel)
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

    #[test]
    fn wide_path_keeps_constants_and_matches_the_16_bit_path() {
        let img = RgbImage::from_pixel(40, 30, Rgb([255, 0, 131]));
        assert_eq!(blur(&img, &GaussianKernel::new(9.0)), img);
        let tex = crate::testimg::corridor_like(64, 48, 3);
        let k = GaussianKernel::new(3.0);
        let (a, b) = (blur(&tex, &k), crate::gaussian_blur(&tex, 3.0));
        let worst = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
        assert!(worst <= 1, "paths differ by {worst} levels");
    }
}
