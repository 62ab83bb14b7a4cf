//! corridor-pipeline: the README's main job — build → train → eval a source folder in one call
//! ([`run`]), as `corridor pipeline` runs it; the same under both split protocols side by side
//! ([`run_protocols`]); K-fold cross-validation ([`cv::cross_validate`], `corridor cv`).
//! Orchestration only: every stage lives in its own crate (corridor-dataset, corridor-trainer,
//! corridor-eval).
//!
//! Must never depend on: clap (the CLI maps its flags onto [`PipelineConfig`]), the annotator.

pub mod cv;

use anyhow::{Context, Result, bail};
use corridor_core::control::LabelProfile;
use corridor_dataset::build::{BuildOptions, build};
use corridor_dataset::split::SplitConfig;
use corridor_eval::{EvalConfig, evaluate, summary_lines};
use corridor_schema::cv::{NoiseDelta, ProtocolResult, ProtocolTestSet, ProtocolsFile, TrainBudget};
use corridor_schema::{MetricsFile, Noise, SplitProtocol};
use corridor_trainer::{ModelKind, RunControl, TrainConfig, TrainSummary, train_with};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Defaults sized so the whole job on `sample_data/` finishes in ≤ 10 min on 2 CPU cores: the
/// small CNN at a small input, a handful of epochs (the paper's ResNet-18 at 224 px and 40
/// epochs is `--model resnet18 --input-size 224 --epochs 40`: hours on a CPU).
pub const DEFAULT_EPOCHS: usize = 30;
pub const DEFAULT_INPUT_SIZE: u32 = 96;

/// What to run.
#[derive(Debug, Clone)]
pub struct PipelineConfig {
    pub epochs: usize,
    pub model: ModelKind,
    pub input_size: u32,
    /// Seed of the split, the noises, the training and the bootstrap.
    pub seed: u64,
    /// Replace OUT's dataset, run and report if they exist.
    pub force: bool,
    /// How the build splits: grouped by source (ours) or the paper's image-level split.
    pub protocol: SplitProtocol,
}

/// What the pipeline wrote.
#[derive(Debug, Clone)]
pub struct PipelineOutcome {
    pub report_html: PathBuf,
    /// The three-line summary of the scores.
    pub summary: Vec<String>,
    pub metrics: MetricsFile,
    pub train: TrainSummary,
    pub dataset: PathBuf,
}

/// Build `source_dir` into `out/dataset`, train `out/run` on it and evaluate into `out/report`;
/// progress goes to stderr.
pub fn run(source_dir: &Path, out: &Path, cfg: &PipelineConfig) -> Result<PipelineOutcome> {
    let started = Instant::now();
    let (dataset, run_dir, report) = (out.join("dataset"), out.join("run"), out.join("report"));
    if run_dir.exists() && !cfg.force {
        bail!("{} already exists; pass --force to replace it", run_dir.display());
    }
    // Every refusal before anything is replaced: the build below swaps OUT/dataset in.
    if cfg.force && run_dir.exists() && !run_dir.join("config.json").is_file() {
        bail!(
            "{} is not a corridor run (no config.json); remove it yourself or choose another --out",
            run_dir.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;

    eprintln!("[1/3] build  {} → {}", source_dir.display(), dataset.display());
    let opts = BuildOptions {
        profile: LabelProfile::paper(),
        intrinsics: None,
        split: SplitConfig { seed: cfg.seed, protocol: cfg.protocol, ..SplitConfig::default() },
        noise: Default::default(),
        force: cfg.force,
        progress: true,
        unreliable_labels: Default::default(),
        skip_bad_lines: false,
        all_noises: false,
    };
    let summary = build(source_dir, &dataset, &opts)?;
    eprint!("{}", summary.render());

    eprintln!("[2/3] train  {} epochs of {:?} at {} px → {}", cfg.epochs, cfg.model, cfg.input_size, run_dir.display());
    if cfg.force && run_dir.exists() {
        // Only ever a corridor run (checked above, before the build).
        std::fs::remove_dir_all(&run_dir).with_context(|| format!("removing {}", run_dir.display()))?;
    }
    let tcfg = TrainConfig {
        model: cfg.model,
        epochs: cfg.epochs,
        input_size: cfg.input_size,
        seed: cfg.seed,
        ..TrainConfig::default()
    };
    let ctl = RunControl { progress: true, ..RunControl::default() };
    let t = train_with(&dataset, &run_dir, &tcfg, &ctl, &corridor_eval::report::loss_curve::loss_curve_hook)?;
    eprintln!(
        "       best epoch {} of {}: val R² {:.3} ({} train, {} val images, {:.0} s)",
        t.best_epoch, t.epochs_total, t.best_val_r2, t.train_images, t.val_images, t.seconds
    );

    eprintln!("[3/3] eval   → {}", report.display());
    let mut ecfg = EvalConfig { annotations: Some(source_dir.join("annotations.jsonl")), ..EvalConfig::default() };
    ecfg.bootstrap.seed = cfg.seed;
    let outcome = evaluate(&run_dir, &dataset, &[], &report, &ecfg)?;
    eprintln!("pipeline finished in {:.0} s", started.elapsed().as_secs_f64());
    Ok(PipelineOutcome {
        report_html: outcome.report_html,
        summary: summary_lines(&outcome.metrics).to_vec(),
        metrics: outcome.metrics,
        train: t,
        dataset,
    })
}

/// What [`run_protocols`] wrote.
#[derive(Debug, Clone)]
pub struct ProtocolsOutcome {
    pub protocols_html: PathBuf,
    pub file: ProtocolsFile,
    /// The two runs' own outcomes (grouped, paper).
    pub runs: Vec<PipelineOutcome>,
}

/// [`run`] twice with the same seed and budget — into `out/grouped` with the leak-free split and
/// `out/paper` with the paper's — then `out/protocols.json` and `out/protocols.html`: each
/// protocol's R² on its own test sets side by side, and how much the paper's split adds.
pub fn run_protocols(source_dir: &Path, out: &Path, cfg: &PipelineConfig) -> Result<ProtocolsOutcome> {
    let mut runs = Vec::new();
    let mut results = Vec::new();
    for protocol in [SplitProtocol::Grouped, SplitProtocol::Paper] {
        eprintln!("=== {protocol} split ===");
        let dir = out.join(protocol.as_str());
        let o = run(source_dir, &dir, &PipelineConfig { protocol, ..cfg.clone() })?;
        let check = corridor_dataset::check::check(&o.dataset);
        if !check.ok() {
            bail!("{}: the dataset just built fails its check: {}", o.dataset.display(), check.problems.join("; "));
        }
        results.push(ProtocolResult {
            protocol,
            dir: protocol.as_str().into(),
            train_images: o.train.train_images,
            val_images: o.train.val_images,
            test_images_with_twin_in_training: check.test_images_with_twin_in_training,
            test_images: check.test_images,
            test_sets: o
                .metrics
                .test_sets
                .iter()
                .map(|t| ProtocolTestSet { noise: t.noise, cnn: t.cnn, tvs_r2: t.tvs.answered.and_then(|a| a.r2) })
                .collect(),
        });
        runs.push(o);
    }
    let r2 = |i: usize, n: Noise| results[i].test_sets.iter().find(|t| t.noise == n).and_then(|t| t.cnn.r2);
    let r2_gain_from_leak = Noise::ALL
        .iter()
        .filter(|n| results.iter().all(|r| r.test_sets.iter().any(|t| t.noise == **n)))
        .map(|&noise| NoiseDelta { noise, delta: r2(1, noise).zip(r2(0, noise)).map(|(p, g)| p - g) })
        .collect();
    let file = ProtocolsFile {
        schema_version: corridor_schema::SCHEMA_VERSION,
        tool_version: corridor_core::TOOL_VERSION.into(),
        source: source_dir.display().to_string(),
        train: TrainBudget {
            model: cfg.model.as_str().into(),
            epochs: cfg.epochs,
            input_size: cfg.input_size,
            batch: TrainConfig::default().batch,
            lr: TrainConfig::default().lr,
            seed: cfg.seed,
        },
        protocols: results,
        r2_gain_from_leak,
    };
    let mut json = serde_json::to_vec_pretty(&file)?;
    json.push(b'\n');
    corridor_schema::io::write_atomic(&out.join("protocols.json"), &json).context("writing protocols.json")?;
    let protocols_html = corridor_eval::report::folds::write_protocols_report(out, &file)?;
    Ok(ProtocolsOutcome { protocols_html, file, runs })
}
