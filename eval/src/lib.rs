//! corridor-eval: scores a trained run on a dataset's test sets and unreliable images beside the
//! traditional baseline (TVS), and draws every picture the project writes ([`report`]: the
//! evaluation report, the training loss curve, the drive trajectories). The only crate that links
//! plotters.
//!
//! Must never depend on: clap, the annotator, or the CLI.
//!
//! `corridor eval`: score a trained run on a dataset's test sets and unreliable images, beside
//! the traditional baseline (TVS), and write metrics.json, PNG plots and report.html.
//!
//! The flow: `infer` runs the CNN and TVS over every test and unreliable image →
//! [`score::ImageResult`]s; `score` turns them (and the human judgments, `unreliable`) into a
//! [`corridor_schema::MetricsFile`]; [`crate::report::write`] draws and writes the report;
//! [`predictions`] writes the per-image results beside it (predictions.csv).

pub mod ground_truth;
pub mod infer;
pub mod judgments;
pub mod predictions;
pub mod report;
pub mod score;
pub mod unreliable;

use anyhow::{Context, Result};
use corridor_core::metrics::Bootstrap;
use corridor_schema::MetricsFile;
use std::path::{Path, PathBuf};

/// Settings of one evaluation.
#[derive(Debug, Clone, Default)]
pub struct EvalConfig {
    pub bootstrap: Bootstrap,
    /// The source's annotation journal: the annotated VPs the x_v comparison measures against
    /// (without it, the ground-truth x_v is the deep feature of the labelled ω).
    pub annotations: Option<PathBuf>,
    pub infer: infer::InferConfig,
}

/// What an evaluation wrote.
pub struct EvalOutcome {
    pub report_html: PathBuf,
    pub metrics: MetricsFile,
}

/// The judgments files to use: the ones given, or else the dataset's own `judgments.csv`
/// (`corridor build` copies the source's there) when it exists.
pub fn judgment_files(dataset: &Path, given: &[PathBuf]) -> Vec<PathBuf> {
    if !given.is_empty() {
        return given.to_vec();
    }
    let own = dataset.join("judgments.csv");
    if own.is_file() { vec![own] } else { Vec::new() }
}

/// Evaluate `run` on `dataset` and write the report into `out`.
pub fn evaluate(
    run: &Path,
    dataset: &Path,
    judgments: &[PathBuf],
    out: &Path,
    cfg: &EvalConfig,
) -> Result<EvalOutcome> {
    let metadata = corridor_schema::dataset::read_metadata(&dataset.join("metadata.csv"))?;
    let manifest = corridor_schema::dataset::read_manifest(&dataset.join("dataset.json"))?;
    let files = judgment_files(dataset, judgments);
    let paths: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let judged = judgments::load(&paths, &metadata)?;
    if !metadata.iter().any(|r| r.split == corridor_schema::Split::Test) {
        anyhow::bail!("{}: the dataset has no test split to evaluate on", dataset.join("metadata.csv").display());
    }
    let gt_vp = match &cfg.annotations {
        Some(p) => ground_truth::annotated_vp_fraction(p)?,
        None => Default::default(),
    };
    let inferred = infer::infer(run, dataset, &metadata, &gt_vp, &cfg.infer)?;
    let ctx = score::ScoreContext {
        run: run.display().to_string(),
        dataset: dataset.display().to_string(),
        bootstrap: cfg.bootstrap,
        // The deep feature is defined in the paper's units with its gain (eq. 9).
        lambda: (manifest.profile == "paper").then_some(corridor_core::control::Gains::PAPER.lambda),
    };
    let metrics = score::score(&inferred.results, &judged, &ctx);
    let mut strip: Vec<crate::report::StripImage<'_>> = inferred
        .strip
        .into_iter()
        .map(|(image, i)| crate::report::StripImage { image, result: &inferred.results[i] })
        .collect();
    // Left turns to right turns, so the arrows read as a sweep.
    strip.sort_by(|a, b| {
        let key = |s: &crate::report::StripImage<'_>| s.result.truth.unwrap_or(0.0);
        key(a).total_cmp(&key(b)).then_with(|| a.result.file_name.cmp(&b.result.file_name))
    });
    let report_html = crate::report::write(out, &metrics, &inferred.results, &strip)
        .with_context(|| format!("writing the report into {}", out.display()))?;
    predictions::write(&out.join("predictions.csv"), &inferred.results, &metadata, ctx.lambda)?;
    Ok(EvalOutcome { report_html, metrics })
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "—".into())
}

/// Three lines a person reads after a run: the clean test set, the noisy ones, the unreliable
/// images — each beside TVS and the paper (and, for a heatmap run, how its heat's spread tells
/// the unreliable images from the clean test images).
pub fn summary_lines(m: &MetricsFile) -> [String; 3] {
    use corridor_schema::Noise;
    let clean = m.test_sets.iter().find(|t| t.noise == Noise::Clean);
    let first = match clean {
        Some(c) => format!(
            "clean test set (n = {}): CNN R² {} [{}], MAE {:.3} rad/s · TVS R² {} on {} answered, NIL {:.0} % ({} of them \
             partial: R² {} with them) · paper R² ≈ {:.2}",
            c.n_images,
            fmt(c.cnn.r2, 3),
            c.cnn.r2_ci.map(|[a, b]| format!("{a:.3}, {b:.3}")).unwrap_or_else(|| "—".into()),
            c.cnn.mae,
            fmt(c.tvs.answered.and_then(|r| r.r2), 3),
            c.tvs.answered.map_or(0, |r| r.n),
            c.tvs.nil_rate * 100.0,
            c.tvs.n_partial,
            fmt(c.tvs.answered_with_partial.and_then(|r| r.r2), 3),
            m.paper.r2
        ),
        None => "clean test set: none".into(),
    };
    let noisy: Vec<String> = m
        .test_sets
        .iter()
        .filter(|t| t.noise != Noise::Clean)
        .map(|t| format!("{} {} (TVS {})", t.noise, fmt(t.cnn.r2, 3), fmt(t.tvs.answered.and_then(|r| r.r2), 3)))
        .collect();
    let second = if noisy.is_empty() {
        "noisy test sets: none".into()
    } else {
        format!("noisy test sets, CNN R²: {}", noisy.join(", "))
    };
    let mut third = match &m.unreliable {
        Some(u) => format!(
            "unreliable images (n = {}): CNN accuracy {} %, FP score {} · TVS answers {:.0} % ({} %, {}) · paper 78.75 %, \
             0.180 · Fleiss' κ {}",
            u.n_images,
            fmt(u.accuracy_mean.map(|a| a * 100.0), 1),
            fmt(u.fp_score_mean, 3),
            (1.0 - u.tvs_nil_rate) * 100.0,
            fmt(u.tvs_accuracy_mean.map(|a| a * 100.0), 1),
            fmt(u.tvs_fp_score_mean, 3),
            fmt(u.fleiss_kappa, 2)
        ),
        None => "unreliable images: no judgments to score against".into(),
    };
    // A heatmap run says where it is unsure: the spread of its heat.
    if let Some(a) = &m.attention {
        third.push_str(&format!(
            " · CNN attention spread {} on them vs {} on clean test images (AUC {})",
            fmt(a.spread_median_unreliable, 3),
            fmt(a.spread_median_reliable, 3),
            fmt(a.spread_auc, 3)
        ));
    }
    [first, second, third]
}
