//! `corridor bench tvs`: TVS throughput, decode excluded (the images are in memory before the
//! clock starts), end to end otherwise (grey conversion, LSD, VP, median, ω). Measured on
//! `synth` corridors (textured floors, doors, lights, people: many segments, like photographs)
//! and, for comparison, on the plain drawn corridors of [`super::scene`] (feature `test-support`).

use super::scene::Scene;
use super::{TvsConfig, tvs};
use anyhow::Result;
use corridor_core::camera::{Intrinsics, Pixel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Drawn corridors of `w`×`h` with their VP spread over the frame's central part, some clutter.
fn images(w: u32, h: u32, n: usize) -> Vec<image::RgbImage> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7715);
    (0..n)
        .map(|_| {
            let (fw, fh) = (f64::from(w), f64::from(h));
            let vp = Pixel::new(rng.random_range(0.2 * fw..0.8 * fw), rng.random_range(0.35 * fh..0.6 * fh));
            Scene::random(w, h, vp, 10, &mut rng).render()
        })
        .collect()
}

/// Images per second over at least `min_time`, processing the set with `each`.
fn rate(imgs: &[image::RgbImage], min_time: Duration, each: impl Fn(&[image::RgbImage])) -> f64 {
    each(imgs); // warm-up
    let t = Instant::now();
    let mut done = 0usize;
    while t.elapsed() < min_time {
        each(imgs);
        done += imgs.len();
    }
    done as f64 / t.elapsed().as_secs_f64()
}

/// The 640×480 `synth` images the one-core figures use (also written out for OpenCV's LSD by
/// `corridor bench tvs --compare-opencv`, so both run on the same pictures).
pub const VGA_IMAGES: u32 = 16;

/// `(key, img/s)`: one core at 640×480 on synth images (the acceptance figure), the same with
/// the images' intrinsics (calibrated Manhattan search), one core at 320×240 and on drawn
/// 640×480 corridors, and synth 640×480 across images in the caller's pool.
/// `synth_images(w, h, n)` gives `n` reliable `synth` corridors of `w`×`h` with their
/// intrinsics (the caller renders them: corridor-tvs does not depend on the renderer).
pub fn measure(
    synth_images: impl Fn(u32, u32, u32) -> Result<Vec<(image::RgbImage, Intrinsics)>>,
) -> Result<Vec<(String, f64)>> {
    let cfg = TvsConfig::default();
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let serial = |imgs: &[image::RgbImage]| {
        for img in imgs {
            std::hint::black_box(tvs(img, &cfg).is_ok());
        }
    };
    let (vga, vga_k): (Vec<_>, Vec<_>) = synth_images(640, 480, VGA_IMAGES)?.into_iter().unzip();
    let qvga: Vec<_> = synth_images(320, 240, 16)?.into_iter().map(|x| x.0).collect();
    let drawn = images(640, 480, 16);
    let t = Duration::from_millis(1500);
    let calibrated: Vec<TvsConfig> = vga_k.iter().map(|k| TvsConfig { intrinsics: Some(*k), ..cfg.clone() }).collect();
    let one_cal = single.install(|| {
        rate(&vga, t, |imgs| {
            for (img, c) in imgs.iter().zip(&calibrated) {
                std::hint::black_box(tvs(img, c).is_ok());
            }
        })
    });
    let one_qvga = single.install(|| rate(&qvga, t, serial));
    let one_drawn = single.install(|| rate(&drawn, t, serial));
    let pool_vga = rate(&vga, t, |imgs| {
        imgs.par_iter().for_each(|img| {
            std::hint::black_box(tvs(img, &cfg).is_ok());
        })
    });
    // The acceptance figure last, so that `--compare-opencv`'s OpenCV run follows it closely:
    // this machine's speed drifts over seconds.
    let one_vga = single.install(|| rate(&vga, t, serial));
    Ok(vec![
        ("tvs_640x480_1thread".into(), one_vga),
        ("tvs_640x480_calibrated_1thread".into(), one_cal),
        ("tvs_320x240_1thread".into(), one_qvga),
        ("tvs_640x480_drawn_1thread".into(), one_drawn),
        ("tvs_640x480_pool".into(), pool_vga),
    ])
}
