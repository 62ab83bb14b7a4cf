//! `cv.json` (`corridor cv`: K-fold cross-validation, paper §II-C) and `protocols.json`
//! (`corridor pipeline --protocol both`: the grouped and the paper split side by side). Schema:
//! `schema/cv.schema.json`. Undefined values (R² of a constant truth, a spread over one fold) are
//! `null`, never NaN.

use crate::dataset::{Noise, SplitProtocol};
use crate::error::SchemaError;
use crate::metrics::Regression;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The training budget every fold (or both protocols) got: the settings that decide a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainBudget {
    /// `resnet18` or `small`.
    pub model: String,
    pub epochs: usize,
    pub input_size: u32,
    pub batch: usize,
    pub lr: f64,
    pub seed: u64,
}

/// `cv.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvFile {
    pub schema_version: u32,
    pub tool_version: String,
    /// The source folder as given on the command line.
    pub source: String,
    pub split_protocol: SplitProtocol,
    pub folds: u32,
    /// Seed of the build (split, folds, noises), the training and the bootstrap.
    pub seed: u64,
    pub train: TrainBudget,
    /// One entry per fold, in fold order.
    pub per_fold: Vec<CvFold>,
    /// Per test set (clean first, then each noise): mean and spread over the folds, and the
    /// pooled out-of-fold scores (every held-out image of every fold at once).
    pub summary: Vec<CvSummary>,
}

/// One fold: a model trained on the other K − 1 folds, scored on this one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvFold {
    /// 0-based, as in metadata.csv's `fold` column.
    pub fold: u32,
    pub train_images: usize,
    pub val_images: usize,
    pub best_epoch: usize,
    pub best_val_r2: Option<f64>,
    /// The held-out fold's test sets: clean, then each noise present.
    pub test_sets: Vec<CvTestSet>,
}

/// CNN and TVS on one held-out test set (point estimates; the fold's metrics.json has the
/// bootstrap intervals).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvTestSet {
    pub noise: Noise,
    pub n: usize,
    pub r2: Option<f64>,
    pub mae: f64,
    pub rmse: f64,
    /// TVS on the images it answered, and its NIL rate over all.
    pub tvs_n: usize,
    pub tvs_r2: Option<f64>,
    pub tvs_mae: Option<f64>,
    pub tvs_nil_rate: f64,
}

/// Mean and sample standard deviation (n − 1 in the denominator, as pandas' `std`) of one
/// figure over the folds where it is defined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    pub n_folds: usize,
    pub mean: Option<f64>,
    pub std: Option<f64>,
}

/// One test set over all folds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvSummary {
    pub noise: Noise,
    pub r2: MeanStd,
    pub mae: MeanStd,
    pub rmse: MeanStd,
    pub tvs_r2: MeanStd,
    /// R² / MAE / RMSE over the union of the held-out images of every fold.
    pub pooled_n: usize,
    pub pooled_r2: Option<f64>,
    pub pooled_mae: Option<f64>,
    pub pooled_rmse: Option<f64>,
}

/// `protocols.json`: one training budget, two splits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolsFile {
    pub schema_version: u32,
    pub tool_version: String,
    pub source: String,
    pub train: TrainBudget,
    /// `grouped` first, then `paper`.
    pub protocols: Vec<ProtocolResult>,
    /// Per test set present under both: paper R² − grouped R² (what the leak adds).
    pub r2_gain_from_leak: Vec<NoiseDelta>,
}

/// One protocol's run and its scores on its own test sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolResult {
    pub protocol: SplitProtocol,
    /// The run's folder, relative to the output folder (`grouped/`, `paper/`).
    pub dir: String,
    pub train_images: usize,
    pub val_images: usize,
    /// Test images whose source also has an image in train or val (0 under `grouped`).
    pub test_images_with_twin_in_training: usize,
    pub test_images: usize,
    /// CNN on each test set (clean first), with the bootstrap intervals of metrics.json.
    pub test_sets: Vec<ProtocolTestSet>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolTestSet {
    pub noise: Noise,
    pub cnn: Regression,
    /// TVS's R² on the images it answered (the same under both protocols up to the draw of images).
    pub tvs_r2: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseDelta {
    pub noise: Noise,
    pub delta: Option<f64>,
}

/// Read cv.json, rejecting other schema versions.
pub fn read_cv(path: &Path) -> Result<CvFile, SchemaError> {
    crate::io::read_versioned_json(path)
}

/// Read protocols.json, rejecting other schema versions.
pub fn read_protocols(path: &Path) -> Result<ProtocolsFile, SchemaError> {
    crate::io::read_versioned_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn budget() -> TrainBudget {
        TrainBudget { model: "small".into(), epochs: 2, input_size: 32, batch: 8, lr: 0.005, seed: 1 }
    }

    fn sample() -> CvFile {
        let ms = MeanStd { n_folds: 3, mean: Some(0.5), std: None };
        CvFile {
            schema_version: crate::SCHEMA_VERSION,
            tool_version: "0.1.0".into(),
            source: "sample_data".into(),
            split_protocol: SplitProtocol::Paper,
            folds: 3,
            seed: 1,
            train: budget(),
            per_fold: vec![CvFold {
                fold: 0,
                train_images: 10,
                val_images: 2,
                best_epoch: 1,
                best_val_r2: None,
                test_sets: vec![CvTestSet {
                    noise: Noise::Clean,
                    n: 4,
                    r2: Some(0.5),
                    mae: 0.1,
                    rmse: 0.2,
                    tvs_n: 3,
                    tvs_r2: None,
                    tvs_mae: Some(0.05),
                    tvs_nil_rate: 0.25,
                }],
            }],
            summary: vec![CvSummary {
                noise: Noise::Clean,
                r2: ms,
                mae: ms,
                rmse: ms,
                tvs_r2: ms,
                pooled_n: 12,
                pooled_r2: Some(0.4),
                pooled_mae: None,
                pooled_rmse: None,
            }],
        }
    }

    #[test]
    fn cv_round_trip_and_version_check() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cv.json");
        let m = sample();
        crate::io::write_atomic(&p, &serde_json::to_vec_pretty(&m).unwrap()).unwrap();
        assert_eq!(read_cv(&p).unwrap(), m);
        let text = std::fs::read_to_string(&p).unwrap().replace("\"schema_version\": 1", "\"schema_version\": 2");
        std::fs::write(&p, text).unwrap();
        assert!(read_cv(&p).unwrap_err().to_string().contains("unsupported schema_version 2 "));
    }

    /// The JSON Schema shipped in `schema/` names every field the Rust types write.
    #[test]
    fn json_schema_lists_every_written_field() {
        let schema: serde_json::Value =
            serde_json::from_str(include_str!("../cv.schema.json")).expect("cv.schema.json parses");
        let defs = schema["$defs"].as_object().unwrap();
        let written = serde_json::to_value(sample()).unwrap();
        let reg = Regression { n: 1, r2: None, r2_ci: None, mae: 0.0, mae_ci: None, rmse: 0.0, rmse_ci: None };
        let protocols = serde_json::to_value(ProtocolsFile {
            schema_version: 1,
            tool_version: "0.1.0".into(),
            source: "s".into(),
            train: budget(),
            protocols: vec![ProtocolResult {
                protocol: SplitProtocol::Grouped,
                dir: "grouped".into(),
                train_images: 1,
                val_images: 1,
                test_images_with_twin_in_training: 0,
                test_images: 1,
                test_sets: vec![ProtocolTestSet { noise: Noise::Clean, cnn: reg, tvs_r2: None }],
            }],
            r2_gain_from_leak: vec![NoiseDelta { noise: Noise::Clean, delta: None }],
        })
        .unwrap();
        for (def, value) in [
            ("cv", &written),
            ("train_budget", &written["train"]),
            ("fold", &written["per_fold"][0]),
            ("test_set", &written["per_fold"][0]["test_sets"][0]),
            ("summary", &written["summary"][0]),
            ("mean_std", &written["summary"][0]["r2"]),
            ("protocols", &protocols),
            ("protocol_result", &protocols["protocols"][0]),
            ("protocol_test_set", &protocols["protocols"][0]["test_sets"][0]),
            ("noise_delta", &protocols["r2_gain_from_leak"][0]),
        ] {
            let p = defs[def]["properties"].as_object().unwrap_or_else(|| panic!("$defs.{def} missing"));
            for k in value.as_object().unwrap().keys() {
                assert!(p.contains_key(k), "cv.schema.json $defs.{def} lacks `{k}`");
            }
        }
    }
}
