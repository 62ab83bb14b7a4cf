//! A deterministic corridor-like test picture (perspective floor, walls, a door, texture and sensor
//! noise), for the bench and the tests: blur and JPEG cost depend on content, so a flat image
//! would flatter them.

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn corridor_like(width: u32, height: u32, seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (f64::from(width), f64::from(height));
    let (vx, vy) = (0.55 * w, 0.42 * h);
    RgbImage::from_fn(width, height, |x, y| {
        let (u, v) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
        // Floor below the two floor–wall edges through the VP, ceiling above, walls beside.
        let left_edge = vx + (v - vy) * (-(vx) / (h - vy));
        let right_edge = vx + (v - vy) * ((w - vx) / (h - vy));
        let base: [f64; 3] = if v > vy && u > left_edge && u < right_edge {
            let tile = (((u - vx) / (v - vy + 1.0) * 4.0).floor() as i64 + ((40.0 / (v - vy + 1.0)).floor() as i64))
                .rem_euclid(2);
            if tile == 0 { [150.0, 140.0, 120.0] } else { [120.0, 112.0, 96.0] }
        } else if v < vy - (vy - 0.0) * (u - vx).abs() / w * 0.8 {
            [210.0, 210.0, 205.0]
        } else if (u - 0.2 * w).abs() < 0.04 * w && v > 0.3 * h && v < 0.75 * h {
            [90.0, 60.0, 40.0]
        } else {
            [180.0 - 40.0 * (u / w), 175.0, 160.0 + 30.0 * (v / h)]
        };
        let n: f64 = rng.random_range(-6.0..6.0);
        Rgb(base.map(|c| (c + n).clamp(0.0, 255.0) as u8))
    })
}
