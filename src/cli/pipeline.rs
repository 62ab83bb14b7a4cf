//! `corridor pipeline`: the README's main job — build → train → eval in one command.

use crate::build::{BuildOptions, build};
use crate::control::LabelProfile;
use crate::eval::{EvalConfig, evaluate, summary_lines};
use crate::split::SplitConfig;
use anyhow::{Context, Result, bail};
use corridor_trainer::{ModelKind, TrainConfig, train};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Defaults sized so the whole job on `sample_data/` finishes in ≤ 10 min on 2 CPU cores: the
/// small CNN at a small input, a handful of epochs (the paper's ResNet-18 at 224 px and 40
/// epochs is `--model resnet18 --input-size 224 --epochs 40`: hours on a CPU).
pub const DEFAULT_EPOCHS: usize = 30;
pub const DEFAULT_INPUT_SIZE: u32 = 96;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Model {
    /// The paper's ResNet-18 (slow on a CPU)
    Resnet18,
    /// A compact CNN for quick runs
    Small,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "Writes OUT/dataset (corridor build), OUT/run (corridor train) and OUT/report (corridor eval: \
report.html, metrics.json, plots), then prints the path of report.html and a three-line summary. Refuses to \
overwrite an existing OUT/dataset unless --force.\n\nExamples:\n  corridor pipeline sample_data --out runs/demo\n  \
corridor pipeline sample_data --out runs/paper --model resnet18 --input-size 224 --epochs 40")]
pub struct Args {
    /// Source folder: images/, annotations.jsonl and optionally judgments.csv
    pub source_dir: PathBuf,
    /// Output folder (dataset/, run/, report/ are created in it)
    #[arg(long)]
    pub out: PathBuf,
    /// Training epochs
    #[arg(long, default_value_t = DEFAULT_EPOCHS)]
    pub epochs: usize,
    #[arg(long, value_enum, default_value_t = Model::Small)]
    pub model: Model,
    /// Images are resized to N×N for the CNN
    #[arg(long, default_value_t = DEFAULT_INPUT_SIZE)]
    pub input_size: u32,
    /// Seed of the split, the noises, the training and the bootstrap
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Replace OUT's dataset, run and report if they exist
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let started = Instant::now();
    let (dataset, run_dir, report) = (a.out.join("dataset"), a.out.join("run"), a.out.join("report"));
    if run_dir.exists() && !a.force {
        bail!("{} already exists; pass --force to replace it", run_dir.display());
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;

    eprintln!("[1/3] build  {} → {}", a.source_dir.display(), dataset.display());
    let opts = BuildOptions {
        profile: LabelProfile::paper(),
        intrinsics: None,
        split: SplitConfig { seed: a.seed, ..SplitConfig::default() },
        noise: Default::default(),
        force: a.force,
        progress: true,
    };
    let summary = build(&a.source_dir, &dataset, &opts)?;
    eprint!("{}", summary.render());

    eprintln!("[2/3] train  {} epochs of {:?} at {} px → {}", a.epochs, a.model, a.input_size, run_dir.display());
    if a.force && run_dir.exists() {
        std::fs::remove_dir_all(&run_dir).with_context(|| format!("removing {}", run_dir.display()))?;
    }
    let cfg = TrainConfig {
        model: match a.model {
            Model::Resnet18 => ModelKind::Resnet18,
            Model::Small => ModelKind::Small,
        },
        epochs: a.epochs,
        input_size: a.input_size,
        seed: a.seed,
        progress: true,
        ..TrainConfig::default()
    };
    let t = train(&dataset, &run_dir, &cfg)?;
    eprintln!(
        "       best epoch {} of {}: val R² {:.3} ({} train, {} val images, {:.0} s)",
        t.best_epoch, t.epochs_total, t.best_val_r2, t.train_images, t.val_images, t.seconds
    );

    eprintln!("[3/3] eval   → {}", report.display());
    let mut ecfg = EvalConfig { annotations: Some(a.source_dir.join("annotations.jsonl")), ..EvalConfig::default() };
    ecfg.bootstrap.seed = a.seed;
    let outcome = evaluate(&run_dir, &dataset, &[], &report, &ecfg)?;
    println!("report: {}", outcome.report_html.display());
    for line in summary_lines(&outcome.metrics) {
        println!("  {line}");
    }
    eprintln!("pipeline finished in {:.0} s", started.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}
