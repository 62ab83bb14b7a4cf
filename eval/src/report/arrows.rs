//! A strip of test images with steering arrows drawn as in the paper's qualitative figure:
//! ground truth black, CNN green, TVS yellow, each rising from the bottom centre of the image
//! (where the wheelchair is) and leaning right for a clockwise (right) turn.
//!
//! The lean is atan(ω · 1 s): the heading the chair would turn through in one second, squashed so
//! that no arrow ever points sideways or down however large ω is.

use image::{Rgb, RgbImage, imageops};
use imageproc::drawing::{draw_hollow_polygon_mut, draw_line_segment_mut, draw_polygon_mut};
use imageproc::point::Point;

pub const GT_RGB: Rgb<u8> = Rgb([0, 0, 0]);
pub const CNN_RGB: Rgb<u8> = Rgb([0, 200, 70]);
pub const TVS_RGB: Rgb<u8> = Rgb([255, 215, 0]);

/// One image of the strip and the three steering commands drawn on it.
pub struct Tile<'a> {
    pub image: &'a RgbImage,
    pub truth: f64,
    pub cnn: f64,
    /// `None` where TVS returned NIL: a yellow cross marks the origin instead of an arrow.
    pub tvs: Option<f64>,
}

/// The angle from straight up, radians, positive = leaning right (clockwise).
pub fn arrow_lean(omega: f64) -> f64 {
    omega.atan()
}

/// The outline of an arrow of `length` px and shaft `width` px from `origin`, leaning by `lean`.
/// Returned as 7 points (shaft left base, shaft left top, head left, tip, head right, shaft
/// right top, shaft right base), never closed (imageproc closes polygons itself).
pub fn arrow_polygon(origin: (f64, f64), lean: f64, length: f64, width: f64) -> [(f64, f64); 7] {
    // Direction of the arrow (up is −v) and its right-hand normal, in image coordinates.
    let (dx, dy) = (lean.sin(), -lean.cos());
    let (nx, ny) = (-dy, dx);
    let head_len = (length * 0.3).max(width * 2.0);
    let head_half = width * 1.6;
    let shaft = length - head_len;
    let at = |along: f64, across: f64| (origin.0 + dx * along + nx * across, origin.1 + dy * along + ny * across);
    [
        at(0.0, -width / 2.0),
        at(shaft, -width / 2.0),
        at(shaft, -head_half),
        at(length, 0.0),
        at(shaft, head_half),
        at(shaft, width / 2.0),
        at(0.0, width / 2.0),
    ]
}

/// Draw one arrow, filled, with a dark outline so a yellow or green arrow reads on any floor.
pub fn draw_arrow(img: &mut RgbImage, origin: (f64, f64), omega: f64, length: f64, width: f64, colour: Rgb<u8>) {
    let poly = arrow_polygon(origin, arrow_lean(omega), length, width);
    let ipoly: Vec<Point<i32>> = poly.iter().map(|&(x, y)| Point::new(x.round() as i32, y.round() as i32)).collect();
    // imageproc panics on a polygon whose first and last points coincide; a tiny arrow rounds to
    // one; skip it rather than draw nothing wrong.
    if ipoly.first() == ipoly.last() {
        return;
    }
    draw_polygon_mut(img, &ipoly, colour);
    if colour != GT_RGB {
        let fpoly: Vec<Point<f32>> = poly.iter().map(|&(x, y)| Point::new(x as f32, y as f32)).collect();
        draw_hollow_polygon_mut(img, &fpoly, Rgb([30, 30, 30]));
    }
}

/// A thick × centred at `c` with arms of half-length `r`: where TVS returned NIL.
fn draw_nil_cross(img: &mut RgbImage, c: (f64, f64), r: f64, colour: Rgb<u8>) {
    let (x, y, r) = (c.0 as f32, c.1 as f32, r as f32);
    for d in [-1.0f32, 0.0, 1.0] {
        draw_line_segment_mut(img, (x - r + d, y - r), (x + r + d, y + r), colour);
        draw_line_segment_mut(img, (x - r + d, y + r), (x + r + d, y - r), colour);
    }
}

/// Resize each image to `height` px (keeping its aspect), draw its arrows, and lay the tiles out
/// left to right with a 6 px white gap.
pub fn strip(tiles: &[Tile<'_>], height: u32) -> RgbImage {
    let gap = 6;
    let scaled: Vec<RgbImage> = tiles
        .iter()
        .map(|t| {
            let (w, h) = t.image.dimensions();
            let width = ((f64::from(w) * f64::from(height) / f64::from(h.max(1))).round() as u32).max(1);
            let mut img = imageops::resize(t.image, width, height, imageops::FilterType::Triangle);
            let origin = (f64::from(width) / 2.0, f64::from(height) - 4.0);
            let len = f64::from(height) * 0.5;
            let unit = (f64::from(height) / 40.0).max(2.0);
            // Widest first, so all three show where they overlap.
            draw_arrow(&mut img, origin, t.truth, len, unit * 2.4, GT_RGB);
            draw_arrow(&mut img, origin, t.cnn, len * 0.9, unit * 1.5, CNN_RGB);
            match t.tvs {
                Some(w) => draw_arrow(&mut img, origin, w, len * 0.8, unit * 0.8, TVS_RGB),
                None => draw_nil_cross(&mut img, (origin.0, origin.1 - len * 0.4), unit * 2.5, TVS_RGB),
            }
            img
        })
        .collect();
    let total: u32 = scaled.iter().map(|i| i.width()).sum::<u32>() + gap * (scaled.len().saturating_sub(1) as u32);
    let mut out = RgbImage::from_pixel(total.max(1), height, Rgb([255, 255, 255]));
    let mut x = 0;
    for img in &scaled {
        imageops::replace(&mut out, img, i64::from(x), 0);
        x += img.width() + gap;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrows_lean_right_for_a_right_turn_and_stay_upward() {
        assert_eq!(arrow_lean(0.0), 0.0);
        assert!((arrow_lean(1.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!(arrow_lean(-1e9) > -std::f64::consts::FRAC_PI_2);
        // ω = 0: the tip is straight above the origin at the full length.
        let p = arrow_polygon((50.0, 100.0), 0.0, 40.0, 4.0);
        assert_eq!(p[3], (50.0, 60.0));
        assert_eq!((p[0], p[6]), ((48.0, 100.0), (52.0, 100.0)));
        // ω = +1 (turn right, 45°): the tip is up and to the right by 40/√2.
        let q = arrow_polygon((50.0, 100.0), arrow_lean(1.0), 40.0, 4.0);
        let s = 40.0 / 2f64.sqrt();
        assert!((q[3].0 - (50.0 + s)).abs() < 1e-9 && (q[3].1 - (100.0 - s)).abs() < 1e-9, "{q:?}");
    }

    /// Draw a strip over grey images and find each colour where its arrow must be: a right turn's
    /// green arrow right of centre, a left turn's black arrow left of centre, a NIL cross in
    /// yellow on the centre line.
    #[test]
    fn strip_draws_each_arrow_on_its_side() {
        let img = RgbImage::from_pixel(100, 80, Rgb([128, 128, 128]));
        let tiles = [
            Tile { image: &img, truth: -1.5, cnn: 1.5, tvs: None },
            Tile { image: &img, truth: 0.0, cnn: 0.0, tvs: Some(0.0) },
        ];
        let s = strip(&tiles, 80);
        assert_eq!(s.dimensions(), (100 + 6 + 100, 80));
        let columns = |c: Rgb<u8>, x0: u32, x1: u32| -> Vec<u32> {
            (x0..x1).filter(|&x| (0..80).any(|y| *s.get_pixel(x, y) == c)).collect()
        };
        let green = columns(CNN_RGB, 0, 100);
        let black = columns(GT_RGB, 0, 100);
        assert!(green.iter().filter(|&&x| x > 60).count() > 5, "{green:?}");
        assert!(black.iter().filter(|&&x| x < 40).count() > 5, "{black:?}");
        let cross = columns(TVS_RGB, 0, 100);
        assert!(cross.len() > 8 && cross.iter().all(|&x| (38..=62).contains(&x)), "{cross:?}");
        // Second tile: everything vertical at its centre (x = 106 + 50).
        let yellow = columns(TVS_RGB, 106, 206);
        assert!(!yellow.is_empty() && yellow.iter().all(|&x| (150..=162).contains(&x)), "{yellow:?}");
        // The gap stays white.
        assert!((0..80).all(|y| *s.get_pixel(102, y) == Rgb([255, 255, 255])));
    }
}
