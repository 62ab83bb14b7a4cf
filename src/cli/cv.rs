//! `corridor cv`: K-fold cross-validation (paper §II-C) — K trainings, each scored on its
//! held-out fold; cv.json and a report page.

use super::build::SplitArg;
use super::train::TrainFlags;
use anyhow::Result;
use corridor_pipeline::cv::{CvConfig, cross_validate, summary_lines};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Builds SOURCE_DIR once into OUT/dataset with K folds over every reliable source (no \
separate test split; each source gets all four noises), then for each fold k: writes OUT/folds/fold-k/dataset \
(fold k is the test split: its clean images and every noisy copy; the other folds' clean images and their one \
seeded noise train, 10 % of them validate; images hard-linked), trains OUT/folds/fold-k/run and scores it into \
OUT/folds/fold-k/report (metrics.json, predictions.csv, report.html: clean and per-noise R², MAE, RMSE, TVS beside \
it). Then OUT/cv.json (per fold: R², MAE, RMSE, n per test set; mean and sample standard deviation across folds; \
pooled out-of-fold scores) and OUT/report.html with per-fold bars.\n\n\
--split grouped (default) deals the folds by source image, ω-stratified: no held-out image has a twin in \
training. --split paper deals the clean and noisy images one by one, as the paper's split did, so held-out images \
usually have a twin in training (their noisy copies follow their clean image).\n\n\
Resumable: a fold with OUT/folds/fold-k/fold.json is complete and skipped; an interrupted fold continues (its \
training from the last checkpoint). A rerun must use the same settings (recorded in OUT/cv-settings.json), or \
--force to start over.\n\n\
Training defaults are `corridor train`'s (the paper's ResNet-18 at 224 px, 40 epochs: hours per fold on a CPU).\n\n\
Examples:\n  corridor cv sample_data --out runs/cv --folds 3 --model small --epochs 2 --input-size 32\n  \
corridor cv sample_data --out runs/cv-paper --folds 10 --split paper --model small --epochs 10 --input-size 64")]
pub struct Args {
    /// Source folder: images/, annotations.jsonl [, judgments.csv]
    pub source_dir: PathBuf,
    /// Output folder (dataset/, folds/, cv.json, report.html)
    #[arg(long)]
    pub out: PathBuf,
    /// Number of folds K (the paper used 10)
    #[arg(long)]
    pub folds: u32,
    /// How the folds split: by source image (grouped) or image by image (paper)
    #[arg(long, value_enum, default_value = "grouped")]
    pub split: SplitArg,
    /// Seed of the folds, the noises, every training and the bootstrap
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub train: TrainFlags,
    /// Share of the training folds that validates (picks the best epoch)
    #[arg(long, default_value_t = 0.1)]
    pub val_share: f64,
    /// Bootstrap resamples per interval of each fold's report
    #[arg(long, default_value_t = 2000)]
    pub resamples: usize,
    /// Start over: remove OUT's dataset, folds and results first
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// No progress bars
    #[arg(long)]
    pub quiet: bool,
    /// Print cv.json to stdout instead of the summary lines
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let train = a.train.config(a.seed);
    let cfg = CvConfig {
        folds: a.folds,
        protocol: a.split.into(),
        seed: a.seed,
        train,
        val_share: a.val_share,
        resamples: a.resamples,
        force: a.force,
        progress: !a.quiet,
        device: a.train.device(),
    };
    // Build, folds and trainings in a pool of --threads workers (`--device onednn`'s weights
    // depend on the count; the default path's do not).
    let o = a.threads.pool()?.install(|| cross_validate(&a.source_dir, &a.out, &cfg))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&o.cv)?);
    } else {
        println!(
            "{} folds ({} split): {} trained now, {} already complete",
            o.cv.folds,
            o.cv.split_protocol,
            o.done_now.len(),
            o.skipped.len()
        );
        for line in summary_lines(&o.cv) {
            println!("  {line}");
        }
        println!("cv: {}", o.cv_json.display());
        println!("report: {}", o.report_html.display());
    }
    Ok(ExitCode::SUCCESS)
}
