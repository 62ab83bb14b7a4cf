//! `corridor check`: verify a dataset's checksums, schema and split integrity.

use anyhow::Result;
use corridor_dataset::check::check;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Re-hashes every file against dataset.json, reads metadata.csv with the \
schema, and checks that no source id spans two splits, that every clean test image has all four \
noises and that the counts match. Exit 0 when intact, 1 with the offending files and rows \
otherwise.\n\nA dataset built with `--split paper` (dataset.json: split_protocol paper) spans sources \
across splits on purpose — the paper's image-level random split puts noisy twins of test images in \
train: check then counts the cross-split sources and says they are expected, instead of failing. \
A grouped dataset (or a dataset.json without the field) that spans a source fails.\n\n\
Example:\n  corridor check runs/dataset")]
pub struct Args {
    /// The dataset folder (as written by `corridor build`)
    pub dataset: PathBuf,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let report = a.threads.pool()?.install(|| check(&a.dataset));
    if report.ok() {
        println!(
            "ok: {} files hashed, {} metadata rows checked in {}",
            report.files_hashed,
            report.rows,
            a.dataset.display()
        );
        if let Some(note) = report.protocol_note() {
            println!("{note}");
        }
        Ok(ExitCode::SUCCESS)
    } else {
        for p in &report.problems {
            eprintln!("{p}");
        }
        let n = report.problems.len();
        eprintln!("error: {n} problem{} in {}", if n == 1 { "" } else { "s" }, a.dataset.display());
        Ok(ExitCode::from(1))
    }
}
