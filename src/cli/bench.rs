//! `corridor bench`: throughput of each stage on this machine, in images per second.
//!
//! Each stage's measurement lives with the stage (`synth::bench`, `corridor_augment::bench`, …);
//! this file runs it in a thread pool of the asked size and prints the figures.

use anyhow::Result;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    Augment,
    Tvs,
    Synth,
    Train,
    Infer,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "Figures are images per second on this machine. Examples:\n  \
corridor bench augment --threads 1\n  corridor bench synth --json")]
pub struct Args {
    /// Which stage to measure
    #[arg(value_enum)]
    pub stage: Stage,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Print one JSON object of img/s figures instead of a table
    #[arg(long)]
    pub json: bool,
}

/// One measured figure: a key (stable, used in `--json`) and images per second.
pub type Figure = (String, f64);

fn measure(stage: Stage) -> Result<Vec<Figure>> {
    match stage {
        Stage::Synth => corridor_synth::bench::measure(),
        // ResNet-18 at 224×224, random weights and inputs (corridor_trainer::bench).
        Stage::Train => {
            use corridor_trainer::{ModelKind, bench};
            Ok(vec![("train_b8".into(), bench::train_throughput(ModelKind::Resnet18, 224, 8, 12))])
        }
        Stage::Infer => {
            use corridor_trainer::{ModelKind, bench};
            Ok(vec![
                ("infer_b1".into(), bench::infer_throughput(ModelKind::Resnet18, 224, 1, 12)),
                ("infer_b8".into(), bench::infer_throughput(ModelKind::Resnet18, 224, 8, 3)),
            ])
        }
        Stage::Tvs => corridor_tvs::bench::measure(|w, h, n| {
            use rayon::prelude::*;
            let p = corridor_synth::SynthParams::new(n, 0x7715, corridor_core::camera::ImageSize::new(w, h));
            (0..n).into_par_iter().map(|i| Ok(corridor_synth::item(&p, i, true)?.image)).collect()
        }),
        Stage::Augment => Ok(corridor_augment::bench()),
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let threads = a.threads.count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let figures = pool.install(|| measure(a.stage))?;
    if a.json {
        let obj: serde_json::Map<String, serde_json::Value> =
            figures.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect();
        println!("{}", serde_json::Value::Object(obj));
    } else {
        println!("{:<24} {:>12}   ({threads} threads)", "figure", "img/s");
        for (k, v) in &figures {
            println!("{k:<24} {v:>12.1}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
