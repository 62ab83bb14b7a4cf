//! `corridor label`: annotations.jsonl → labels.csv.

use super::args::ProfileArgs;
use anyhow::{Context, Result};
use corridor_core::label::label_journal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "The last record per (image, annotator) wins; unreliable, skipped and \
cleared images get no row. Bad records are listed as FILE:LINE: problem; the good rows are still \
written and the exit code is 1.\n\nExample:\n  corridor label sample_data/annotations.jsonl --out labels.csv")]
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
    let mut outcome = label_journal(&a.annotations, &profile, intrinsics)?;
    outcome.rows.sort_by(|x, y| x.image.cmp(&y.image));
    corridor_schema::io::write_csv_atomic(&a.out, &outcome.rows)
        .with_context(|| format!("writing {}", a.out.display()))?;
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
