//! Motion blur (the paper's third noise): the image averaged along a line segment of a given
//! length and angle, as a camera moving during the exposure would record it.
//!
//! The kernel is built sub-pixel accurately: the segment `t·(cos a, −sin a)`, `|t| ≤ L/2`, is sampled
//! at 8 points per pixel of length (midpoint rule) and each sample is splatted bilinearly onto the
//! integer grid, so the kernel is the segment convolved with a one-pixel tent — any angle, any
//! real length, centred on the pixel. Weights are rounded to integers summing to exactly 2^16 (the
//! image's mean is preserved bit-exactly) and applied as a sparse 2-D correlation over whole rows
//! of a reflect-101 padded copy: for each output block, one multiply-add per kernel tap, u32 lanes
//! the compiler vectorises. The kernel is point-symmetric, so correlation = convolution.

use crate::border::{pad_row_rgb, quantize_weights, reflect101};
use image::RgbImage;
use std::collections::BTreeMap;

const BITS: u32 = 16;
const LANES: usize = 32;
const SAMPLES_PER_PX: f64 = 8.0;

/// A motion-blur kernel: integer offsets `(dx, dy)` (pixels, v down) with real weights summing to 1.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionKernel {
    pub length_px: f64,
    /// Counter-clockwise from the +u axis as the image is displayed (0° horizontal, 90° vertical).
    pub angle_deg: f64,
    pub taps: Vec<(i32, i32, f64)>,
}

impl MotionKernel {
    pub fn new(length_px: f64, angle_deg: f64) -> Self {
        let len = if length_px.is_finite() { length_px.max(0.0) } else { 0.0 };
        let a = angle_deg.to_radians();
        let (dir_u, dir_v) = (a.cos(), -a.sin());
        let n = ((len * SAMPLES_PER_PX).ceil() as usize).max(1);
        let mut acc: BTreeMap<(i32, i32), f64> = BTreeMap::new();
        for j in 0..n {
            let t = if n == 1 { 0.0 } else { -len / 2.0 + len * (j as f64 + 0.5) / n as f64 };
            let (x, y) = (t * dir_u, t * dir_v);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let (x0, y0) = (x0 as i32, y0 as i32);
            for (dx, dy, wgt) in
                [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)]
            {
                if wgt > 1e-12 {
                    *acc.entry((x0 + dx, y0 + dy)).or_default() += wgt / n as f64;
                }
            }
        }
        MotionKernel { length_px, angle_deg, taps: acc.into_iter().map(|((x, y), w)| (x, y, w)).collect() }
    }

    /// The largest |offset| of any tap: the padding the convolution needs.
    pub fn reach(&self) -> usize {
        self.taps.iter().map(|&(x, y, _)| x.unsigned_abs().max(y.unsigned_abs())).max().unwrap_or(0) as usize
    }
}

/// Blur `img` along a segment of `length_px` pixels at `angle_deg` (see [`MotionKernel`]).
pub fn motion_blur(img: &RgbImage, length_px: f64, angle_deg: f64) -> RgbImage {
    let kernel = MotionKernel::new(length_px, angle_deg);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { convolve_avx2(img, &kernel) };
    }
    convolve_portable(img, &kernel, false)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn convolve_avx2(img: &RgbImage, kernel: &MotionKernel) -> RgbImage {
    convolve_portable(img, kernel, true)
}

/// `(a · w) >> 16`: one `pmulhuw` lane.
#[inline(always)]
fn mulhi(a: u16, w: u16) -> u16 {
    ((u32::from(a) * u32::from(w)) >> 16) as u16
}

/// Above this many taps the 16-bit sums' truncation could reach half a level: use u32 lanes.
const MAX_TAPS_U16: usize = 250;

#[inline(always)]
fn convolve_portable(img: &RgbImage, kernel: &MotionKernel, avx2: bool) -> RgbImage {
    let (width, height) = img.dimensions();
    let (w, h) = (width as usize, height as usize);
    let mut out = RgbImage::new(width, height);
    if w == 0 || h == 0 {
        return out;
    }
    let pad = kernel.reach();
    let n = 3 * w;
    let stride = 3 * (w + 2 * pad);
    let weights = quantize_weights(&kernel.taps.iter().map(|t| t.2).collect::<Vec<_>>(), 1 << BITS);
    // Taps as (row offset dy + pad, byte offset of column dx + pad, weight); zero weights dropped.
    let taps: Vec<(usize, usize, u32)> = kernel
        .taps
        .iter()
        .zip(&weights)
        .filter(|(_, w)| **w > 0)
        .map(|(&(dx, dy, _), &wq)| {
            ((pad as i64 + i64::from(dy)) as usize, 3 * (pad as i64 + i64::from(dx)) as usize, wq)
        })
        .collect();
    if taps.len() == 1 && taps[0].2 == 1 << BITS {
        return img.clone();
    }
    let src = img.as_raw();
    let dst = &mut *out;
    let mut row_buf = Vec::with_capacity(stride);
    let ring_len = 2 * pad + 1;
    if taps.len() <= MAX_TAPS_U16 {
        // 16-bit lanes: rows widened to `x << 8`, `(x·256·w) >> 16` = x·w/256, sums ≤ 255·256.
        // Truncation loses < 1 unit (1/256 level) per tap, half on average: given back below.
        let taps16: Vec<(usize, usize, u16)> = taps.iter().map(|&(r, c, w)| (r, c, w as u16)).collect();
        let round = 128u16 + (taps16.len() as u16).div_ceil(2);
        let mut ring = vec![0u16; ring_len * stride];
        let mut fill = |j: usize, ring: &mut [u16]| {
            let y = reflect101(j as isize - pad as isize, h);
            pad_row_rgb(&src[y * n..(y + 1) * n], pad, &mut row_buf);
            let slot = (j % ring_len) * stride;
            for (d, &s) in ring[slot..slot + stride].iter_mut().zip(row_buf.iter()) {
                *d = u16::from(s) << 8;
            }
        };
        for j in 0..2 * pad {
            fill(j, &mut ring);
        }
        let mut offs: Vec<(usize, u16)> = vec![(0, 0); taps16.len()];
        for y in 0..h {
            fill(y + 2 * pad, &mut ring);
            // Virtual row of tap (dy) for output row y: y + pad + dy.
            for (o, &(r, c, wq)) in offs.iter_mut().zip(&taps16) {
                *o = (((y + r) % ring_len) * stride + c, wq);
            }
            let out_row = &mut dst[y * n..(y + 1) * n];
            let mut i = 0;
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: only called with avx2 = true after the CPU check in `motion_blur`.
                i = unsafe { crate::simd::motion_row(&ring, &offs, round, out_row) };
            }
            let _ = avx2;
            while i + LANES <= n {
                let mut acc = [round; LANES];
                for &(off, wq) in &offs {
                    let s = &ring[off + i..off + i + LANES];
                    for l in 0..LANES {
                        acc[l] = acc[l].wrapping_add(mulhi(s[l], wq));
                    }
                }
                for l in 0..LANES {
                    out_row[i + l] = (acc[l] >> 8).min(255) as u8;
                }
                i += LANES;
            }
            for i in i..n {
                let mut acc = round;
                for &(off, wq) in &offs {
                    acc = acc.wrapping_add(mulhi(ring[off + i], wq));
                }
                out_row[i] = (acc >> 8).min(255) as u8;
            }
        }
        return out;
    }
    // Very long kernels: u32 lanes over a reflect-101 padded copy, exact up to the final rounding.
    let mut padded = vec![0u8; stride * (h + 2 * pad)];
    for j in 0..h + 2 * pad {
        let y = reflect101(j as isize - pad as isize, h);
        pad_row_rgb(&src[y * n..(y + 1) * n], pad, &mut row_buf);
        padded[j * stride..(j + 1) * stride].copy_from_slice(&row_buf);
    }
    let taps32: Vec<(usize, u32)> = taps.iter().map(|&(r, c, w)| (r * stride + c, w)).collect();
    let round = 1u32 << (BITS - 1);
    for y in 0..h {
        let base = y * stride;
        let out_row = &mut dst[y * n..(y + 1) * n];
        for (i, o) in out_row.iter_mut().enumerate() {
            let mut acc = round;
            for &(off, wq) in &taps32 {
                acc += wq * u32::from(padded[base + off + i]);
            }
            *o = (acc >> BITS) as u8;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// Weighted centroid, length along the asked direction (√12·σ of a uniform segment), spread
    /// across it, and the principal-axis angle of an image's red channel.
    fn moments(img: &RgbImage) -> (f64, f64, f64, f64, f64, f64) {
        let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for (x, y, p) in img.enumerate_pixels() {
            let v = f64::from(p[0]);
            s += v;
            sx += v * f64::from(x);
            sy += v * f64::from(y);
        }
        let (mx, my) = (sx / s, sy / s);
        let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
        for (x, y, p) in img.enumerate_pixels() {
            let v = f64::from(p[0]) / s;
            let (dx, dy) = (f64::from(x) - mx, f64::from(y) - my);
            cxx += v * dx * dx;
            cyy += v * dy * dy;
            cxy += v * dx * dy;
        }
        // Eigen-decomposition of the 2×2 covariance.
        let tr = cxx + cyy;
        let det = cxx * cyy - cxy * cxy;
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
        // Angle of the major axis, counter-clockwise on screen (v down ⇒ negate dy).
        let ang = (0.5 * (-2.0 * cxy).atan2(cxx - cyy)).to_degrees();
        (s, mx, my, l1, l2, ang)
    }

    #[test]
    fn impulse_becomes_a_line_of_the_right_length_and_angle_with_its_sum_kept() {
        let (w, h) = (61u32, 61u32);
        for (len, ang) in [(15.0, 0.0), (15.0, 30.0), (21.0, 90.0), (9.5, 135.0), (12.0, -60.0), (19.3, 172.0)] {
            let imp =
                RgbImage::from_fn(w, h, |x, y| if (x, y) == (30, 30) { Rgb([255, 0, 0]) } else { Rgb([0, 0, 0]) });
            let out = motion_blur(&imp, len, ang);
            let (sum, mx, my, l1, l2, got_ang) = moments(&out);
            // Pixel sum: each of the ~2L output pixels rounds by at most 1/2.
            let taps = out.pixels().filter(|p| p[0] > 0).count() as f64;
            assert!((sum - 255.0).abs() <= taps * 0.5, "L={len} a={ang}: sum {sum}");
            assert!((mx - 30.0).abs() < 0.2 && (my - 30.0).abs() < 0.2, "centred: {mx},{my}");
            // A uniform segment of length L has variance L²/12 along it; the tent adds ≤ 1/6.
            let got_len = (12.0 * (l1 - 1.0 / 6.0).max(0.0)).sqrt();
            assert!((got_len - len).abs() < 0.6, "L={len} a={ang}: length {got_len}");
            assert!(l2 < 0.35, "L={len} a={ang}: thin across, var {l2}");
            let mut d = (got_ang - ang).rem_euclid(180.0);
            if d > 90.0 {
                d = 180.0 - d;
            }
            assert!(d < 1.5, "L={len} a={ang}: angle {got_ang}");
            // The far end of the line is lit, beyond it nothing.
            let a = ang.to_radians();
            let end =
                |t: f64| out.get_pixel((30.0 + t * a.cos()).round() as u32, (30.0 - t * a.sin()).round() as u32)[0];
            assert!(end(len / 2.0 - 1.0) > 0, "L={len} a={ang}: end of line dark");
            assert_eq!(end(len / 2.0 + 2.0), 0, "L={len} a={ang}: lit beyond the line");
            assert_eq!(end(-(len / 2.0 + 2.0)), 0);
        }
    }

    #[test]
    fn kernel_weights_sum_to_one_and_are_symmetric() {
        for (len, ang) in [(15.0, 30.0), (3.3, 77.0), (0.0, 0.0), (40.0, 11.0)] {
            let k = MotionKernel::new(len, ang);
            let s: f64 = k.taps.iter().map(|t| t.2).sum();
            assert!((s - 1.0).abs() < 1e-12);
            // Point symmetry about the centre pixel (midpoint samples are symmetric in t).
            let mut map = BTreeMap::new();
            for &(x, y, w) in &k.taps {
                map.insert((x, y), w);
            }
            // The splat of −t is the mirror of the splat of t: floor(−x) = −floor(x) − 1 with the
            // fractional weights swapped.
            for (&(x, y), &w) in &map {
                let m = map.get(&(-x, -y)).copied().unwrap_or(0.0);
                assert!((w - m).abs() < 1e-12, "L={len} a={ang}: ({x},{y}) {w} vs mirror {m}");
            }
            let mx: f64 = k.taps.iter().map(|t| f64::from(t.0) * t.2).sum();
            let my: f64 = k.taps.iter().map(|t| f64::from(t.1) * t.2).sum();
            assert!(mx.abs() < 1e-9 && my.abs() < 1e-9, "L={len} a={ang}: centroid {mx},{my}");
        }
    }

    #[test]
    fn simd_and_portable_paths_give_the_same_bytes() {
        for (w, h) in [(640u32, 40u32), (37, 29)] {
            let img = crate::testimg::corridor_like(w, h, 12);
            for (len, ang) in [(15.0, 30.0), (9.6, 171.0), (22.4, 90.0)] {
                let k = MotionKernel::new(len, ang);
                assert_eq!(convolve_portable(&img, &k, false), motion_blur(&img, len, ang), "{w}x{h} L={len}");
            }
        }
    }

    #[test]
    fn constant_image_stays_constant() {
        for (w, h) in [(1u32, 1u32), (5, 3), (40, 30)] {
            for v in [0u8, 3, 128, 255] {
                let img = RgbImage::from_pixel(w, h, Rgb([v, 255 - v, 77]));
                for (len, ang) in [(15.0, 30.0), (2.5, 90.0), (30.0, 200.0), (0.0, 0.0), (160.0, 33.0)] {
                    assert_eq!(motion_blur(&img, len, ang), img, "{w}x{h} v={v} L={len}");
                }
            }
        }
    }
}
