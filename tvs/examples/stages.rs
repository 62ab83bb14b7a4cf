//! Where TVS's time goes, per stage, on the PNGs of a folder (one core):
//!
//!     cargo run --release -p corridor-tvs --example stages -- DIR [FX,FY,CX,CY]
use corridor_tvs::{TvsConfig, manhattan, segments, vp};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(args.get(1).map(String::as_str).unwrap_or("."));
    let mut names: Vec<_> = std::fs::read_dir(dir)?.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    names.sort();
    names.truncate(32);
    let imgs: Vec<image::RgbImage> =
        names.iter().map(|p| image::open(p).map(|i| i.to_rgb8())).collect::<Result<_, _>>()?;
    let cfg = TvsConfig::default();
    let mut t = [0.0f64; 6];
    let reps = 3;
    for _ in 0..reps {
        for img in &imgs {
            let (w, h) = img.dimensions();
            let s = Instant::now();
            let det = segments::detect(img, &cfg);
            t[0] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let kept = segments::filter(&det, w, h, &cfg);
            let c = vp::candidates(&kept, w, h, &cfg);
            let _ = vp::choose(&kept, &c, h, &cfg);
            t[1] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let all = segments::filter_any(&det, w, h, &cfg);
            let k = corridor_core::camera::Intrinsics {
                fx: 0.9 * f64::from(w),
                fy: 0.9 * f64::from(w),
                cx: f64::from(w) / 2.0,
                cy: f64::from(h) / 2.0,
            };
            let _ = manhattan::search(&all, &k, corridor_core::camera::ImageSize::new(w, h), &cfg);
            t[2] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let _ = corridor_tvs::tvs(img, &cfg);
            t[3] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let _ = corridor_tvs::tvs(img, &TvsConfig { intrinsics: Some(k), ..cfg.clone() });
            t[4] += s.elapsed().as_secs_f64();
        }
    }
    // LSD variants on the first image set: box-average by 2 then LSD at scale 1 / 0.8.
    let mut tv = [0.0f64; 3];
    for _ in 0..reps {
        for img in &imgs {
            let (w, h) = (img.width() as usize / 2, img.height() as usize / 2);
            let s = Instant::now();
            let mut g = vec![0.0f64; w * h];
            for y in 0..h {
                for x in 0..w {
                    let mut acc = 0.0;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let p = img.get_pixel((2 * x + dx) as u32, (2 * y + dy) as u32);
                        acc += 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]);
                    }
                    g[y * w + x] = acc / 4.0;
                }
            }
            tv[0] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let a = lsdetect::detect(&g, w, h, 1.0).unwrap();
            tv[1] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let b = lsdetect::detect(&g, w, h, 0.8).unwrap();
            tv[2] += s.elapsed().as_secs_f64();
            std::hint::black_box((a, b));
        }
    }
    let n = (imgs.len() * reps) as f64;
    println!(
        "box2 grey {:.2} ms, lsd@1.0 {:.2} ms, lsd@0.8 {:.2} ms",
        1e3 * tv[0] / n,
        1e3 * tv[1] / n,
        1e3 * tv[2] / n
    );
    println!(
        "{} images: detect {:.2} ms, pixel VP {:.2} ms, manhattan {:.2} ms | tvs uncal {:.2} ms, tvs cal {:.2} ms",
        imgs.len(),
        1e3 * t[0] / n,
        1e3 * t[1] / n,
        1e3 * t[2] / n,
        1e3 * t[3] / n,
        1e3 * t[4] / n
    );
    Ok(())
}

#[allow(dead_code)]
fn unused() {}
