//! `corridor eval`: score a trained run on a dataset, beside the TVS baseline, into a report.

use anyhow::{Result, bail};
use corridor_core::metrics::Bootstrap;
use corridor_eval::{EvalConfig, evaluate};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Scores the CNN of RUN on the dataset's clean test set and on each single-noise test set (R², \
MAE, RMSE with 95 % bootstrap intervals), runs the traditional TVS pipeline on the same images, and scores both on \
the unreliable images against human LEFT/RIGHT judgments (accuracy, false-positive score, judge consistency, \
Fleiss' κ). Writes REPORT_DIR/report.html (self-contained, opens offline), metrics.json (schema: \
schema/metrics.schema.json) and the PNG plots.\n\nJudgments: the --judgments files, or else DATASET/judgments.csv \
when the dataset has one.\n\n--annotations must be a readable journal: a malformed line is an error \
(FILE:LINE), except a torn last line (no trailing newline: a crash while appending), which is warned \
about and skipped; a journal with no annotated vanishing point is an error.\n\nExample:\n  corridor eval runs/demo/run runs/demo/dataset --out runs/demo/report")]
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
    if let Some(path) = &a.annotations {
        check_annotations(path)?;
    }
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

/// Refuse a bad --annotations journal before anything runs. The evaluator reads it leniently
/// (skipping bad lines, as `corridor build` already reported them), so a wrong or corrupt file
/// used to fall back silently to the deep-feature ground truth with exit 0, and the report
/// measured x_v against something other than what was asked for.
///
/// A malformed line is an error naming FILE:LINE, except a torn last line (no newline at its
/// end and unparsable): a crash while appending leaves exactly that, so it is warned about and
/// skipped, as `corridor label` does. A journal with no annotated record that yields a
/// vanishing point (empty, only unreliable images, …) is an error too.
fn check_annotations(path: &Path) -> Result<()> {
    let journal = corridor_schema::read_journal(path)?;
    let torn_line = if journal.torn_tail { journal.errors.last().and_then(|e| e.line) } else { None };
    let bad: Vec<String> =
        journal.errors.iter().filter(|e| torn_line.is_none() || e.line != torn_line).map(|e| e.to_string()).collect();
    if let Some(first) = bad.first() {
        let more = if bad.len() > 1 { format!(" (and {} more bad lines)", bad.len() - 1) } else { String::new() };
        bail!("--annotations: {first}{more}");
    }
    if let Some(e) = journal.errors.last().filter(|_| torn_line.is_some()) {
        eprintln!("warning: {e}");
    }
    if corridor_eval::ground_truth::annotated_vp_fraction(path)?.is_empty() {
        bail!(
            "--annotations {}: no annotated record with a usable vanishing point ({} records read)",
            path.display(),
            journal.records.len()
        );
    }
    Ok(())
}
