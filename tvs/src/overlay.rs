//! Stage 4 of TVS: the result drawn over the image, to see at a glance what TVS based its answer
//! on. Colours: grey = detected but filtered out, orange = voters that support no chosen VP,
//! yellow = other supporting segments, green / cyan = left / right floor–wall edges, red = the VP,
//! magenta = the median line. A NIL image gets a red frame (and, for a VP outside the frame, its
//! supporting segments in yellow, so the reason can be checked by eye).

use super::Analysis;
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_circle_mut, draw_hollow_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

const GREY: Rgb<u8> = Rgb([128, 128, 128]);
const ORANGE: Rgb<u8> = Rgb([255, 140, 0]);
const YELLOW: Rgb<u8> = Rgb([255, 235, 0]);
const GREEN: Rgb<u8> = Rgb([0, 230, 0]);
const CYAN: Rgb<u8> = Rgb([0, 220, 255]);
const RED: Rgb<u8> = Rgb([255, 0, 0]);
const MAGENTA: Rgb<u8> = Rgb([255, 0, 255]);

/// Clip the segment p→q to the rectangle [lo, hi] (Liang–Barsky); `None` when it misses.
/// Drawing clips first so a line towards a far VP costs the frame's pixels, not the line's.
pub fn clip(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
    let d = [q[0] - p[0], q[1] - p[1]];
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for k in 0..2 {
        // Boundary k: p + t·d stays inside while t·den ≤ num; den < 0 enters, den > 0 leaves.
        for (num, den) in [(p[k] - lo[k], -d[k]), (hi[k] - p[k], d[k])] {
            if den == 0.0 {
                if num < 0.0 {
                    return None;
                }
            } else {
                let t = num / den;
                if den < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    (t0 <= t1).then(|| ([p[0] + t0 * d[0], p[1] + t0 * d[1]], [p[0] + t1 * d[0], p[1] + t1 * d[1]]))
}

fn line(img: &mut RgbImage, s: [f64; 4], c: Rgb<u8>, thick: bool) {
    let hi = [f64::from(img.width()) - 1.0, f64::from(img.height()) - 1.0];
    let Some((p, q)) = clip([s[0], s[1]], [s[2], s[3]], [0.0, 0.0], hi) else { return };
    let offsets: &[(f32, f32)] = if thick { &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] } else { &[(0.0, 0.0)] };
    for (du, dv) in offsets {
        draw_line_segment_mut(img, (p[0] as f32 + du, p[1] as f32 + dv), (q[0] as f32 + du, q[1] as f32 + dv), c);
    }
}

/// The image with the analysis drawn on it.
pub fn draw_overlay(img: &RgbImage, a: &Analysis) -> RgbImage {
    let mut out = img.clone();
    for s in &a.detected {
        line(&mut out, *s, GREY, false);
    }
    for s in &a.kept {
        line(&mut out, s.ends, ORANGE, false);
    }
    match &a.result {
        Ok(f) => {
            for s in &f.segments.other {
                line(&mut out, *s, YELLOW, true);
            }
            for s in &f.segments.left {
                line(&mut out, *s, GREEN, true);
            }
            for s in &f.segments.right {
                line(&mut out, *s, CYAN, true);
            }
            line(&mut out, [f.vp.u, f.vp.v, f.median_point.u, f.median_point.v], MAGENTA, true);
            let (u, v) = (f.vp.u.round() as i32, f.vp.v.round() as i32);
            draw_cross_mut(&mut out, RED, u, v);
            draw_hollow_circle_mut(&mut out, (u, v), 6, RED);
        }
        Err(_) => {
            if let Some(c) = &a.chosen {
                for &i in &c.inliers {
                    line(&mut out, a.kept[i].ends, YELLOW, true);
                }
            }
            let (w, h) = out.dimensions();
            for k in 0..3u32 {
                if w > 2 * k && h > 2 * k {
                    draw_hollow_rect_mut(&mut out, Rect::at(k as i32, k as i32).of_size(w - 2 * k, h - 2 * k), RED);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_inside_part() {
        let (lo, hi) = ([0.0, 0.0], [100.0, 50.0]);
        // Inside: unchanged.
        assert_eq!(clip([10.0, 10.0], [20.0, 30.0], lo, hi), Some(([10.0, 10.0], [20.0, 30.0])));
        // Horizontal through the frame from far outside.
        let (p, q) = clip([-1e6, 25.0], [1e6, 25.0], lo, hi).unwrap();
        assert!((p[0] - 0.0).abs() < 1e-6 && (q[0] - 100.0).abs() < 1e-6 && p[1] == 25.0);
        // Diagonal entering through the left side: v = u + 10 from u = −20 to 60.
        let (p, q) = clip([-20.0, -10.0], [60.0, 70.0], lo, hi).unwrap();
        assert!((p[0] - 0.0).abs() < 1e-9 && (p[1] - 10.0).abs() < 1e-9, "{p:?}");
        assert!((q[0] - 40.0).abs() < 1e-9 && (q[1] - 50.0).abs() < 1e-9, "{q:?}");
        // Entirely outside.
        assert_eq!(clip([-10.0, -10.0], [-5.0, 60.0], lo, hi), None);
    }
}
