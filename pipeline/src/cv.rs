//! `corridor cv`: K-fold cross-validation (paper §II-C) — build once with K folds, train K
//! models (fold k held out, the others trained on, a slice of them validating), score each on its
//! held-out fold with corridor-eval (clean and per noise, TVS beside it), and sum it up in
//! `cv.json` and a report page.
//!
//! OUT/ holds:
//! - `cv-settings.json` — what this cv was asked for; a rerun must ask the same (or `--force`);
//! - `dataset/` — the build: every reliable source in a fold, each with all four noises (so every
//!   held-out fold has a full test set per noise; [`corridor_dataset::folds`]);
//! - `folds/fold-N/` — `dataset/` (the fold's view: images hard-linked), `run/` (`corridor train`),
//!   `report/` (`corridor eval`: metrics.json, predictions.csv, report.html) and `fold.json`,
//!   written last: a fold with it is complete and skipped by a rerun, one without it is
//!   continued (its training resumes from the last checkpoint);
//! - `cv.json`, `report.html`, `cv_r2.png`, `cv_tvs.png`.

use anyhow::{Context, Result, bail};
use corridor_core::control::LabelProfile;
use corridor_core::metrics::{mae, mean, r2_score, rmse, sample_std};
use corridor_dataset::build::{BuildOptions, build};
use corridor_dataset::folds::write_fold_view;
use corridor_dataset::split::SplitConfig;
use corridor_eval::{EvalConfig, evaluate};
use corridor_schema::cv::{CvFile, CvFold, CvSummary, CvTestSet, MeanStd, TrainBudget};
use corridor_schema::io::write_atomic;
use corridor_schema::predictions::read_predictions;
use corridor_schema::{Noise, Split, SplitProtocol};
use corridor_trainer::{DeviceChoice, RunControl, TrainConfig, train_with};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What to cross-validate.
#[derive(Debug, Clone)]
pub struct CvConfig {
    pub folds: u32,
    pub protocol: SplitProtocol,
    /// Seed of the build (folds, noises), of every fold's training and of the bootstrap.
    pub seed: u64,
    /// Every fold's training settings (its `seed` is replaced by [`Self::seed`]).
    pub train: TrainConfig,
    /// Share of the training folds' pool that validates (by source, or by image under `paper`).
    pub val_share: f64,
    /// Bootstrap resamples of each fold's intervals.
    pub resamples: usize,
    /// Start over: remove OUT's dataset, folds and results first.
    pub force: bool,
    pub progress: bool,
    /// Where every fold trains (not part of the settings: a rerun may move to another device).
    pub device: DeviceChoice,
}

/// What a cross-validation wrote.
#[derive(Debug, Clone)]
pub struct CvOutcome {
    pub cv: CvFile,
    pub cv_json: PathBuf,
    pub report_html: PathBuf,
    /// Folds trained and scored by this call, and folds found complete and skipped.
    pub done_now: Vec<u32>,
    pub skipped: Vec<u32>,
}

/// `cv-settings.json`: everything that decides the results, so a rerun can tell a continuation
/// from a different experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CvSettings {
    /// Canonical, so `./src` and `src` are the same source.
    source: PathBuf,
    /// sha256 of the source's annotations.jsonl, then of its judgments.csv (or "none"): the
    /// dataset of a resumed cv is reused, so an edited journal must not go unnoticed.
    #[serde(default)]
    inputs_sha256: String,
    folds: u32,
    protocol: SplitProtocol,
    seed: u64,
    val_share: f64,
    resamples: usize,
    train: TrainConfig,
}

const SETTINGS: &str = "cv-settings.json";

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(v)?;
    bytes.push(b'\n');
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

fn settings_bytes(s: &CvSettings) -> Result<Vec<u8>> {
    let mut bytes = serde_json::to_vec_pretty(s)?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// The fold's summary from its evaluation and training.
fn fold_result(k: u32, metrics: &corridor_schema::MetricsFile, t: &corridor_trainer::TrainSummary) -> CvFold {
    CvFold {
        fold: k,
        train_images: t.train_images,
        val_images: t.val_images,
        best_epoch: t.best_epoch,
        best_val_r2: t.best_val_r2.is_finite().then_some(t.best_val_r2),
        test_sets: metrics
            .test_sets
            .iter()
            .map(|s| CvTestSet {
                noise: s.noise,
                n: s.n_images,
                r2: s.cnn.r2,
                mae: s.cnn.mae,
                rmse: s.cnn.rmse,
                tvs_n: s.tvs.answered.map_or(0, |a| a.n),
                tvs_r2: s.tvs.answered.and_then(|a| a.r2),
                tvs_mae: s.tvs.answered.map(|a| a.mae),
                tvs_nil_rate: s.tvs.nil_rate,
            })
            .collect(),
    }
}

fn mean_std(values: &[f64]) -> MeanStd {
    MeanStd { n_folds: values.len(), mean: mean(values), std: sample_std(values) }
}

/// Mean ± sd over folds per test set, and the pooled scores over every fold's held-out images
/// (`pooled`: per noise, (truth, CNN) of all held-out images).
pub fn summarize(per_fold: &[CvFold], pooled: &[(Noise, Vec<(f64, f64)>)]) -> Vec<CvSummary> {
    Noise::ALL
        .iter()
        .filter(|n| per_fold.iter().any(|f| f.test_sets.iter().any(|t| t.noise == **n)))
        .map(|&noise| {
            let sets: Vec<&CvTestSet> =
                per_fold.iter().filter_map(|f| f.test_sets.iter().find(|t| t.noise == noise)).collect();
            let pick =
                |f: &dyn Fn(&CvTestSet) -> Option<f64>| -> Vec<f64> { sets.iter().filter_map(|t| f(t)).collect() };
            let (truth, pred): (Vec<f64>, Vec<f64>) =
                pooled.iter().filter(|(n, _)| *n == noise).flat_map(|(_, v)| v.iter().copied()).unzip();
            CvSummary {
                noise,
                r2: mean_std(&pick(&|t| t.r2)),
                mae: mean_std(&pick(&|t| Some(t.mae))),
                rmse: mean_std(&pick(&|t| Some(t.rmse))),
                tvs_r2: mean_std(&pick(&|t| t.tvs_r2)),
                pooled_n: truth.len(),
                pooled_r2: r2_score(&truth, &pred),
                pooled_mae: (!truth.is_empty()).then(|| mae(&truth, &pred)),
                pooled_rmse: (!truth.is_empty()).then(|| rmse(&truth, &pred)),
            }
        })
        .collect()
}

/// Cross-validate `source` into `out`; progress goes to stderr.
pub fn cross_validate(source: &Path, out: &Path, cfg: &CvConfig) -> Result<CvOutcome> {
    if cfg.folds < 2 {
        bail!("--folds needs at least 2 folds, got {}", cfg.folds);
    }
    if !(cfg.val_share > 0.0 && cfg.val_share < 1.0) {
        bail!("the validation share must be in (0, 1), got {}", cfg.val_share);
    }
    let train = TrainConfig { seed: cfg.seed, ..cfg.train.clone() };
    // Before anything is built or written: a bad --lr used to surface after an 80 MB build.
    train.validate()?;
    let canonical = source.canonicalize().with_context(|| format!("source folder {}", source.display()))?;
    let hash = |name: &str| {
        let p = canonical.join(name);
        if p.is_file() {
            corridor_schema::image_io::sha256_file(&p).map_err(anyhow::Error::from)
        } else {
            Ok("none".into())
        }
    };
    let settings = CvSettings {
        source: canonical.clone(),
        inputs_sha256: format!("{} {}", hash("annotations.jsonl")?, hash("judgments.csv")?),
        folds: cfg.folds,
        protocol: cfg.protocol,
        seed: cfg.seed,
        val_share: cfg.val_share,
        resamples: cfg.resamples,
        // Only what decides the numbers (hyperparameters, not the device or the progress bar).
        train: train.clone(),
    };
    let settings_path = out.join(SETTINGS);
    let (dataset, folds_dir) = (out.join("dataset"), out.join("folds"));
    if cfg.force {
        for p in [&dataset, &folds_dir] {
            if p.exists() {
                std::fs::remove_dir_all(p).with_context(|| format!("removing {}", p.display()))?;
            }
        }
        for f in [SETTINGS, "cv.json", "report.html", "cv_r2.png", "cv_tvs.png"] {
            let _ = std::fs::remove_file(out.join(f));
        }
    } else if settings_path.is_file() {
        let bytes = std::fs::read(&settings_path).with_context(|| format!("reading {}", settings_path.display()))?;
        let old: CvSettings = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a cv-settings file", settings_path.display()))?;
        // Compared as written (the same serializer on both sides), not as parsed floats.
        if bytes != settings_bytes(&settings)? {
            let (a, b) = (serde_json::to_value(&old)?, serde_json::to_value(&settings)?);
            let differs: Vec<String> = a
                .as_object()
                .into_iter()
                .flatten()
                .filter(|(k, v)| b.get(k.as_str()) != Some(v))
                .map(|(k, v)| format!("{k} {v} (now {})", b.get(k.as_str()).unwrap_or(&serde_json::Value::Null)))
                .collect();
            bail!(
                "{}: this folder holds a cv with other settings ({}); pass --force to start over, or choose another --out",
                settings_path.display(),
                differs.join("; ")
            );
        }
    } else if dataset.exists() || folds_dir.exists() {
        bail!("{} holds dataset/ or folds/ but no {SETTINGS}; pass --force to start over", out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let k_total = cfg.folds;
    if dataset.join("dataset.json").is_file() {
        eprintln!("[build] {} exists: reusing it", dataset.display());
    } else {
        eprintln!("[build] {} → {} ({k_total} folds, {} split)", source.display(), dataset.display(), cfg.protocol);
        let opts = BuildOptions {
            profile: LabelProfile::paper(),
            intrinsics: None,
            split: SplitConfig {
                seed: cfg.seed,
                test_share: 0.0,
                val_share: 0.0,
                folds: Some(k_total),
                protocol: cfg.protocol,
            },
            noise: Default::default(),
            force: false,
            progress: cfg.progress,
            all_noises: true,
            unreliable_labels: Default::default(),
            skip_bad_lines: false,
        };
        let summary = build(source, &dataset, &opts)?;
        eprint!("{}", summary.render());
    }
    // Only once the dataset stands: a refused or failed build (too many folds, --out inside
    // the source) leaves no settings behind to block the corrected command.
    write_atomic(&settings_path, &settings_bytes(&settings)?)
        .with_context(|| format!("writing {}", settings_path.display()))?;

    let annotations = source.join("annotations.jsonl");
    let mut per_fold = Vec::new();
    let (mut done_now, mut skipped) = (Vec::new(), Vec::new());
    let mut pooled: Vec<(Noise, Vec<(f64, f64)>)> = Vec::new();
    for k in 0..k_total {
        let dir = folds_dir.join(format!("fold-{k}"));
        let (view, run, report, done) =
            (dir.join("dataset"), dir.join("run"), dir.join("report"), dir.join("fold.json"));
        let tag = format!("[fold {}/{k_total}]", k + 1);
        let fold = if done.is_file() {
            eprintln!("{tag} complete ({} exists): skipped", done.display());
            skipped.push(k);
            let bytes = std::fs::read(&done).with_context(|| format!("reading {}", done.display()))?;
            serde_json::from_slice::<CvFold>(&bytes)
                .with_context(|| format!("{}: not a fold result", done.display()))?
        } else {
            if !view.join("dataset.json").is_file() {
                write_fold_view(&dataset, &view, k, cfg.val_share)?;
            }
            let resume = run.join(corridor_trainer::training::CONFIG_FILE).is_file();
            eprintln!(
                "{tag} {} {} epochs of {} at {} px → {}",
                if resume { "continue" } else { "train" },
                train.epochs,
                train.model.as_str(),
                train.input_size,
                run.display()
            );
            let t = train_with(
                &view,
                &run,
                &train,
                &RunControl { resume, progress: cfg.progress, device: cfg.device },
                &corridor_eval::report::loss_curve::loss_curve_hook,
            )
            .with_context(|| format!("training fold {k} into {}", run.display()))?;
            let mut ecfg =
                EvalConfig { annotations: annotations.is_file().then(|| annotations.clone()), ..EvalConfig::default() };
            ecfg.bootstrap.seed = cfg.seed;
            ecfg.bootstrap.resamples = cfg.resamples;
            ecfg.infer.progress = cfg.progress;
            let e = evaluate(&run, &view, &[], &report, &ecfg)?;
            let fold = fold_result(k, &e.metrics, &t);
            write_json(&done, &fold)?;
            let clean = fold.test_sets.iter().find(|t| t.noise == Noise::Clean);
            eprintln!(
                "{tag} held-out clean R² {} (n = {})",
                clean.and_then(|c| c.r2).map_or("—".into(), |r| format!("{r:.3}")),
                clean.map_or(0, |c| c.n)
            );
            done_now.push(k);
            fold
        };
        let preds = report.join("predictions.csv");
        for r in read_predictions(&preds)?.into_iter().filter(|r| r.split == Split::Test) {
            if let Some(t) = r.omega_true {
                match pooled.iter_mut().find(|(n, _)| *n == r.noise) {
                    Some((_, v)) => v.push((t, r.omega_cnn)),
                    None => pooled.push((r.noise, vec![(t, r.omega_cnn)])),
                }
            }
        }
        per_fold.push(fold);
    }

    let cv = CvFile {
        schema_version: corridor_schema::SCHEMA_VERSION,
        tool_version: corridor_core::TOOL_VERSION.into(),
        source: source.display().to_string(),
        split_protocol: cfg.protocol,
        folds: k_total,
        seed: cfg.seed,
        train: TrainBudget {
            model: train.model.as_str().into(),
            epochs: train.epochs,
            input_size: train.input_size,
            batch: train.batch,
            lr: train.lr,
            seed: train.seed,
        },
        summary: summarize(&per_fold, &pooled),
        per_fold,
    };
    let cv_json = out.join("cv.json");
    write_json(&cv_json, &cv)?;
    let report_html = corridor_eval::report::folds::write_cv_report(out, &cv)?;
    Ok(CvOutcome { cv, cv_json, report_html, done_now, skipped })
}

/// One line per test set: mean ± sd of R² over the folds, and the pooled R².
pub fn summary_lines(cv: &CvFile) -> Vec<String> {
    let f = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.3}"));
    cv.summary
        .iter()
        .map(|s| {
            format!(
                "{:<16} CNN R² {} ± {} over {} folds (pooled {} on {} images) · TVS R² {}",
                s.noise.as_str(),
                f(s.r2.mean),
                f(s.r2.std),
                s.r2.n_folds,
                f(s.pooled_r2),
                s.pooled_n,
                f(s.tvs_r2.mean)
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ts(noise: Noise, r2: Option<f64>, mae: f64) -> CvTestSet {
        CvTestSet { noise, n: 4, r2, mae, rmse: mae * 2.0, tvs_n: 0, tvs_r2: None, tvs_mae: None, tvs_nil_rate: 1.0 }
    }

    /// Three folds: R² 0.5, 0.7, 0.9 → mean 0.7, sample sd 0.2; a fold with undefined R² on the
    /// motion set is left out of that mean. Pooled: truth [1, 2, 3, 4], prediction [1, 2, 3, 5]
    /// → SS_res 1, SS_tot 5 → R² 0.8, MAE 0.25, RMSE 0.5.
    #[test]
    fn summary_by_hand() {
        let folds: Vec<CvFold> = [(0.5, Some(0.1)), (0.7, None), (0.9, Some(0.3))]
            .iter()
            .enumerate()
            .map(|(i, &(r, m))| CvFold {
                fold: i as u32,
                train_images: 1,
                val_images: 1,
                best_epoch: 1,
                best_val_r2: None,
                test_sets: vec![ts(Noise::Clean, Some(r), 0.1 * (i + 1) as f64), ts(Noise::Motion, m, 0.2)],
            })
            .collect();
        let pooled = vec![(Noise::Clean, vec![(1.0, 1.0), (2.0, 2.0)]), (Noise::Clean, vec![(3.0, 3.0), (4.0, 5.0)])];
        let s = summarize(&folds, &pooled);
        assert_eq!(s.iter().map(|x| x.noise).collect::<Vec<_>>(), [Noise::Clean, Noise::Motion]);
        let c = &s[0];
        assert_eq!(c.r2.n_folds, 3);
        assert!((c.r2.mean.unwrap() - 0.7).abs() < 1e-12 && (c.r2.std.unwrap() - 0.2).abs() < 1e-12);
        assert!((c.mae.mean.unwrap() - 0.2).abs() < 1e-12 && (c.mae.std.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(c.pooled_n, 4);
        assert!((c.pooled_r2.unwrap() - 0.8).abs() < 1e-12);
        assert_eq!((c.pooled_mae, c.pooled_rmse), (Some(0.25), Some(0.5)));
        let m = &s[1];
        assert_eq!(m.r2.n_folds, 2);
        assert!((m.r2.mean.unwrap() - 0.2).abs() < 1e-12);
        assert!((m.r2.std.unwrap() - 0.02_f64.sqrt()).abs() < 1e-12);
        assert_eq!((m.pooled_n, m.pooled_r2), (0, None));
        assert_eq!(m.tvs_r2, MeanStd { n_folds: 0, mean: None, std: None });
    }
}
