//! `corridor pipeline`: the README's main job — build → train → eval in one command.

use anyhow::Result;
use corridor_pipeline::{DEFAULT_EPOCHS, DEFAULT_INPUT_SIZE, PipelineConfig};
use corridor_trainer::ModelKind;
use std::path::PathBuf;
use std::process::ExitCode;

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
    let cfg = PipelineConfig {
        epochs: a.epochs,
        model: match a.model {
            Model::Resnet18 => ModelKind::Resnet18,
            Model::Small => ModelKind::Small,
        },
        input_size: a.input_size,
        seed: a.seed,
        force: a.force,
    };
    super::args::stop_builds_on_ctrl_c();
    let outcome = corridor_pipeline::run(&a.source_dir, &a.out, &cfg)?;
    println!("report: {}", outcome.report_html.display());
    for line in &outcome.summary {
        println!("  {line}");
    }
    Ok(ExitCode::SUCCESS)
}
