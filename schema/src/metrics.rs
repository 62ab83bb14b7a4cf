//! `metrics.json`: everything `corridor eval` measured, machine-readable (schema:
//! `schema/metrics.schema.json`). Undefined values (R² of a constant truth, an FP score with no
//! wrong prediction, κ with one judge) are `null`, never NaN.

use crate::dataset::Noise;
use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsFile {
    pub schema_version: u32,
    pub tool_version: String,
    /// The run folder and the dataset folder as given on the command line.
    pub run: String,
    pub dataset: String,
    pub bootstrap: BootstrapSettings,
    /// The clean test set first, then one entry per single-noise test set present.
    pub test_sets: Vec<TestSetMetrics>,
    /// Scores on the unreliable split against human LEFT/RIGHT judgments; `null` when the dataset
    /// has no unreliable images or no judgments.
    pub unreliable: Option<UnreliableMetrics>,
    /// A heatmap run's attention spread, reliable against unreliable images; `null` for other
    /// runs (and in files written before it existed).
    #[serde(default)]
    pub attention: Option<AttentionMetrics>,
    /// The paper's reported numbers, for the side-by-side table.
    pub paper: PaperNumbers,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BootstrapSettings {
    pub resamples: usize,
    /// Confidence level of every interval, e.g. 0.95.
    pub level: f64,
    pub seed: u64,
}

/// R², MAE and RMSE of ω (rad/s, clockwise-positive) with percentile-bootstrap intervals
/// `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Regression {
    pub n: usize,
    pub r2: Option<f64>,
    pub r2_ci: Option<[f64; 2]>,
    pub mae: f64,
    pub mae_ci: Option<[f64; 2]>,
    pub rmse: f64,
    pub rmse_ci: Option<[f64; 2]>,
}

/// One test set: the clean test images, or their copies under one noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestSetMetrics {
    pub noise: Noise,
    pub n_images: usize,
    /// The CNN on every image of the set.
    pub cnn: Regression,
    pub tvs: TvsMetrics,
    /// The vanishing point's u coordinate (pixels of the image) implied by each ω.
    pub x_v: XvErrors,
}

/// The traditional baseline on the same images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TvsMetrics {
    /// Share of images where TVS returned NIL (no ω).
    pub nil_rate: f64,
    /// NIL reason → count.
    pub nil_reasons: BTreeMap<String, usize>,
    /// TVS on the images it answered.
    pub answered: Option<Regression>,
    /// The CNN on exactly those answered images (a like-for-like comparison).
    pub cnn_on_answered: Option<Regression>,
    /// TVS's R² over all images, a NIL counted as ω = 0 (go straight): what a robot would get.
    pub r2_nil_as_straight: Option<f64>,
    /// Images with a full answer (VP and median line): the ones `answered` scores. Above, a
    /// partial answer counts as a NIL (the paper's TVS has none); the `_with_partial` fields
    /// score the second way, partial answers (VP only: ω from x_v, θ_v = 0) included.
    #[serde(default)]
    pub n_ok: usize,
    /// Images with a partial answer (VP found, median line not).
    #[serde(default)]
    pub n_partial: usize,
    /// Images with no answer at all.
    #[serde(default)]
    pub n_nil: usize,
    /// Partial answers by the reason the median line is missing.
    #[serde(default)]
    pub partial_reasons: BTreeMap<String, usize>,
    /// TVS on the images it answered fully or partially.
    #[serde(default)]
    pub answered_with_partial: Option<Regression>,
    /// The CNN on exactly those images.
    #[serde(default)]
    pub cnn_on_answered_with_partial: Option<Regression>,
    /// As `r2_nil_as_straight`, partial answers taken as given.
    #[serde(default)]
    pub r2_nil_as_straight_with_partial: Option<f64>,
}

/// Errors of the vanishing point's horizontal position in pixels: the CNN's deep feature (x_v
/// from the predicted ω by Cardano, paper eq. 9) and TVS's VP, each against the ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct XvErrors {
    /// Where the ground-truth x_v comes from: `labels` (the annotated VP) or `deep_feature` (x_v
    /// of the labelled ω by eq. 9, when the dataset carries no VP) or `unavailable` (labels not
    /// in paper units: the deep feature has no pixel position without intrinsics).
    pub ground_truth: String,
    pub n: usize,
    /// Mean |u_cnn − u_gt| in pixels over every image.
    pub cnn_mae_px: Option<f64>,
    /// Mean |u_tvs − u_gt| in pixels over the images TVS answered.
    pub tvs_mae_px: Option<f64>,
    /// The same over the images TVS answered fully or partially.
    #[serde(default)]
    pub tvs_mae_px_with_partial: Option<f64>,
    /// The CNN's error on the same images TVS answered.
    pub cnn_mae_px_on_tvs_answered: Option<f64>,
    /// Median |u_tvs − u_gt| in pixels (TVS fails big when it fails).
    pub tvs_median_px: Option<f64>,
    pub cnn_median_px: Option<f64>,
    /// The u of a heatmap run's heat centroid (the point its ω was read from, eq. 9; `corridor
    /// predict --overlay` rings it; no VP estimate), mean and median |u − u_gt| over every
    /// image; `null` for other runs. (Absent from files written before it existed: `null`.)
    #[serde(default)]
    pub attention_mae_px: Option<f64>,
    #[serde(default)]
    pub attention_median_px: Option<f64>,
}

/// How wide a heatmap run's heat lies about its centroid (`predict --json`'s
/// `attention_spread`, 1 = half the frame) on the clean test images against the unreliable ones:
/// a network that spreads its heat when the VP is out of view says when not to trust it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttentionMetrics {
    /// Clean test images (VP in view) and clean unreliable images (VP out of view).
    pub n_reliable: usize,
    pub n_unreliable: usize,
    pub spread_median_reliable: Option<f64>,
    pub spread_median_unreliable: Option<f64>,
    /// ROC AUC of the spread as a score for "unreliable" (0.5 a coin, 1 a perfect flag); `null`
    /// without images on either side.
    pub spread_auc: Option<f64>,
    /// Risk against coverage: the CNN on the clean test images of narrowest spread, for each
    /// share kept (1, 0.9, 0.75, 0.5). Empty without clean test images.
    #[serde(default)]
    pub coverage: Vec<SpreadCoverage>,
}

/// The CNN on the ⌈keep · n⌉ clean test images of narrowest spread (ties by file name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpreadCoverage {
    pub keep: f64,
    pub n: usize,
    /// The widest spread kept: answering only at or under it keeps this share.
    pub max_spread: f64,
    pub cnn_r2: Option<f64>,
    pub cnn_mae: f64,
}

/// Accuracy (eq. 11) and false-positive score (eq. 12) of one judge's pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassScore {
    pub annotator: String,
    pub pass: u8,
    /// Images judged left or right in this pass that have a prediction (unsure ones are left out).
    pub n: usize,
    pub accuracy: Option<f64>,
    pub fp_score: Option<f64>,
}

/// How often one judge gave the same answer to the same image in every pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Consistency {
    pub annotator: String,
    /// Images this judge saw in more than one pass.
    pub n_images: usize,
    /// Share of those with one answer in every pass.
    pub consistency: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnreliableMetrics {
    pub n_images: usize,
    pub n_judgments: usize,
    /// Judgments whose image is not in the dataset's unreliable split (ignored).
    pub n_unmatched: usize,
    pub per_pass: Vec<PassScore>,
    /// Means over the judges' passes, as the paper averages them.
    pub accuracy_mean: Option<f64>,
    pub fp_score_mean: Option<f64>,
    /// The largest |ω| of the test set, and the FP score as a percentage of it.
    pub max_test_abs_omega: Option<f64>,
    pub fp_score_pct_of_max: Option<f64>,
    pub consistency: Vec<Consistency>,
    pub consistency_mean: Option<f64>,
    /// Inter-judge agreement (Fleiss' κ) on left/right/unsure, each judge's majority answer over
    /// their passes per image, over the images every judge answered; `null` with one judge.
    pub fleiss_kappa: Option<f64>,
    /// TVS on the unreliable images: NIL rate and the same accuracy/FP over its answers.
    pub tvs_nil_rate: f64,
    /// Share of the unreliable images TVS answered partially (counted as NIL above).
    #[serde(default)]
    pub tvs_partial_rate: f64,
    pub tvs_accuracy_mean: Option<f64>,
    pub tvs_fp_score_mean: Option<f64>,
}

/// What the paper reports (Dorbala et al. 2019, §IV).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperNumbers {
    /// R² ≈ 0.88 on the clean test set and on each single-noise test set.
    pub r2: f64,
    pub accuracy: f64,
    pub fp_score: f64,
}

impl PaperNumbers {
    pub const PAPER: PaperNumbers = PaperNumbers { r2: 0.88, accuracy: 0.7875, fp_score: 0.180 };
}

/// Read metrics.json, rejecting other schema versions.
pub fn read_metrics(path: &Path) -> Result<MetricsFile, SchemaError> {
    crate::io::read_versioned_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MetricsFile {
        let reg = Regression {
            n: 3,
            r2: Some(0.5),
            r2_ci: Some([0.1, 0.9]),
            mae: 0.2,
            mae_ci: None,
            rmse: 0.3,
            rmse_ci: Some([0.2, 0.4]),
        };
        MetricsFile {
            schema_version: crate::SCHEMA_VERSION,
            tool_version: "0.1.0".into(),
            run: "runs/r".into(),
            dataset: "ds".into(),
            bootstrap: BootstrapSettings { resamples: 10, level: 0.95, seed: 0 },
            test_sets: vec![TestSetMetrics {
                noise: Noise::Clean,
                n_images: 3,
                cnn: reg,
                tvs: TvsMetrics {
                    nil_rate: 1.0 / 3.0,
                    nil_reasons: BTreeMap::from([("too few segments".to_string(), 1)]),
                    answered: None,
                    cnn_on_answered: Some(reg),
                    r2_nil_as_straight: None,
                    n_ok: 1,
                    n_partial: 1,
                    n_nil: 1,
                    partial_reasons: BTreeMap::from([("no_floor_wall_pair".to_string(), 1)]),
                    answered_with_partial: Some(reg),
                    cnn_on_answered_with_partial: Some(reg),
                    r2_nil_as_straight_with_partial: Some(0.5),
                },
                x_v: XvErrors {
                    ground_truth: "labels".into(),
                    n: 3,
                    cnn_mae_px: Some(4.0),
                    tvs_mae_px: None,
                    tvs_mae_px_with_partial: Some(2.0),
                    cnn_mae_px_on_tvs_answered: None,
                    tvs_median_px: None,
                    cnn_median_px: Some(3.0),
                    attention_mae_px: Some(3.5),
                    attention_median_px: None,
                },
            }],
            unreliable: None,
            attention: Some(AttentionMetrics {
                n_reliable: 3,
                n_unreliable: 2,
                spread_median_reliable: Some(0.4),
                spread_median_unreliable: Some(0.7),
                spread_auc: Some(0.9),
                coverage: vec![SpreadCoverage { keep: 0.5, n: 2, max_spread: 0.41, cnn_r2: Some(0.8), cnn_mae: 0.1 }],
            }),
            paper: PaperNumbers::PAPER,
        }
    }

    #[test]
    fn metrics_round_trip_and_version_check() {
        let m = sample();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("metrics.json");
        std::fs::write(&p, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
        assert_eq!(read_metrics(&p).unwrap(), m);
        let text = std::fs::read_to_string(&p).unwrap().replace("\"schema_version\": 1", "\"schema_version\": 9");
        std::fs::write(&p, text).unwrap();
        assert!(read_metrics(&p).unwrap_err().to_string().contains("unsupported schema_version 9 "));
    }

    /// The JSON Schema shipped in `schema/` names every field the Rust type writes.
    #[test]
    fn json_schema_lists_every_written_field() {
        let schema: serde_json::Value =
            serde_json::from_str(include_str!("../metrics.schema.json")).expect("metrics.schema.json parses");
        let written = serde_json::to_value(sample()).unwrap();
        let top = written.as_object().unwrap();
        let props = schema["properties"].as_object().unwrap();
        for k in top.keys() {
            assert!(props.contains_key(k), "metrics.schema.json lacks top-level `{k}`");
        }
        let defs = schema["$defs"].as_object().unwrap();
        for (def, value) in [
            ("regression", &written["test_sets"][0]["cnn"]),
            ("test_set", &written["test_sets"][0]),
            ("tvs", &written["test_sets"][0]["tvs"]),
            ("x_v", &written["test_sets"][0]["x_v"]),
            ("attention", &written["attention"]),
        ] {
            let p = defs[def]["properties"].as_object().unwrap();
            for k in value.as_object().unwrap().keys() {
                assert!(p.contains_key(k), "metrics.schema.json $defs.{def} lacks `{k}`");
            }
        }
        let band = defs["attention"]["properties"]["coverage"]["items"]["properties"].as_object().unwrap();
        for k in written["attention"]["coverage"][0].as_object().unwrap().keys() {
            assert!(band.contains_key(k), "metrics.schema.json $defs.attention.coverage lacks `{k}`");
        }
        let u = serde_json::to_value(UnreliableMetrics {
            n_images: 0,
            n_judgments: 0,
            n_unmatched: 0,
            per_pass: vec![],
            accuracy_mean: None,
            fp_score_mean: None,
            max_test_abs_omega: None,
            fp_score_pct_of_max: None,
            consistency: vec![],
            consistency_mean: None,
            fleiss_kappa: None,
            tvs_nil_rate: 0.0,
            tvs_partial_rate: 0.0,
            tvs_accuracy_mean: None,
            tvs_fp_score_mean: None,
        })
        .unwrap();
        let p = defs["unreliable"]["properties"].as_object().unwrap();
        for k in u.as_object().unwrap().keys() {
            assert!(p.contains_key(k), "metrics.schema.json $defs.unreliable lacks `{k}`");
        }
    }
}
