//! `corridor bench augment`: images per second of each noise operator at 640×480 RGB8, in memory
//! (JPEG: encode + decode), run over the current rayon pool (so `--threads 1` is per core).
//!
//! Each figure is the best of several short batches: the machine is shared, and the best batch is
//! the one least disturbed by other work.

use crate::gaussian::gaussian_blur;
use crate::jpeg::jpeg_round_trip;
use crate::motion::motion_blur;
use crate::testimg::corridor_like;
use image::RgbImage;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Batches per figure, and the wall time each batch aims at.
const BATCHES: usize = 15;
const BATCH_TARGET: Duration = Duration::from_millis(60);

/// An operator under test.
type Op<'a> = &'a (dyn Fn(&RgbImage) -> RgbImage + Sync);

/// `(key, img/s)` for each operator: `gaussian_sigma1`, `gaussian_sigma3`, `motion_len15`, `jpeg_q25`.
pub fn bench() -> Vec<(String, f64)> {
    let img = corridor_like(640, 480, 1);
    let ops: [(&str, Op); 4] = [
        ("gaussian_sigma1", &|i| gaussian_blur(i, 1.0)),
        ("gaussian_sigma3", &|i| gaussian_blur(i, 3.0)),
        ("motion_len15", &|i| motion_blur(i, 15.0, 30.0)),
        ("jpeg_q25", &|i| jpeg_round_trip(i, 25).unwrap_or_else(|_| i.clone())),
    ];
    ops.iter().map(|(key, op)| (key.to_string(), images_per_second(&img, op))).collect()
}

/// Best-of-`BATCHES` throughput of `op` over the current pool.
pub fn images_per_second(img: &RgbImage, op: Op) -> f64 {
    let threads = rayon::current_num_threads();
    // Calibrate: how many images fit in one batch.
    let t = Instant::now();
    std::hint::black_box(op(img));
    let one = t.elapsed().max(Duration::from_micros(50));
    let per_batch = ((BATCH_TARGET.as_secs_f64() / one.as_secs_f64()) as usize * threads).clamp(threads, 100_000);
    let mut best = 0.0f64;
    for _ in 0..BATCHES {
        let t = Instant::now();
        (0..per_batch).into_par_iter().for_each(|_| {
            std::hint::black_box(op(std::hint::black_box(img)));
        });
        best = best.max(per_batch as f64 / t.elapsed().as_secs_f64());
    }
    best
}
