//! `predictions.csv`: one row per evaluated image, written by `corridor eval` (and each fold of
//! `corridor cv`) next to metrics.json, so every number of the report can be recomputed with no
//! code of ours (pandas + scikit-learn: `tests/interop/predictions_check.py` does exactly that).

use crate::dataset::{Noise, Split};
use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One evaluated image (test or unreliable split). Empty cells are undefined values: no label
/// (unreliable images), no TVS answer (NIL), no pixel position (labels not in paper units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRow {
    /// As in metadata.csv (relative to the dataset folder).
    pub file_name: String,
    pub source_id: String,
    pub split: Split,
    pub noise: Noise,
    /// The label, rad/s clockwise-positive; empty on unreliable images.
    pub omega_true: Option<f64>,
    pub omega_cnn: f64,
    /// TVS's ω; empty when it returned NIL.
    pub omega_tvs: Option<f64>,
    /// `ok` (VP and median line found), `nil`, or another status the TVS reports.
    pub tvs_status: String,
    /// Why TVS returned NIL; empty otherwise.
    pub tvs_reason: String,
    /// The vanishing point's u in the image's pixels: the ground truth, where it comes from
    /// (`labels`: the annotated VP, `deep_feature`: the label's ω through eq. 9), the CNN's (its ω
    /// through eq. 9) and TVS's own VP — the columns metrics.json's `x_v` errors are made of.
    pub x_v_true_px: Option<f64>,
    pub x_v_true_from: String,
    pub x_v_cnn_px: Option<f64>,
    pub x_v_tvs_px: Option<f64>,
    /// A partial answer's ω (x_v alone, θ_v = 0) and VP u; empty on every other row. Filling
    /// `omega_tvs` / `x_v_tvs_px` from them gives metrics.json's `*_with_partial` figures. (Absent
    /// from predictions.csv files written before they existed: read as empty.)
    #[serde(default)]
    pub omega_tvs_partial: Option<f64>,
    #[serde(default)]
    pub x_v_tvs_partial_px: Option<f64>,
    /// A heatmap run's heat centroid in the image's pixels (what its ω was read from; `predict
    /// --json`'s `attention`) and the heat's spread about it (1 = half the frame); empty for
    /// other runs (and in files written before they existed).
    #[serde(default)]
    pub attention_u_px: Option<f64>,
    #[serde(default)]
    pub attention_v_px: Option<f64>,
    #[serde(default)]
    pub attention_spread: Option<f64>,
}

pub const PREDICTION_COLUMNS: &[&str] = &[
    "file_name",
    "source_id",
    "split",
    "noise",
    "omega_true",
    "omega_cnn",
    "omega_tvs",
    "tvs_status",
    "tvs_reason",
    "x_v_true_px",
    "x_v_true_from",
    "x_v_cnn_px",
    "x_v_tvs_px",
    "omega_tvs_partial",
    "x_v_tvs_partial_px",
    "attention_u_px",
    "attention_v_px",
    "attention_spread",
];

/// The columns of earlier releases (before the partial answers' two; before the attention's
/// three): what a `corridor cv` fold evaluated by one of them holds, read back when that cv is
/// resumed.
const PREDICTION_COLUMNS_V1: &[&str] = PREDICTION_COLUMNS.split_at(13).0;
const PREDICTION_COLUMNS_V2: &[&str] = PREDICTION_COLUMNS.split_at(15).0;

/// Read predictions.csv (this release's columns, or an earlier release's), rejecting any other
/// column set.
pub fn read_predictions(path: &Path) -> Result<Vec<PredictionRow>, SchemaError> {
    crate::io::read_csv(path, PREDICTION_COLUMNS)
        .or_else(|e| crate::io::read_csv(path, PREDICTION_COLUMNS_V2).map_err(|_| e))
        .or_else(|e| crate::io::read_csv(path, PREDICTION_COLUMNS_V1).map_err(|_| e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_empty_cells_and_exact_floats() {
        let rows = vec![
            PredictionRow {
                file_name: "images/a__clean.png".into(),
                source_id: "a".into(),
                split: Split::Test,
                noise: Noise::Clean,
                omega_true: Some(0.1 + 0.2),
                omega_cnn: -1.0 / 3.0,
                omega_tvs: None,
                tvs_status: "nil".into(),
                tvs_reason: "no consistent VP".into(),
                x_v_true_px: Some(112.5),
                x_v_true_from: "labels".into(),
                x_v_cnn_px: Some(100.0),
                x_v_tvs_px: None,
                omega_tvs_partial: None,
                x_v_tvs_partial_px: None,
                attention_u_px: Some(101.25),
                attention_v_px: Some(60.5),
                attention_spread: Some(0.4375),
            },
            PredictionRow {
                file_name: "images/b__jpeg.png".into(),
                source_id: "b".into(),
                split: Split::Test,
                noise: Noise::Jpeg,
                omega_true: Some(-0.5),
                omega_cnn: -0.25,
                omega_tvs: None,
                tvs_status: "partial".into(),
                tvs_reason: "no floor–wall edge pair".into(),
                x_v_true_px: Some(90.0),
                x_v_true_from: "deep_feature".into(),
                x_v_cnn_px: Some(95.0),
                x_v_tvs_px: None,
                omega_tvs_partial: Some(-0.75),
                x_v_tvs_partial_px: Some(88.25),
                attention_u_px: None,
                attention_v_px: None,
                attention_spread: None,
            },
            PredictionRow {
                file_name: "images/u__clean.png".into(),
                source_id: "u".into(),
                split: Split::Unreliable,
                noise: Noise::Clean,
                omega_true: None,
                omega_cnn: 0.25,
                omega_tvs: Some(0.5),
                tvs_status: "ok".into(),
                tvs_reason: String::new(),
                x_v_true_px: None,
                x_v_true_from: String::new(),
                x_v_cnn_px: None,
                x_v_tvs_px: Some(300.0),
                omega_tvs_partial: None,
                x_v_tvs_partial_px: None,
                attention_u_px: None,
                attention_v_px: None,
                attention_spread: None,
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("predictions.csv");
        crate::io::write_csv_atomic(&p, &rows).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with(&(PREDICTION_COLUMNS.join(",") + "\n")), "{text}");
        // Floats print as the shortest string that reads back to the same f64.
        assert!(text.contains(",0.30000000000000004,-0.3333333333333333,,nil,"), "{text}");
        assert!(text.contains(",partial,no floor–wall edge pair,90.0,deep_feature,95.0,,-0.75,88.25,,,\n"), "{text}");
        assert!(text.contains(",100.0,,,,101.25,60.5,0.4375\n"), "{text}");
        assert_eq!(read_predictions(&p).unwrap(), rows);

        // Files of the earlier 15 and 13 columns read with the newer ones empty; any other
        // column set is refused, naming the file's line 1.
        let first = |n: usize| -> String {
            text.lines()
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    f[..n].join(",") + "\n"
                })
                .collect()
        };
        std::fs::write(&p, first(15)).unwrap();
        let back = read_predictions(&p).unwrap();
        assert_eq!((back[0].attention_u_px, back[0].attention_spread), (None, None));
        assert_eq!(back[1], rows[1]);
        let old = first(13);
        std::fs::write(&p, &old).unwrap();
        let back = read_predictions(&p).unwrap();
        assert_eq!(back[1].omega_tvs_partial, None);
        assert_eq!(back[1].tvs_status, "partial");
        assert_eq!(back[2], rows[2]);
        std::fs::write(&p, old.replacen("x_v_tvs_px", "x_v_tvs", 1)).unwrap();
        let err = read_predictions(&p).unwrap_err().to_string();
        assert!(err.contains("predictions.csv") && err.contains("unexpected columns"), "{err}");
    }
}
