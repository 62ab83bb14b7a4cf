//! `corridor eval`: score a trained run on a dataset, beside the TVS baseline, into a report.

use anyhow::Result;
use corridor_core::metrics::Bootstrap;
use corridor_eval::{EvalConfig, evaluate};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Scores the CNN of RUN on the dataset's clean test set and on each single-noise test set (R², \
MAE, RMSE with 95 % bootstrap intervals), runs the traditional TVS pipeline on the same images, and scores both on \
the unreliable images against human LEFT/RIGHT judgments (accuracy, false-positive score, judge consistency, \
Fleiss' κ). Writes REPORT_DIR/report.html (self-contained, opens offline), metrics.json (schema: \
schema/metrics.schema.json) and the PNG plots.\n\nJudgments: the --judgments files, or else DATASET/judgments.csv \
when the dataset has one.\n\nExample:\n  corridor eval runs/demo/run runs/demo/dataset --out runs/demo/report")]
pub struct Args {
    /// The training run folder (written by `corridor train`)
    pub run: PathBuf,
    /// The dataset folder (written by `corridor build`)
    pub dataset: PathBuf,
    /// judgments.csv files to score the unreliable images against (repeatable)
    #[arg(long, num_args = 1..)]
    pub judgments: Vec<PathBuf>,
    /// The source's annotations.jsonl: measure x_v against the annotated vanishing points
    /// (default: against the deep feature of the labelled ω)
    #[arg(long)]
    pub annotations: Option<PathBuf>,
    /// Where to write report.html, metrics.json and the plots
    #[arg(long)]
    pub out: PathBuf,
    /// Bootstrap resamples per interval
    #[arg(long, default_value_t = 2000)]
    pub resamples: usize,
    /// Seed of the bootstrap resampling
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Hide the progress bar
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let mut cfg = EvalConfig {
        bootstrap: Bootstrap { resamples: a.resamples, seed: a.seed, ..Bootstrap::default() },
        annotations: a.annotations,
        ..EvalConfig::default()
    };
    cfg.infer.progress = !a.quiet;
    let outcome = evaluate(&a.run, &a.dataset, &a.judgments, &a.out, &cfg)?;
    for line in corridor_eval::summary_lines(&outcome.metrics) {
        println!("{line}");
    }
    println!("report: {}", outcome.report_html.display());
    Ok(ExitCode::SUCCESS)
}
