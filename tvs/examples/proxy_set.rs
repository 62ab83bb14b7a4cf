//! A harder stand-in for real photographs, made from a `corridor synth` folder: each image gets
//! clutter (posters, cables, signs: random rectangles and 1–3 px lines of any orientation, on
//! walls and floor alike), per-pixel sensor noise (Gaussian, σ = 6 grey levels) and then one of
//! corridor-augment's noises at DESIGN §7's ranges, chosen at random (clean, mild / strong
//! Gaussian, motion blur, JPEG q 8–25). truth.csv and annotations.jsonl are copied unchanged,
//! so the VP truth and the intrinsics hold.
//!
//!     cargo run --release -p corridor-tvs --example proxy_set -- SYNTH_DIR OUT_DIR [SEED]
//!
//! Deterministic: image i's stream is seeded from (SEED, its file name).
use corridor_augment::{NoiseConfig, NoiseParams};
use corridor_schema::Noise;
use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn degrade(img: &RgbImage, rng: &mut ChaCha8Rng) -> RgbImage {
    let (w, h) = img.dimensions();
    let (fw, fh) = (f64::from(w), f64::from(h));
    let mut out = img.clone();
    for _ in 0..rng.random_range(3..9) {
        let (rw, rh) = (rng.random_range(0.03..0.12) * fw, rng.random_range(0.04..0.15) * fh);
        let (x, y) = (rng.random_range(0.0..fw - rw), rng.random_range(0.0..fh - rh));
        let c = Rgb([rng.random(), rng.random(), rng.random()]);
        let r = imageproc::rect::Rect::at(x as i32, y as i32).of_size(rw.max(1.0) as u32, rh.max(1.0) as u32);
        imageproc::drawing::draw_filled_rect_mut(&mut out, r, c);
    }
    for _ in 0..rng.random_range(15..40) {
        let (u, v) = (rng.random_range(0.0..fw), rng.random_range(0.0..fh));
        let a: f64 = rng.random_range(0.0..std::f64::consts::PI);
        let l = rng.random_range(0.03..0.2) * fw;
        let g: u8 = rng.random();
        let thick = rng.random_range(1..=3);
        for t in 0..thick {
            let o = f64::from(t);
            imageproc::drawing::draw_line_segment_mut(
                &mut out,
                ((u + o * a.sin()) as f32, (v - o * a.cos()) as f32),
                ((u + l * a.cos() + o * a.sin()) as f32, (v + l * a.sin() - o * a.cos()) as f32),
                Rgb([g, g, g]),
            );
        }
    }
    for p in out.pixels_mut() {
        // Box–Muller, one draw per pixel shared by the channels (luma noise).
        let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
        let n = 6.0 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        for c in p.0.iter_mut() {
            *c = (f64::from(*c) + n).round().clamp(0.0, 255.0) as u8;
        }
    }
    let noise =
        [Noise::Clean, Noise::GaussianMild, Noise::GaussianStrong, Noise::Motion, Noise::Jpeg][rng.random_range(0..5)];
    NoiseParams::sample(noise, w, &NoiseConfig::default(), rng).apply(&out).expect("noise")
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 3, "usage: proxy_set SYNTH_DIR OUT_DIR [SEED]");
    let (src, dst) = (Path::new(&args[1]), Path::new(&args[2]));
    let seed: u64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    std::fs::create_dir_all(dst.join("images"))?;
    std::fs::copy(src.join("truth.csv"), dst.join("truth.csv"))?;
    // The journal too (same image names), for its intrinsics (`corridor tvs --journal`).
    std::fs::copy(src.join("annotations.jsonl"), dst.join("annotations.jsonl"))?;
    let mut names: Vec<_> =
        std::fs::read_dir(src.join("images"))?.filter_map(|e| e.ok()).map(|e| e.file_name()).collect();
    names.sort();
    for name in names {
        let img = image::open(src.join("images").join(&name))?.to_rgb8();
        let key =
            name.to_string_lossy().bytes().fold(seed, |h, b| h.wrapping_mul(0x100000001b3).wrapping_add(u64::from(b)));
        let out = degrade(&img, &mut ChaCha8Rng::seed_from_u64(key));
        out.save(dst.join("images").join(&name))?;
    }
    Ok(())
}
