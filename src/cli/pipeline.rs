//! `corridor pipeline`: the README's main job — build → train → eval in one command.

use super::train::ModelArg;
use anyhow::Result;
use corridor_pipeline::{DEFAULT_EPOCHS, DEFAULT_INPUT_SIZE, PipelineConfig};
use corridor_schema::SplitProtocol;
use std::path::PathBuf;
use std::process::ExitCode;

/// Which split protocol(s) to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProtocolArg {
    /// By source image: no twin of a test image is trained on (ours)
    Grouped,
    /// The paper's image-level random split (noisy twins of test images land in train)
    Paper,
    /// Both, same seed and budget, into OUT/grouped and OUT/paper, with OUT/protocols.html
    Both,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "Writes OUT/dataset (corridor build), OUT/run (corridor train) and OUT/report (corridor eval: \
report.html, metrics.json, plots), then prints the path of report.html and a three-line summary. Refuses to \
overwrite an existing OUT/dataset unless --force.\n\n--protocol both runs the whole job twice with the same seed and \
budget, once with the leak-free split (OUT/grouped/) and once with the paper's image-level random split \
(OUT/paper/, see `corridor build --help`), and writes OUT/protocols.json and OUT/protocols.html: the two R² side by \
side per test set, and how much the paper's protocol adds.\n\nExamples:\n  corridor pipeline sample_data --out runs/demo\n  \
corridor pipeline sample_data --out runs/protocols --protocol both\n  \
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
    #[arg(long, value_enum, default_value_t = ModelArg::Small)]
    pub model: ModelArg,
    /// Images are resized to N×N for the CNN
    #[arg(long, default_value_t = DEFAULT_INPUT_SIZE)]
    pub input_size: u32,
    /// Seed of the split, the noises, the training and the bootstrap
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Replace OUT's dataset, run and report if they exist
    #[arg(long)]
    pub force: bool,
    /// Split protocol: grouped (leak-free), paper (the paper's), or both side by side
    #[arg(long, value_enum, default_value = "grouped")]
    pub protocol: ProtocolArg,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let pool = a.threads.pool()?;
    pool.install(|| pipeline(a))
}

fn pipeline(a: Args) -> Result<ExitCode> {
    let cfg = PipelineConfig {
        epochs: a.epochs,
        model: a.model.into(),
        input_size: a.input_size,
        seed: a.seed,
        force: a.force,
        protocol: if a.protocol == ProtocolArg::Paper { SplitProtocol::Paper } else { SplitProtocol::Grouped },
    };
    super::args::stop_builds_on_ctrl_c();
    if a.protocol == ProtocolArg::Both {
        let o = corridor_pipeline::run_protocols(&a.source_dir, &a.out, &cfg)?;
        println!("report: {}", o.protocols_html.display());
        for d in &o.file.r2_gain_from_leak {
            let r2 = |i: usize| {
                o.file.protocols[i]
                    .test_sets
                    .iter()
                    .find(|t| t.noise == d.noise)
                    .and_then(|t| t.cnn.r2)
                    .map_or("—".to_string(), |r| format!("{r:.3}"))
            };
            println!(
                "  {:<16} R² grouped {} · paper {} · paper − grouped {}",
                d.noise.as_str(),
                r2(0),
                r2(1),
                d.delta.map_or("—".to_string(), |v| format!("{v:+.3}"))
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let outcome = corridor_pipeline::run(&a.source_dir, &a.out, &cfg)?;
    println!("report: {}", outcome.report_html.display());
    for line in &outcome.summary {
        println!("  {line}");
    }
    Ok(ExitCode::SUCCESS)
}
