//! `corridor build`: label + split + augment + export in one go.

use super::args::ProfileArgs;
use super::augment::NoiseArgs;
use anyhow::Result;
use corridor_dataset::build::{BuildOptions, build};
use corridor_dataset::split::SplitConfig;
use corridor_schema::SplitProtocol;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
#[command(after_help = "SOURCE_DIR holds images/, annotations.jsonl and optionally judgments.csv. \
The dataset gets images/<source>__<noise>.png, metadata.csv (file_name first: Hugging Face \
imagefolder) and dataset.json (counts and the sha256 of every file).\n\n\
Splits are by source image (a noisy copy always sits with its clean source) and stratified by ω; \
the default is the paper's 90/10 then 10 % of train for validation. Test images get all four \
noises, train/val images one seeded noise; unreliable images go to split `unreliable` with no ω. \
Unreadable images are named in the summary and skipped; the rest is built. A journal line that \
is no record (malformed JSON, a newer schema, a failed check) stops the build before anything is \
written, naming FILE:LINE, unless --skip-bad-lines; a crash fragment (a torn write the annotator \
sealed) is skipped with a warning.\n\n\
--split paper reproduces the paper's protocol (§II-B) instead, to measure what it is worth: every \
source still gets its clean image and its one seeded noise (the paper's clean + noisy pool), and \
each of those image files is drawn into test / val / train on its own, by a hash of (seed, file \
name), with the same shares (10 % test, then 10 % of the rest val). A noisy twin of a test image \
therefore usually sits in train: the dataset leaks by design, dataset.json records split_protocol \
paper and `corridor check` reports the leak as expected. For full per-noise test sets, a source \
whose clean image drew test also gets its other three noises in test. With --folds, the folds are \
dealt per image too.\n\n\
The dataset is written to OUT.tmp-<pid> and renamed at the end; an existing OUT is only replaced \
with --force.\n\nExample:\n  corridor build sample_data --out runs/dataset --seed 1\n  \
corridor check runs/dataset\n  \
corridor build sample_data --out runs/paper-split --split paper   # the paper's leaky protocol")]
pub struct Args {
    /// Source folder: images/, annotations.jsonl [, judgments.csv]
    pub source_dir: PathBuf,
    /// Dataset folder to create
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the split and of every noise
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Share of sources held out for test
    #[arg(long, default_value_t = 0.1)]
    pub test_share: f64,
    /// Share of the remaining sources held out for validation
    #[arg(long, default_value_t = 0.1)]
    pub val_share: f64,
    /// Also assign K cross-validation folds over train + val (the `fold` column)
    #[arg(long)]
    pub folds: Option<u32>,
    /// How to split: `grouped` (by source image, leak-free) or `paper` (each image on its own, as
    /// the paper did: noisy twins of test images land in train)
    #[arg(long, value_enum, default_value = "grouped")]
    pub split: SplitArg,
    /// Replace OUT if it exists
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub profile: ProfileArgs,
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// A `corridor synth` folder only: label the unreliable frames (VP outside the frame) with
    /// their exact ω from truth.csv, saturated at the reliable frames' largest |ω|, and split
    /// them into train/val/test like the others instead of split `unreliable` (issue 14.4)
    #[arg(long)]
    pub synthetic_unreliable_labels: bool,
    /// Build without the journal lines that are no record (each still named in the summary)
    /// instead of refusing to build
    #[arg(long)]
    pub skip_bad_lines: bool,
}

/// The split protocol on the command line (maps onto [`SplitProtocol`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    /// By source image, stratified by ω: no twin of a test image is trained on
    Grouped,
    /// The paper's image-level random split: noisy twins of test images land in train
    Paper,
}

impl From<SplitArg> for SplitProtocol {
    fn from(s: SplitArg) -> SplitProtocol {
        match s {
            SplitArg::Grouped => SplitProtocol::Grouped,
            SplitArg::Paper => SplitProtocol::Paper,
        }
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let opts = BuildOptions {
        profile: a.profile.profile().map_err(anyhow::Error::msg)?,
        intrinsics: a.profile.intrinsics().map_err(anyhow::Error::msg)?,
        split: SplitConfig {
            seed: a.seed,
            test_share: a.test_share,
            val_share: a.val_share,
            folds: a.folds,
            protocol: a.split.into(),
        },
        noise: a.noise.config()?,
        force: a.force,
        progress: true,
        unreliable_labels: if a.synthetic_unreliable_labels {
            corridor_synth::labels::unreliable_omegas(&a.source_dir)?
        } else {
            Default::default()
        },
        all_noises: false,
        skip_bad_lines: a.skip_bad_lines,
    };
    let t = Instant::now();
    super::args::stop_builds_on_ctrl_c();
    let summary = a.threads.pool()?.install(|| build(&a.source_dir, &a.out, &opts))?;
    eprint!("{}", summary.render());
    if opts.split.protocol == SplitProtocol::Paper {
        // Only the split's leak figures: the images were hashed as they were written.
        let c = corridor_dataset::check::check_with(&a.out, false);
        if let Some(note) = c.protocol_note() {
            eprintln!("{note}");
        }
    }
    eprintln!("built in {:.1} s", t.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}
