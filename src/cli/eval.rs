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
when the dataset has one.\n\n--annotations is an annotation journal: each unreadable line is named (FILE:LINE) and skipped \
(a crash while appending leaves one); a journal with no annotated vanishing point is an error.\n\nExample:\n  corridor eval runs/demo/run runs/demo/dataset --out runs/demo/report")]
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
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
}

pub fn run(a: Args) -> Result<ExitCode> {
    // First: RUN and DATASET swapped would otherwise be named by the dataset reader.
    corridor_trainer::training::check_run_folder(&a.run)?;
    if let Some(what) = corridor_dataset::check::not_a_dataset(&a.dataset) {
        bail!(what);
    }
    // The report's dozen files inside the dataset would make it fail `corridor check` (files
    // dataset.json does not list); inside the run they mix with its checkpoints.
    let out = corridor_dataset::build::absolute_normalized(&a.out).ok();
    for (dir, what) in [(&a.dataset, "the dataset"), (&a.run, "the run folder")] {
        let (Ok(d), Some(out)) = (dir.canonicalize(), &out) else { continue };
        if out.starts_with(&d) {
            bail!(
                "--out {} is {what} {} or lies inside it: the report would mix with it; choose a folder outside it",
                a.out.display(),
                dir.display()
            );
        }
    }
    if let Some(path) = &a.annotations {
        check_annotations(path)?;
    }
    let mut cfg = EvalConfig {
        bootstrap: Bootstrap { resamples: a.resamples, seed: a.seed, ..Bootstrap::default() },
        annotations: a.annotations,
        ..EvalConfig::default()
    };
    cfg.infer.progress = !a.quiet;
    note_another_dataset(&a.run, &a.dataset);
    // metrics.json does not depend on --threads (the bootstrap's draws are seeded, not per worker).
    let outcome = a.threads.pool()?.install(|| evaluate(&a.run, &a.dataset, &a.judgments, &a.out, &cfg))?;
    for line in corridor_eval::summary_lines(&outcome.metrics) {
        println!("{line}");
    }
    println!("report: {}", outcome.report_html.display());
    Ok(ExitCode::SUCCESS)
}

/// Read the --annotations journal once before anything runs: the evaluator reads it leniently,
/// and a wrong or corrupt file used to fall back silently to the deep-feature ground truth with
/// exit 0, the report measuring x_v against something other than what was asked for.
///
/// A crash fragment (a torn write the annotator sealed with a newline and carried on from) is
/// named (FILE:LINE) as a warning: a journal that lived through a crash keeps one mid-file for
/// good, and its other records are sound. Any other unreadable line (a hand edit, a newer
/// schema) is an error, as in `label` and `build`: the ground truth would silently lack it. A
/// journal with no annotated record that yields a vanishing point (empty, not a journal, only
/// unreliable images) is an error.
fn check_annotations(path: &Path) -> Result<()> {
    let journal = corridor_schema::read_journal(path)?;
    let fragments: Vec<_> = journal.fragments().collect();
    for e in fragments.iter().take(5) {
        eprintln!("warning: --annotations: {e} (line skipped)");
    }
    if fragments.len() > 5 {
        eprintln!("warning: --annotations: {} more crash fragments skipped", fragments.len() - 5);
    }
    if let Some(bad) = journal.bad_lines_message() {
        bail!("--annotations: {bad}\nfix or delete those lines");
    }
    if corridor_eval::ground_truth::annotated_vp_fraction(path)?.is_empty() {
        bail!(
            "--annotations {}: no annotated record with a usable vanishing point ({} records read, {} lines \
             unreadable)",
            path.display(),
            journal.records.len(),
            journal.errors.len()
        );
    }
    Ok(())
}

/// Say so when the run was trained on another dataset than the one it is scored on: legitimate
/// (the bundled synthetic model on your photos), but if the two were built from the same source
/// with other seeds, this test split holds images the run trained on and every score is
/// optimistic — nothing else would tell. (Unreadable files are left to `evaluate`'s errors.)
fn note_another_dataset(run: &Path, dataset: &Path) {
    use corridor_trainer::training::{CONFIG_FILE, RunConfig};
    let (Ok(cfg), Ok(sha)) = (
        RunConfig::read(&run.join(CONFIG_FILE)),
        corridor_schema::image_io::sha256_file(&dataset.join("dataset.json")),
    ) else {
        return;
    };
    if cfg.dataset_sha256 != sha {
        eprintln!(
            "note: {} was trained on another dataset ({}, whose dataset.json differs from {}'s): if the two \
             share sources, its test images may have been trained on and the scores are optimistic",
            run.display(),
            cfg.dataset.display(),
            dataset.display()
        );
    }
}
