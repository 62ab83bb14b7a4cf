//! `corridor bench synth`: images per second of the renderer (classic and realistic look) and of
//! the whole `corridor synth` run (render + encode + atomic write + sha256 + the CSVs), at
//! 320×240, in the current rayon pool.

use super::write::{LookKind, SynthParams, encode, generate, item};
use anyhow::{Context, Result};
use corridor_core::camera::ImageSize;
use corridor_schema::SynthFormat;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::time::Instant;

const SIZE: ImageSize = ImageSize { width: 320, height: 240 };

/// `(key, img/s)` figures.
pub fn measure() -> Result<Vec<(String, f64)>> {
    let mut figures = Vec::new();
    // Images per second rendering every image of `p` (no encoding).
    let render_rate = |p: &SynthParams| -> Result<f64> {
        let t = Instant::now();
        let n = (0..p.count)
            .into_par_iter()
            .map(|i| item(p, i, true).map(|it| it.image.len()))
            .collect::<Result<Vec<_>>>()?
            .len();
        Ok(n as f64 / t.elapsed().as_secs_f64())
    };
    let p = SynthParams::new(48, 1, SIZE);
    figures.push(("render_320x240".to_string(), render_rate(&p)?));

    let t = Instant::now();
    let n = (0..p.count)
        .into_par_iter()
        .map(|i| item(&p, i, true).and_then(|it| encode(&it.image, SynthFormat::Png, 92)))
        .collect::<Result<Vec<_>>>()?
        .len();
    figures.push(("render_png_320x240".to_string(), n as f64 / t.elapsed().as_secs_f64()));

    // The realistic look (issue 14): the same 48 images' worth of rendering.
    let p = SynthParams { look: LookKind::Realistic, ranges: SynthParams::realistic_ranges(), ..p };
    figures.push(("render_realistic_320x240".to_string(), render_rate(&p)?));

    // The acceptance figure of issue 3: `corridor synth --count 200 --size 320x240`, end to end.
    for (format, key) in [(SynthFormat::Png, "synth_200_png_320x240"), (SynthFormat::Jpg, "synth_200_jpg_320x240")] {
        let dir = std::env::temp_dir().join(format!("corridor-bench-synth-{}-{key}", std::process::id()));
        let p = SynthParams { format, ..SynthParams::new(200, 1, SIZE) };
        let t = Instant::now();
        let r = generate(&p, &dir, true, &ProgressBar::hidden());
        let secs = t.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&dir);
        r.with_context(|| format!("bench run in {}", dir.display()))?;
        figures.push((key.to_string(), f64::from(p.count) / secs));
    }
    Ok(figures)
}
