//! Rendering a realistic corridor and putting it through the camera: HDR ray casting with
//! adaptive supersampling, then auto exposure, bloom, defocus, vignetting, white balance,
//! saturation, a highlight shoulder and gamma, sensor noise and 8-bit quantisation.
//!
//! Each pass is a pure function of the previous buffer; sums that set the exposure run over
//! rows in a fixed order, so the image is byte-identical at any thread count.

use super::RealLook;
use super::shade::{Ctx, shade};
use crate::scene::{CameraFrame, Pose, Scene};
use crate::texture::{Rgb, hash01};
use corridor_core::camera::ImageSize;
use image::RgbImage;
use rayon::prelude::*;

/// HDR values are clamped here before averaging (keeps one light from dominating a pixel).
const HDR_MAX: f32 = 24.0;
/// Supersample a pixel when its compressed value differs from a neighbour's by more than this.
const EDGE_CONTRAST: f32 = 0.035;

fn compress(c: Rgb) -> Rgb {
    [c[0].clamp(0.0, 2.0).sqrt(), c[1].clamp(0.0, 2.0).sqrt(), c[2].clamp(0.0, 2.0).sqrt()]
}

fn clamp_hdr(c: Rgb) -> Rgb {
    [c[0].clamp(0.0, HDR_MAX), c[1].clamp(0.0, HDR_MAX), c[2].clamp(0.0, HDR_MAX)]
}

/// Render `scene` (whose look is `real`) from `pose`.
pub fn render(scene: &Scene, real: &RealLook, pose: &Pose, size: ImageSize, supersampling: u32) -> RgbImage {
    let cam = CameraFrame::new(pose, size).with_lens(real.cam.lens);
    let ctx = Ctx::new(scene, real);
    let ss = supersampling.max(1);
    let (w, h) = (size.width as usize, size.height as usize);
    let fp_pixel = 1.0 / cam.k.fx;
    let mut centre = vec![[0f32; 3]; w * h];
    centre.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let v = j as f64 + 0.5;
        for (i, c) in row.iter_mut().enumerate() {
            *c = clamp_hdr(shade(&ctx, cam.origin, cam.ray(i as f64 + 0.5, v), 0.0, fp_pixel, true).0);
        }
    });
    let comp: Vec<Rgb> = centre.par_iter().map(|c| compress(*c)).collect();
    let mut hdr = vec![[0f32; 3]; w * h];
    hdr.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let fp_sub = 1.0 / (cam.k.fx * f64::from(ss));
        let inv = 1.0 / (ss * ss) as f32;
        for (i, out) in row.iter_mut().enumerate() {
            let c0 = comp[j * w + i];
            let edge = ss > 1
                && [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|(di, dj)| {
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                        return false;
                    }
                    let n = comp[nj as usize * w + ni as usize];
                    (0..3).any(|k| (n[k] - c0[k]).abs() > EDGE_CONTRAST)
                });
            *out = if edge {
                let mut acc = [0f32; 3];
                for b in 0..ss {
                    let v = j as f64 + (f64::from(b) + 0.5) / f64::from(ss);
                    for a in 0..ss {
                        let u = i as f64 + (f64::from(a) + 0.5) / f64::from(ss);
                        let s = clamp_hdr(shade(&ctx, cam.origin, cam.ray(u, v), 0.0, fp_sub, true).0);
                        for k in 0..3 {
                            acc[k] += s[k];
                        }
                    }
                }
                [acc[0] * inv, acc[1] * inv, acc[2] * inv]
            } else {
                centre[j * w + i]
            };
        }
    });
    develop(hdr, real, size)
}

fn luminance(c: Rgb) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// The camera: exposure, optics, sensor, processing.
pub fn develop(mut hdr: Vec<Rgb>, real: &RealLook, size: ImageSize) -> RgbImage {
    let cam = &real.cam;
    let (w, h) = (size.width as usize, size.height as usize);
    // Auto exposure: the mean of luminance (clamped, so a window does not black out the rest
    // entirely) is brought to the target, then offset by the exposure error. Target 0: fixed.
    let exposure = if cam.target > 0.0 {
        let row_sums: Vec<f64> =
            hdr.par_chunks(w).map(|row| row.iter().map(|c| f64::from(luminance(*c).min(3.0))).sum()).collect();
        let mean = (row_sums.iter().sum::<f64>() / (w * h) as f64).max(1e-4) as f32;
        cam.target / mean * 2f32.powf(cam.exposure_ev)
    } else {
        2f32.powf(cam.exposure_ev)
    };
    hdr.par_iter_mut().for_each(|c| *c = [c[0] * exposure, c[1] * exposure, c[2] * exposure]);
    // Bloom: what exceeds full scale glows into its surroundings.
    if cam.bloom > 0.0 {
        let bright: Vec<Rgb> =
            hdr.par_iter().map(|c| [(c[0] - 1.0).max(0.0), (c[1] - 1.0).max(0.0), (c[2] - 1.0).max(0.0)]).collect();
        if bright.iter().any(|c| c[0] + c[1] + c[2] > 0.0) {
            let glow = blur_downsampled(&bright, w, h, cam.bloom_px);
            hdr.par_iter_mut().zip(glow.par_iter()).for_each(|(c, g)| {
                for k in 0..3 {
                    c[k] += cam.bloom * g[k];
                }
            });
        }
    }
    // Defocus.
    if cam.defocus_px > 0.2 {
        hdr = gaussian_blur(&hdr, w, h, cam.defocus_px);
    }
    // Vignetting, white balance, saturation, shoulder, gamma, noise, quantisation.
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    // The display gamma as a table over [0, 1] (the shoulder's range), linearly interpolated.
    let gamma: Vec<f32> = (0..=GAMMA_STEPS).map(|i| (i as f32 / GAMMA_STEPS as f32).powf(cam.gamma)).collect();
    let apply_gamma = |x: f32| {
        let t = x.clamp(0.0, 1.0) * GAMMA_STEPS as f32;
        let i = (t as usize).min(GAMMA_STEPS - 1);
        gamma[i] + (gamma[i + 1] - gamma[i]) * (t - i as f32)
    };
    let mut img = RgbImage::new(size.width, size.height);
    img.par_chunks_mut(w * 3).enumerate().for_each(|(j, row)| {
        for i in 0..w {
            let c = hdr[j * w + i];
            let (du, dv) = (i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
            let vig = 1.0 - cam.vignette * ((du * du + dv * dv) / (cx * cx + cy * cy)) as f32;
            let mut x = [c[0] * cam.tint[0] * vig, c[1] * cam.tint[1] * vig, c[2] * cam.tint[2] * vig];
            let l = luminance(x);
            for v in &mut x {
                *v = (l + (*v - l) * cam.saturation).max(0.0);
                *v = apply_gamma(shoulder(*v));
            }
            let pixel_id = (j * w + i) as i64;
            let luma = noise(cam.noise_seed, pixel_id, 6);
            for k in 0..3 {
                let level = x[k] * 255.0;
                let sigma = cam.read_sigma + cam.shot * level.max(0.0).sqrt();
                let n = (1.0 - cam.chroma) * luma + cam.chroma * noise(cam.noise_seed, pixel_id, k as i64 * 2);
                row[i * 3 + k] = (level + n * sigma).round().clamp(0.0, 255.0) as u8;
            }
        }
    });
    img
}

const GAMMA_STEPS: usize = 1024;

/// Identity up to 0.8, then a smooth roll-off to 1 (continuous slope): highlights compress
/// instead of clipping hard, as a camera's tone curve does.
fn shoulder(x: f32) -> f32 {
    if x <= 0.8 { x } else { 0.8 + 0.2 * (1.0 - (-(x - 0.8) / 0.2).exp()) }
}

/// Zero-mean, unit-variance noise from a hash (sum of two uniforms, triangular, scaled).
fn noise(seed: u64, id: i64, k: i64) -> f32 {
    (hash01(seed, id, k) + hash01(seed, id, k + 1) - 1.0) * 6f32.sqrt()
}

/// Separable Gaussian blur with clamped borders.
pub fn gaussian_blur(src: &[Rgb], w: usize, h: usize, sigma: f32) -> Vec<Rgb> {
    let r = (sigma * 3.0).ceil().max(1.0) as i64;
    let kernel: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let norm: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / norm).collect();
    let mut tmp = vec![[0f32; 3]; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        for (i, out) in row.iter_mut().enumerate() {
            let mut acc = [0f32; 3];
            for (ki, k) in kernel.iter().enumerate() {
                let x = (i as i64 + ki as i64 - r).clamp(0, w as i64 - 1) as usize;
                let s = src[j * w + x];
                for c in 0..3 {
                    acc[c] += s[c] * k;
                }
            }
            *out = acc;
        }
    });
    let mut out = vec![[0f32; 3]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        for (i, o) in row.iter_mut().enumerate() {
            let mut acc = [0f32; 3];
            for (ki, k) in kernel.iter().enumerate() {
                let y = (j as i64 + ki as i64 - r).clamp(0, h as i64 - 1) as usize;
                let s = tmp[y * w + i];
                for c in 0..3 {
                    acc[c] += s[c] * k;
                }
            }
            *o = acc;
        }
    });
    out
}

/// A wide blur done at quarter resolution (box-downsampled, blurred, bilinearly upsampled).
fn blur_downsampled(src: &[Rgb], w: usize, h: usize, sigma: f32) -> Vec<Rgb> {
    let f = 4usize;
    let (sw, sh) = (w.div_ceil(f), h.div_ceil(f));
    let mut small = vec![[0f32; 3]; sw * sh];
    small.par_chunks_mut(sw).enumerate().for_each(|(sj, row)| {
        for (si, out) in row.iter_mut().enumerate() {
            let mut acc = [0f32; 3];
            let mut n = 0.0;
            for j in sj * f..((sj + 1) * f).min(h) {
                for i in si * f..((si + 1) * f).min(w) {
                    let s = src[j * w + i];
                    for c in 0..3 {
                        acc[c] += s[c];
                    }
                    n += 1.0;
                }
            }
            *out = [acc[0] / n, acc[1] / n, acc[2] / n];
        }
    });
    let blurred = gaussian_blur(&small, sw, sh, (sigma / f as f32).max(0.5));
    let mut out = vec![[0f32; 3]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let y = ((j as f32 + 0.5) / f as f32 - 0.5).clamp(0.0, (sh - 1) as f32);
        let (y0, ty) = (y.floor() as usize, y - y.floor());
        let y1 = (y0 + 1).min(sh - 1);
        for (i, o) in row.iter_mut().enumerate() {
            let x = ((i as f32 + 0.5) / f as f32 - 0.5).clamp(0.0, (sw - 1) as f32);
            let (x0, tx) = (x.floor() as usize, x - x.floor());
            let x1 = (x0 + 1).min(sw - 1);
            for c in 0..3 {
                let a = blurred[y0 * sw + x0][c] * (1.0 - tx) + blurred[y0 * sw + x1][c] * tx;
                let b = blurred[y1 * sw + x0][c] * (1.0 - tx) + blurred[y1 * sw + x1][c] * tx;
                o[c] = a * (1.0 - ty) + b * ty;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_the_mean_and_spreads_an_impulse_by_sigma() {
        let (w, h) = (41, 41);
        let mut img = vec![[0f32; 3]; w * h];
        img[20 * w + 20] = [1.0, 2.0, 3.0];
        let b = gaussian_blur(&img, w, h, 2.0);
        let total: f32 = b.iter().map(|c| c[0]).sum();
        assert!((total - 1.0).abs() < 1e-4, "{total}");
        // Second moment along x of the blurred impulse is σ² = 4.
        let var: f32 = (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| b[j * w + i][0] * ((i as f32 - 20.0).powi(2)))
            .sum();
        assert!((var - 4.0).abs() < 0.05, "{var}");
        assert!((b[20 * w + 20][2] / b[20 * w + 20][0] - 3.0).abs() < 1e-4);
    }

    #[test]
    fn the_shoulder_is_continuous_and_never_reaches_past_white() {
        assert_eq!(shoulder(0.5), 0.5);
        assert!((shoulder(0.8 + 1e-4) - (0.8 + 1e-4)).abs() < 1e-5);
        assert!(shoulder(100.0) <= 1.0 && shoulder(100.0) > 0.999);
        assert!(shoulder(1.2) > shoulder(1.0));
    }
}
