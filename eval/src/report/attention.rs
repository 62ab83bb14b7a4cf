//! Where a heatmap network looked, drawn over the photo (`corridor predict --overlay`): its
//! heat ([`corridor_trainer::attention::Attention`]), a ring at the point its answer was read
//! from, and its steering arrow as the report's strip draws the CNN's ([`super::arrows`]).

use super::arrows::{CNN_RGB, draw_arrow};
use corridor_trainer::attention::Attention;
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_circle_mut};

/// The heat's colours from cold to hot (dark violet, red, orange, pale yellow: matplotlib's
/// inferno at 0.2, 0.5, 0.75, 1), blended over the photo in proportion to the heat.
const RAMP: [[f32; 3]; 4] = [[66.0, 10.0, 104.0], [188.0, 55.0, 84.0], [249.0, 142.0, 9.0], [252.0, 255.0, 164.0]];
/// The ring and cross at the attention's centroid (a colour neither the heat nor the arrow uses).
pub const MARK_RGB: Rgb<u8> = Rgb([0, 255, 255]);
const OUTLINE: Rgb<u8> = Rgb([0, 0, 0]);

fn ramp(t: f32) -> [f32; 3] {
    let t = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f32;
    let i = (t.floor() as usize).min(RAMP.len() - 2);
    let f = t - i as f32;
    std::array::from_fn(|c| RAMP[i][c] * (1.0 - f) + RAMP[i + 1][c] * f)
}

/// `img` with `a`'s heat and centroid ([`draw_heat`]) and the CNN's green arrow for `omega`
/// from the bottom centre, leaning by atan(ω) to the side the chair turns (ω
/// clockwise-positive, rad/s), as in the report's strip.
pub fn draw_attention(img: &RgbImage, a: &Attention, omega: f64) -> RgbImage {
    let mut out = draw_heat(img, a);
    let (w, h) = out.dimensions();
    let unit = (f64::from(h) / 40.0).max(2.0);
    draw_arrow(&mut out, (f64::from(w) / 2.0, f64::from(h) - 4.0), omega, f64::from(h) * 0.3, unit * 1.5, CNN_RGB);
    out
}

/// `img` with `a`'s heat blended over it (opacity up to 0.6 where the weight is highest, none
/// where it is under a twentieth of that) and a cyan cross and ring at the centroid (clamped
/// into the frame): the report's strip draws its arrows over this for a heatmap run.
pub fn draw_heat(img: &RgbImage, a: &Attention) -> RgbImage {
    let (w, h) = img.dimensions();
    let max = a.weights.iter().copied().fold(f32::MIN_POSITIVE, f32::max);
    let mut out = img.clone();
    let (sx, sy) = (a.grid_w as f64 / f64::from(w), a.grid_h as f64 / f64::from(h));
    for (x, y, p) in out.enumerate_pixels_mut() {
        let t = a.weight_at((f64::from(x) + 0.5) * sx, (f64::from(y) + 0.5) * sy) / max;
        if t < 0.05 {
            continue;
        }
        let alpha = 0.6 * t.sqrt();
        for (v, c) in p.0.iter_mut().zip(ramp(t)) {
            *v = (f32::from(*v) * (1.0 - alpha) + c * alpha).round() as u8;
        }
    }
    let [u, v] = a.peak_px(w, h);
    let (u, v) = (u.clamp(0.0, f64::from(w) - 1.0) as i32, v.clamp(0.0, f64::from(h) - 1.0) as i32);
    let r = (f64::from(w.min(h)) / 20.0).max(4.0) as i32;
    for d in [-1, 1] {
        draw_hollow_circle_mut(&mut out, (u, v), r + d, OUTLINE);
    }
    draw_hollow_circle_mut(&mut out, (u, v), r, MARK_RGB);
    draw_cross_mut(&mut out, MARK_RGB, u, v);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// All the weight on the top-left cell of a 4 × 3 grid over a 160 × 120 grey image: heat
    /// there and none in the far corner, the cross's centre at that cell's centre (20, 20), and
    /// the green arrow on the side ω turns (its tip h·0.3 = 36 px from (80, 116), at 45°).
    #[test]
    fn the_overlay_heats_the_peak_cell_and_the_arrow_leans_with_omega() {
        let img = RgbImage::from_pixel(160, 120, Rgb([40, 40, 40]));
        let mut raw = vec![0.0f64; 12];
        raw[0] = 1.0;
        let a = Attention::from_weights(4, 3, &raw);
        let right = draw_attention(&img, &a, 1.0);
        assert_ne!(right.get_pixel(10, 30), img.get_pixel(10, 30));
        assert_eq!(right.get_pixel(150, 60), img.get_pixel(150, 60));
        assert_eq!(*right.get_pixel(20, 20), MARK_RGB);
        // 30 px along the arrow (inside its shaft): right of the centre line for ω = +1.
        let s = 30.0 / 2f64.sqrt();
        let (x, y) = ((80.0 + s).round() as u32, (116.0 - s).round() as u32);
        assert_eq!(*right.get_pixel(x, y), CNN_RGB);
        let left = draw_attention(&img, &a, -1.0);
        assert_eq!(*left.get_pixel(160 - x, y), CNN_RGB);
        assert_eq!(*left.get_pixel(x, y), Rgb([40, 40, 40]));
    }
}
