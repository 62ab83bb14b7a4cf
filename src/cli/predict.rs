//! `corridor predict`: ω for images from a trained run.

use anyhow::{Context, Result};
use corridor_eval::report::attention::draw_attention;
use corridor_eval::score::CnnAttention;
use corridor_trainer::Predictor;
use rayon::prelude::*;
use std::collections::HashSet;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "ω is clockwise-positive (turn right > 0), rad/s. Uses RUN/best.bpk with BatchNorm \
folded into the convolutions.\n\nExamples:\n  corridor predict runs/paper img1.jpg img2.png\n  \
corridor predict runs/paper images/*.png --batch 16 --json\n  corridor predict models/synth photos/   # every image under a folder\n  \
corridor predict models/synth photos/ --overlay looked/   # where it looked, drawn on each photo")]
pub struct Args {
    /// The run folder `corridor train` wrote
    pub run: PathBuf,
    /// Images to predict, or folders of them (searched recursively, in sorted order)
    pub images: Vec<PathBuf>,
    /// Images per forward pass
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Print a JSON array of {image, omega}, and for a heatmap run (as models/synth)
    /// "attention": the [u, v] pixel its answer was read from (the heat's centroid), and
    /// "attention_spread": how far the heat lies from it (1 = half the frame; a wide spread is
    /// a reason to distrust the answer, see models/synth/README.md)
    #[arg(long)]
    pub json: bool,
    /// Write each image into this folder with where the network looked drawn over it
    /// (NAME.predict.png): its heat, the point its answer was read from (cyan ring) and its
    /// steering arrow, leaning by atan(ω) to the side it turns. Heatmap runs only (as
    /// models/synth)
    #[arg(long, value_name = "DIR")]
    pub overlay: Option<PathBuf>,
    /// The raw network output only. By default a run trained with --hflip answers
    /// (ω(image) − ω(mirrored image)) / 2: exactly mirror-symmetric, and more accurate
    #[arg(long)]
    pub no_mirror_average: bool,
    /// No lightness equalization. By default a run whose config.json sets predict_clahe (as
    /// models/synth does) equalizes each image's lightness tile by tile (CLAHE) before resizing
    #[arg(long)]
    pub no_clahe: bool,
    /// Resize to N×N instead of the run's own size (its config.json's predict_input_size, else
    /// its training input_size); heatmap runs only, a multiple of 32. Several sizes
    /// (`160,192,224`) average their answers
    #[arg(long, value_name = "N[,N…]", value_delimiter = ',')]
    pub input_size: Vec<u32>,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.batch == 0 {
        anyhow::bail!("--batch must be at least 1");
    }
    // ω does not depend on --threads (each image's sums run in one fixed order).
    let pool = a.threads.pool()?;
    pool.install(|| predict(a))
}

fn predict(mut a: Args) -> Result<ExitCode> {
    // First, so `corridor predict photo.jpg` (the run forgotten) says so, not "IMAGES missing".
    corridor_trainer::training::check_run_folder(&a.run)?;
    if a.images.is_empty() {
        anyhow::bail!("no images given: `corridor predict {} IMAGE…` (images, or folders of them)", a.run.display());
    }
    a.images = super::args::expand_image_args(&a.images)?;
    let mut p = Predictor::load(&a.run).with_context(|| format!("loading the run {}", a.run.display()))?;
    if !a.input_size.is_empty() {
        p = p.at_input_sizes(&a.input_size).with_context(|| format!("the run {}", a.run.display()))?;
    }
    p.batch = a.batch;
    if a.no_mirror_average {
        p.mirror_average = false;
    }
    if a.no_clahe {
        p.clahe = None;
    }
    if let Some(dir) = &a.overlay {
        if !p.kind().is_heatmap() {
            anyhow::bail!(
                "--overlay draws where a heatmap network looked, and {} is a {} run (train with --model heatmap or \
                 heatmap-context, as models/synth)",
                a.run.display(),
                p.kind().as_str()
            );
        }
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let inputs: HashSet<PathBuf> = a.images.iter().filter_map(|p| p.canonicalize().ok()).collect();
    let mut taken = HashSet::new();
    let mut results = Vec::with_capacity(a.images.len());
    let mut failed = 0usize;
    // On stderr, and only on a terminal (indicatif hides it otherwise): stdout stays the answer.
    let bar = super::args::image_bar(a.images.len())?;
    // Decode a batch at a time so memory stays bounded for long image lists. A file that does
    // not decode is named (once, in the list's order) and skipped; the others still get their ω
    // (as `tvs` does). Decoding and drawing run on every core; what is written does not depend
    // on how many.
    for paths in a.images.chunks(a.batch) {
        let decoded: Vec<_> = paths.par_iter().map(|path| corridor_schema::image_io::load_rgb(path)).collect();
        let mut good = Vec::with_capacity(paths.len());
        let mut imgs = Vec::with_capacity(paths.len());
        for (path, img) in paths.iter().zip(decoded) {
            match img {
                Ok(img) if img.width() == 0 || img.height() == 0 => {
                    bar.suspend(|| eprintln!("error: {}: an empty (0-pixel) image", path.display()));
                    failed += 1;
                }
                Ok(img) => {
                    good.push(path.clone());
                    imgs.push(img);
                }
                Err(e) => {
                    bar.suspend(|| eprintln!("error: {e}"));
                    failed += 1;
                }
            }
        }
        let (omegas, seen) = p.predict_seeing(&imgs)?;
        // Each answer's point in its image's pixels and its spread (heatmap runs; none for the others).
        let points: Vec<Option<CnnAttention>> = (0..omegas.len())
            .map(|k| seen.get(k).map(|at| CnnAttention::of(at, imgs[k].width(), imgs[k].height())))
            .collect();
        if let Some(dir) = &a.overlay {
            // Names first, in order (a clash gets the same suffix whatever the thread count).
            let outs: Vec<PathBuf> =
                good.iter().map(|g| super::args::overlay_path(dir, g, "predict", &mut taken, &inputs)).collect();
            seen.par_iter().enumerate().try_for_each(|(k, at)| -> Result<()> {
                let png = super::args::png_bytes(&good[k], &draw_attention(&imgs[k], at, omegas[k]))?;
                corridor_schema::io::write_atomic(&outs[k], &png)?;
                Ok(())
            })?;
        }
        results.extend(good.into_iter().zip(omegas).zip(points).map(|((p, w), at)| (p, w, at)));
        bar.inc(paths.len() as u64);
    }
    bar.finish_and_clear();
    if a.json {
        let v: Vec<_> = results
            .iter()
            .map(|(p, w, at)| {
                let mut rec = serde_json::json!({"image": p.display().to_string(), "omega": w});
                if let Some(at) = at {
                    // To a hundredth of a pixel: the peak is a weighted mean of 8-px cells.
                    let round = |x: f64| (x * 100.0).round() / 100.0;
                    rec["attention"] = serde_json::json!([round(at.u_px), round(at.v_px)]);
                    rec["attention_spread"] = serde_json::json!((at.spread * 1e4).round() / 1e4);
                }
                rec
            })
            .collect();
        println!("{}", serde_json::Value::Array(v));
    } else {
        for (p, w, _) in &results {
            println!("{}\t{w:.6}", p.display());
        }
    }
    if failed > 0 {
        eprintln!("error: {failed} of {} images could not be read", a.images.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
