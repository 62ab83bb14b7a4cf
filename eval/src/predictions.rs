//! `predictions.csv`: the per-image results behind metrics.json ([`PredictionRow`]), so a
//! researcher can recompute R², MAE, RMSE, the TVS comparison and the x_v errors with pandas and
//! scikit-learn (`tests/interop/predictions_check.py` does, against metrics.json).
//!
//! The x_v columns follow [`crate::score`] exactly: per test set (split × noise), the ground truth
//! is the annotated VP when every image of the set has one, else the deep feature of the label
//! (eq. 9, paper units only); the CNN's x_v is the deep feature of its ω; TVS's is its own VP.

use crate::score::{ImageResult, TvsOutcome, deep_feature_vp_u};
use anyhow::{Context, Result};
use corridor_schema::predictions::PredictionRow;
use corridor_schema::{MetadataRow, Noise, Split};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// TVS's status word and NIL reason.
fn tvs_status(t: &TvsOutcome) -> (&'static str, String) {
    match t {
        TvsOutcome::Answered { .. } => ("ok", String::new()),
        TvsOutcome::Partial { reason, .. } => ("partial", reason.clone()),
        TvsOutcome::Nil { reason } => ("nil", reason.clone()),
    }
}

/// One row per result, in the results' order (metadata order). `lambda` as in
/// [`crate::score::ScoreContext`].
pub fn rows(results: &[ImageResult], metadata: &[MetadataRow], lambda: Option<f64>) -> Vec<PredictionRow> {
    let source: HashMap<&str, &str> = metadata.iter().map(|r| (r.file_name.as_str(), r.source_id.as_str())).collect();
    // The score's rule for where the ground-truth VP comes from, per (split, noise) set.
    let mut all_labelled: BTreeMap<(Split, Noise), bool> = BTreeMap::new();
    for r in results.iter().filter(|r| r.truth.is_some()) {
        let e = all_labelled.entry((r.split, r.noise)).or_insert(true);
        *e &= r.gt_vp_u.is_some();
    }
    results
        .iter()
        .map(|r| {
            let from_labels = all_labelled.get(&(r.split, r.noise)).copied().unwrap_or(r.gt_vp_u.is_some());
            let (x_true, from) = match (from_labels, r.truth, lambda) {
                (true, _, _) => (r.gt_vp_u, "labels"),
                (false, Some(t), Some(l)) => (Some(deep_feature_vp_u(t, l, r.size)), "deep_feature"),
                (false, _, _) => (None, ""),
            };
            let (status, reason) = tvs_status(&r.tvs);
            // A partial answer's ω (θ_v = 0) is not TVS's answer in the paper's sense: blank here
            // like NIL, as in metrics.json's main figures; its status and reason say what it
            // was, and the two `_partial` columns hold what it gave (the `*_with_partial` figures).
            let x_tvs = r.tvs.vp_u(false);
            let (omega_partial, u_partial) = match &r.tvs {
                TvsOutcome::Partial { omega, vp_u, .. } => (Some(*omega), Some(*vp_u)),
                TvsOutcome::Answered { .. } | TvsOutcome::Nil { .. } => (None, None),
            };
            PredictionRow {
                file_name: r.file_name.clone(),
                source_id: source.get(r.file_name.as_str()).copied().unwrap_or_default().to_string(),
                split: r.split,
                noise: r.noise,
                omega_true: r.truth,
                omega_cnn: r.cnn,
                omega_tvs: r.tvs.omega(),
                tvs_status: status.into(),
                tvs_reason: reason,
                x_v_true_px: x_true,
                x_v_true_from: if x_true.is_some() { from.into() } else { String::new() },
                x_v_cnn_px: lambda.map(|l| deep_feature_vp_u(r.cnn, l, r.size)),
                x_v_tvs_px: x_tvs,
                omega_tvs_partial: omega_partial,
                x_v_tvs_partial_px: u_partial,
                attention_u_px: r.attention.map(|a| a.u_px),
                attention_v_px: r.attention.map(|a| a.v_px),
                attention_spread: r.attention.map(|a| a.spread),
            }
        })
        .collect()
}

/// Write `path` (atomically).
pub fn write(path: &Path, results: &[ImageResult], metadata: &[MetadataRow], lambda: Option<f64>) -> Result<()> {
    corridor_schema::io::write_csv_atomic(path, &rows(results, metadata, lambda))
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_core::camera::ImageSize;

    fn meta(name: &str, source: &str) -> MetadataRow {
        MetadataRow {
            file_name: name.into(),
            omega: Some(0.0),
            source_id: source.into(),
            noise: Noise::Clean,
            noise_params: "{}".into(),
            split: Split::Test,
            fold: None,
        }
    }

    /// The x_v columns by hand: ω = λ(x + x³) with x = 10/5675 puts the VP 10 px right of the
    /// centre of a 224-wide image (u = 122); TVS's VP is copied; a set where one image lacks an
    /// annotated VP falls back to the deep feature for all (as metrics.json does).
    #[test]
    fn rows_carry_sources_status_and_x_v_like_the_score() {
        let x = 10.0 / 5675.0;
        let w = 100.0 * (x + x * x * x);
        let size = ImageSize::new(224, 224);
        let r = |name: &str, noise, truth: Option<f64>, tvs, gt| ImageResult {
            file_name: name.into(),
            noise,
            split: if truth.is_some() { Split::Test } else { Split::Unreliable },
            size,
            truth,
            cnn: w,
            tvs,
            gt_vp_u: gt,
            attention: None,
        };
        let results = vec![
            r("a", Noise::Clean, Some(w), TvsOutcome::Answered { omega: 0.5, vp_u: 130.0 }, Some(121.0)),
            r("b", Noise::Clean, Some(0.0), TvsOutcome::Nil { reason: "too few segments".into() }, Some(112.0)),
            r("c", Noise::Motion, Some(w), TvsOutcome::Nil { reason: "x".into() }, Some(121.0)),
            r("d", Noise::Motion, Some(0.0), TvsOutcome::Nil { reason: "x".into() }, None),
            r("u", Noise::Clean, None, TvsOutcome::Answered { omega: -0.1, vp_u: 3.0 }, None),
            r(
                "p",
                Noise::Clean,
                Some(w),
                TvsOutcome::Partial { omega: 0.25, vp_u: 118.5, reason: "no floor–wall edge pair".into() },
                Some(121.0),
            ),
        ];
        let metadata: Vec<MetadataRow> =
            ["a", "b", "c", "d", "u", "p"].iter().map(|n| meta(n, &format!("src_{n}"))).collect();
        let rows = rows(&results, &metadata, Some(100.0));
        assert_eq!(rows[0].source_id, "src_a");
        assert_eq!(
            (rows[0].tvs_status.as_str(), rows[0].omega_tvs, rows[0].x_v_tvs_px),
            ("ok", Some(0.5), Some(130.0))
        );
        assert_eq!((rows[1].tvs_status.as_str(), rows[1].tvs_reason.as_str()), ("nil", "too few segments"));
        assert_eq!((rows[1].omega_tvs, rows[1].x_v_tvs_px), (None, None));
        // A partial answer: blank in the main columns (as metrics.json's main figures count it),
        // its ω and VP in the `_partial` ones; an ok or nil row leaves those blank.
        let part = &rows[5];
        assert_eq!((part.tvs_status.as_str(), part.tvs_reason.as_str()), ("partial", "no floor–wall edge pair"));
        assert_eq!((part.omega_tvs, part.x_v_tvs_px), (None, None));
        assert_eq!((part.omega_tvs_partial, part.x_v_tvs_partial_px), (Some(0.25), Some(118.5)));
        for row in &rows[..5] {
            assert_eq!((row.omega_tvs_partial, row.x_v_tvs_partial_px), (None, None), "{}", row.file_name);
        }
        // Clean set: every image annotated → the annotated VP.
        assert_eq!((rows[0].x_v_true_px, rows[0].x_v_true_from.as_str()), (Some(121.0), "labels"));
        assert!((rows[0].x_v_cnn_px.unwrap() - 122.0).abs() < 1e-9);
        // Motion set: `d` has no annotated VP → the deep feature of the label for both.
        assert_eq!(rows[2].x_v_true_from, "deep_feature");
        assert!((rows[2].x_v_true_px.unwrap() - 122.0).abs() < 1e-9);
        assert!((rows[3].x_v_true_px.unwrap() - 112.0).abs() < 1e-12);
        // Unreliable: no label, no ground-truth VP; the CNN's deep feature is still given.
        assert_eq!((rows[4].omega_true, rows[4].x_v_true_px, rows[4].x_v_true_from.as_str()), (None, None, ""));
        assert!(rows[4].x_v_cnn_px.is_some());
        // Without paper units there is no pixel position from ω.
        let rows = super::rows(&results, &metadata, None);
        assert_eq!((rows[3].x_v_true_px, rows[3].x_v_cnn_px), (None, None));
        assert_eq!(rows[0].x_v_true_px, Some(121.0));
    }
}
