//! Run the trained CNN and the TVS baseline over every test and unreliable image of a dataset.
//!
//! Images are decoded (through `load_rgb`, in parallel) a chunk at a time, so memory stays
//! bounded on a large dataset; the CNN predicts each chunk as batches, TVS runs per image in
//! parallel. Results keep metadata.csv's row order, so the output never depends on threads.

use super::score::{CnnAttention, ImageResult, TvsOutcome};
use anyhow::{Context, Result};
use corridor_core::camera::ImageSize;
use corridor_schema::image_io::load_rgb;
use corridor_schema::{MetadataRow, Noise, Split};
use corridor_trainer::Predictor;
use corridor_tvs::{Status, TvsConfig, tvs};
use image::RgbImage;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// How to run inference.
#[derive(Debug, Clone)]
pub struct InferConfig {
    /// Images decoded and predicted at a time.
    pub chunk: usize,
    /// How many clean test images to keep for the arrow strip.
    pub strip: usize,
    pub progress: bool,
}

impl Default for InferConfig {
    fn default() -> Self {
        InferConfig { chunk: 32, strip: 6, progress: true }
    }
}

/// Per-image results in metadata order, and the strip's images with their index in `results`.
pub struct Inferred {
    pub results: Vec<ImageResult>,
    pub strip: Vec<(RgbImage, usize)>,
}

/// The clean test images of the strip: spread evenly over the range of ω (sorted by ω, then by
/// name so ties are stable), so the strip shows left turns, straight and right turns.
pub fn strip_choice(rows: &[&MetadataRow], n: usize) -> Vec<String> {
    let mut clean: Vec<&&MetadataRow> =
        rows.iter().filter(|r| r.split == Split::Test && r.noise == Noise::Clean && r.omega.is_some()).collect();
    clean.sort_by(|a, b| a.omega.unwrap_or(0.0).total_cmp(&b.omega.unwrap_or(0.0)).then(a.file_name.cmp(&b.file_name)));
    if clean.is_empty() || n == 0 {
        return Vec::new();
    }
    let k = n.min(clean.len());
    let mut picked: Vec<String> = (0..k)
        .map(|i| {
            let j = if k == 1 { clean.len() / 2 } else { i * (clean.len() - 1) / (k - 1) };
            clean[j].file_name.clone()
        })
        .collect();
    picked.dedup();
    picked
}

/// Run the CNN of `run` and TVS over the test and unreliable rows of `metadata`. `gt_vp` maps a
/// source id to its annotated VP's u as a fraction of the width (may be empty).
pub fn infer(
    run: &Path,
    dataset: &Path,
    metadata: &[MetadataRow],
    gt_vp: &HashMap<String, f64>,
    cfg: &InferConfig,
) -> Result<Inferred> {
    let predictor = Predictor::load(run).with_context(|| format!("loading the model of run {}", run.display()))?;
    let rows: Vec<&MetadataRow> =
        metadata.iter().filter(|r| matches!(r.split, Split::Test | Split::Unreliable)).collect();
    let strip_names = strip_choice(&rows, cfg.strip);
    let bar = if cfg.progress { ProgressBar::new(rows.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("eval  {bar:30} {pos}/{len} images  {elapsed} (ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let tvs_cfg = TvsConfig::default();
    let mut results = Vec::with_capacity(rows.len());
    let mut strip = Vec::new();
    for chunk in rows.chunks(cfg.chunk.max(1)) {
        let images: Vec<RgbImage> = chunk
            .par_iter()
            .map(|r| load_rgb(&dataset.join(&r.file_name)).map_err(anyhow::Error::from))
            .collect::<Result<_>>()?;
        let (cnn, seen) =
            predictor.predict_seeing(&images).with_context(|| format!("predicting {} images", images.len()))?;
        let tvs_out: Vec<TvsOutcome> = images
            .par_iter()
            .map(|img| match tvs(img, &tvs_cfg) {
                Ok(f) => match f.status {
                    Status::Ok => TvsOutcome::Answered { omega: f.omega.0, vp_u: f.vp.u },
                    Status::Partial(r) => TvsOutcome::Partial { omega: f.omega.0, vp_u: f.vp.u, reason: r.to_string() },
                },
                Err(nil) => TvsOutcome::Nil { reason: nil.reason.to_string() },
            })
            .collect();
        for (k, ((row, img), (w, t))) in chunk.iter().zip(images).zip(cnn.into_iter().zip(tvs_out)).enumerate() {
            let (width, height) = img.dimensions();
            if strip_names.contains(&row.file_name) {
                // A heatmap run's strip shows where it looked under the arrows.
                let shown = match seen.get(k) {
                    Some(a) => crate::report::attention::draw_heat(&img, a),
                    None => img,
                };
                strip.push((shown, results.len()));
            }
            results.push(ImageResult {
                file_name: row.file_name.clone(),
                noise: row.noise,
                split: row.split,
                size: ImageSize::new(width, height),
                truth: row.omega,
                cnn: w,
                tvs: t,
                gt_vp_u: gt_vp.get(&row.source_id).map(|f| f * f64::from(width)),
                attention: seen.get(k).map(|a| CnnAttention::of(a, width, height)),
            });
        }
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    Ok(Inferred { results, strip })
}
