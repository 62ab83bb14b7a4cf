//! `corridor label`: annotations.jsonl → labels.csv.

use super::args::ProfileArgs;
use anyhow::{Context, Result};
use corridor_core::label::label_journal;
use corridor_schema::labels::LABEL_COLUMNS;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "The last record per (image, annotator) wins; unreliable, skipped and \
cleared images get no row. Bad records are listed as FILE:LINE: problem; the good rows are still \
written and the exit code is 1. A line a crash cut short (the annotator's change being written \
when it died, never saved) is named as a warning and skipped: it is no error.\n\nExample:\n  corridor label sample_data/annotations.jsonl --out labels.csv")]
pub struct Args {
    /// The annotation journal (annotations.jsonl)
    pub annotations: PathBuf,
    /// Where to write labels.csv (atomically: temp file + rename)
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub profile: ProfileArgs,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let profile = a.profile.profile().map_err(anyhow::Error::msg)?;
    let intrinsics = a.profile.intrinsics().map_err(anyhow::Error::msg)?;
    refuse_to_replace_other_files(&a.out)?;
    let mut outcome = label_journal(&a.annotations, &profile, intrinsics)?;
    outcome.rows.sort_by(|x, y| x.image.cmp(&y.image));
    corridor_schema::io::write_csv_atomic(&a.out, &outcome.rows)
        .with_context(|| format!("writing {}", a.out.display()))?;
    for e in &outcome.fragments {
        eprintln!("warning: {e}");
    }
    for e in &outcome.errors {
        eprintln!("{e}");
    }
    let counts: Vec<String> = outcome.by_status.iter().map(|(k, v)| format!("{v} {k}")).collect();
    eprintln!(
        "wrote {} label rows to {} ({}; {} bad records)",
        outcome.rows.len(),
        a.out.display(),
        if counts.is_empty() { "no records".to_string() } else { counts.join(", ") },
        outcome.errors.len()
    );
    if outcome.multi_annotator > 0 {
        eprintln!(
            "{} images were marked by several annotators: their features and ω are averaged",
            outcome.multi_annotator
        );
    }
    if outcome.errors.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("error: {} records could not be labeled (the good rows were still written)", outcome.errors.len());
        Ok(ExitCode::from(1))
    }
}

/// `--out` may replace a labels.csv (re-labeling is the usual loop), never another file: a
/// slip like `--out sample_data/annotations.jsonl` would otherwise swap the journal — hours of
/// annotation — for a CSV. A file is a labels.csv when its first line is the label header.
fn refuse_to_replace_other_files(out: &Path) -> Result<()> {
    let Ok(file) = std::fs::File::open(out) else { return Ok(()) };
    if out.is_dir() {
        anyhow::bail!("--out {} is a folder; give the path of the labels.csv to write", out.display());
    }
    let mut first = String::new();
    // (Unreadable as text, or no newline within the first 64 KiB: not a labels.csv either.)
    let _ = std::io::BufReader::new(std::io::Read::take(file, 1 << 16)).read_line(&mut first);
    if first.trim_end() != LABEL_COLUMNS.join(",") {
        anyhow::bail!(
            "--out {} exists and is not a labels.csv (its first line is not `{}`): not replacing it; \
             choose another path or remove it first",
            out.display(),
            LABEL_COLUMNS.join(",")
        );
    }
    Ok(())
}
