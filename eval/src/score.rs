//! From per-image results (truth, CNN, TVS) to every number of `metrics.json`.

use super::unreliable::{Judged, consistency, score_predictions};
use corridor_core::camera::{Camera, FeaturePoint, ImageSize};
use corridor_core::control::{OmegaCw, deep_feature_x_v};
use corridor_core::judges::inter_judge_kappa;
use corridor_core::metrics::{Bootstrap, Interval, bootstrap_intervals, mae, mean, quantile, r2_score, rmse, roc_auc};
use corridor_schema::metrics::{
    AttentionMetrics, BootstrapSettings, MetricsFile, PaperNumbers, Regression, SpreadCoverage, TestSetMetrics,
    TvsMetrics, UnreliableMetrics, XvErrors,
};
use corridor_schema::{Noise, Split};
use std::collections::{BTreeMap, HashMap};

/// What TVS made of one image.
#[derive(Debug, Clone, PartialEq)]
pub enum TvsOutcome {
    /// ω (clockwise-positive) and the u of its vanishing point, in the image's pixels.
    Answered {
        omega: f64,
        vp_u: f64,
    },
    /// The VP without the median line (DESIGN §6 `partial`): ω from x_v alone, θ_v = 0.
    Partial {
        omega: f64,
        vp_u: f64,
        reason: String,
    },
    Nil {
        reason: String,
    },
}

impl TvsOutcome {
    /// ω of a full answer; a partial one counts as NIL here (TVS as the paper has it).
    pub fn omega(&self) -> Option<f64> {
        match self {
            TvsOutcome::Answered { omega, .. } => Some(*omega),
            TvsOutcome::Partial { .. } | TvsOutcome::Nil { .. } => None,
        }
    }

    /// ω of a full or a partial answer.
    pub fn omega_with_partial(&self) -> Option<f64> {
        match self {
            TvsOutcome::Answered { omega, .. } | TvsOutcome::Partial { omega, .. } => Some(*omega),
            TvsOutcome::Nil { .. } => None,
        }
    }

    /// The VP's u of a full answer, or (`with_partial`) of a partial one too.
    pub fn vp_u(&self, with_partial: bool) -> Option<f64> {
        match self {
            TvsOutcome::Answered { vp_u, .. } => Some(*vp_u),
            TvsOutcome::Partial { vp_u, .. } if with_partial => Some(*vp_u),
            _ => None,
        }
    }
}

/// Where a heatmap run looked in one image: its heat's centroid in the image's pixels (the point
/// its ω was read from, eq. 9) and the heat's spread about it ([`corridor_trainer::attention`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CnnAttention {
    pub u_px: f64,
    pub v_px: f64,
    pub spread: f64,
}

impl CnnAttention {
    /// `a` in the pixels of a `width × height` image: what eval scores and `predict --json`
    /// reports.
    pub fn of(a: &corridor_trainer::attention::Attention, width: u32, height: u32) -> CnnAttention {
        let [u_px, v_px] = a.peak_px(width, height);
        CnnAttention { u_px, v_px, spread: a.spread() }
    }
}

/// One evaluated image of the test or unreliable split.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageResult {
    /// As in metadata.csv (relative to the dataset folder); the image's key everywhere.
    pub file_name: String,
    pub noise: Noise,
    pub split: Split,
    pub size: ImageSize,
    /// The label; `None` on unreliable images.
    pub truth: Option<f64>,
    pub cnn: f64,
    pub tvs: TvsOutcome,
    /// The ground-truth vanishing point's u in pixels, when the dataset carries it.
    pub gt_vp_u: Option<f64>,
    /// A heatmap run's attention; `None` for other runs.
    pub attention: Option<CnnAttention>,
}

/// What the scores are about and how to compute them.
#[derive(Debug, Clone)]
pub struct ScoreContext {
    pub run: String,
    pub dataset: String,
    pub bootstrap: Bootstrap,
    /// λ of the deep-feature law ω = λ(x_v + x_v³) in paper units (the profile's gain); `None`
    /// when the labels are in other units (the `normalized` profile), where the deep feature
    /// cannot be put into pixels without each image's intrinsics.
    pub lambda: Option<f64>,
}

/// R², MAE, RMSE and their bootstrap intervals; `key` names the resample stream.
pub fn regression(truth: &[f64], pred: &[f64], b: &Bootstrap, key: &str) -> Regression {
    let r2 = |t: &[f64], p: &[f64]| r2_score(t, p);
    let ma = |t: &[f64], p: &[f64]| (!t.is_empty()).then(|| mae(t, p));
    let rm = |t: &[f64], p: &[f64]| (!t.is_empty()).then(|| rmse(t, p));
    let ci = bootstrap_intervals(truth, pred, &[&r2, &ma, &rm], b, key);
    let arr = |i: Option<Interval>| i.map(|i| [i.lo, i.hi]);
    Regression {
        n: truth.len(),
        r2: r2_score(truth, pred),
        r2_ci: arr(ci[0]),
        mae: mae(truth, pred),
        mae_ci: arr(ci[1]),
        rmse: rmse(truth, pred),
        rmse_ci: arr(ci[2]),
    }
}

/// The u (pixels) of the vanishing point that the deep-feature law (eq. 9) puts behind ω, for an
/// image of `size`: x_v by Cardano in paper units, then back to the image's pixels.
pub fn deep_feature_vp_u(omega: f64, lambda: f64, size: ImageSize) -> f64 {
    let x = deep_feature_x_v(OmegaCw(omega), lambda);
    Camera::PaperUnits.to_pixel(FeaturePoint { x, y: 0.0 }, size).u
}

fn test_set(noise: Noise, rs: &[&ImageResult], ctx: &ScoreContext) -> TestSetMetrics {
    let b = &ctx.bootstrap;
    let truth: Vec<f64> = rs.iter().map(|r| r.truth.unwrap_or(0.0)).collect();
    let cnn: Vec<f64> = rs.iter().map(|r| r.cnn).collect();
    let answered: Vec<(&ImageResult, f64)> = rs.iter().filter_map(|r| Some((*r, r.tvs.omega()?))).collect();
    let mut nil_reasons = BTreeMap::new();
    for r in rs {
        if let TvsOutcome::Nil { reason } = &r.tvs {
            *nil_reasons.entry(reason.clone()).or_insert(0) += 1;
        }
    }
    let (at, ap): (Vec<f64>, Vec<f64>) = answered.iter().map(|(r, w)| (r.truth.unwrap_or(0.0), *w)).unzip();
    let ac: Vec<f64> = answered.iter().map(|(r, _)| r.cnn).collect();
    let straight: Vec<f64> = rs.iter().map(|r| r.tvs.omega().unwrap_or(0.0)).collect();
    // Scored the second way: partial answers (ω from x_v alone) count as answers.
    let with_partial: Vec<(&ImageResult, f64)> =
        rs.iter().filter_map(|r| Some((*r, r.tvs.omega_with_partial()?))).collect();
    let (pt, pp): (Vec<f64>, Vec<f64>) = with_partial.iter().map(|(r, w)| (r.truth.unwrap_or(0.0), *w)).unzip();
    let pc: Vec<f64> = with_partial.iter().map(|(r, _)| r.cnn).collect();
    let straight_p: Vec<f64> = rs.iter().map(|r| r.tvs.omega_with_partial().unwrap_or(0.0)).collect();
    let mut partial_reasons = BTreeMap::new();
    for r in rs {
        if let TvsOutcome::Partial { reason, .. } = &r.tvs {
            *partial_reasons.entry(reason.clone()).or_insert(0) += 1;
        }
    }
    let n_partial = partial_reasons.values().sum::<usize>();
    let tvs = TvsMetrics {
        n_ok: answered.len(),
        n_partial,
        n_nil: rs.len() - answered.len() - n_partial,
        partial_reasons,
        answered_with_partial: (!with_partial.is_empty())
            .then(|| regression(&pt, &pp, b, &format!("{noise}/tvs-with-partial"))),
        cnn_on_answered_with_partial: (!with_partial.is_empty())
            .then(|| regression(&pt, &pc, b, &format!("{noise}/cnn-on-tvs-with-partial"))),
        r2_nil_as_straight_with_partial: r2_score(&truth, &straight_p),
        nil_rate: if rs.is_empty() { 0.0 } else { (rs.len() - answered.len()) as f64 / rs.len() as f64 },
        nil_reasons,
        answered: (!answered.is_empty()).then(|| regression(&at, &ap, b, &format!("{noise}/tvs"))),
        cnn_on_answered: (!answered.is_empty()).then(|| regression(&at, &ac, b, &format!("{noise}/cnn-on-tvs"))),
        r2_nil_as_straight: r2_score(&truth, &straight),
    };

    // Vanishing-point u: the labelled VP where the dataset has it, else the deep feature of the
    // label — the same for every image of a dataset, so the source is one word.
    let from_labels = rs.iter().all(|r| r.gt_vp_u.is_some()) && !rs.is_empty();
    let gt = |r: &ImageResult| {
        if from_labels { r.gt_vp_u } else { Some(deep_feature_vp_u(r.truth?, ctx.lambda?, r.size)) }
    };
    let cnn_u = |r: &ImageResult| Some(deep_feature_vp_u(r.cnn, ctx.lambda?, r.size));
    let cnn_err: Vec<f64> = rs.iter().filter_map(|r| Some((cnn_u(r)? - gt(r)?).abs())).collect();
    let mut tvs_err = Vec::new();
    let mut cnn_err_same = Vec::new();
    let tvs_err_p: Vec<f64> = rs.iter().filter_map(|r| Some((r.tvs.vp_u(true)? - gt(r)?).abs())).collect();
    let attention_err: Vec<f64> = rs.iter().filter_map(|r| Some((r.attention?.u_px - gt(r)?).abs())).collect();
    for r in rs {
        if let (TvsOutcome::Answered { vp_u, .. }, Some(g)) = (&r.tvs, gt(r)) {
            tvs_err.push((vp_u - g).abs());
            if let Some(u) = cnn_u(r) {
                cnn_err_same.push((u - g).abs());
            }
        }
    }
    let x_v = XvErrors {
        ground_truth: match (from_labels, ctx.lambda) {
            (true, _) => "labels",
            (false, Some(_)) => "deep_feature",
            (false, None) => "unavailable",
        }
        .into(),
        n: cnn_err.len(),
        cnn_mae_px: mean(&cnn_err),
        tvs_mae_px: mean(&tvs_err),
        tvs_mae_px_with_partial: mean(&tvs_err_p),
        cnn_mae_px_on_tvs_answered: mean(&cnn_err_same),
        tvs_median_px: quantile(&tvs_err, 0.5),
        cnn_median_px: quantile(&cnn_err, 0.5),
        attention_mae_px: mean(&attention_err),
        attention_median_px: quantile(&attention_err, 0.5),
    };
    TestSetMetrics { noise, n_images: rs.len(), cnn: regression(&truth, &cnn, b, &format!("{noise}/cnn")), tvs, x_v }
}

/// Judgments as read and matched by the caller.
#[derive(Debug, Clone, Default)]
pub struct Judgments {
    pub judged: Vec<Judged>,
    /// Rows read, and how many named no image of the unreliable split.
    pub n_rows: usize,
    pub n_unmatched: usize,
}

/// A heatmap run's spread on the clean test images (VP in view) against the clean unreliable
/// ones; `None` for a run without attention.
fn attention(results: &[ImageResult]) -> Option<AttentionMetrics> {
    let spreads = |split: Split| -> Vec<f64> {
        results
            .iter()
            .filter(|r| r.split == split && r.noise == Noise::Clean)
            .filter(|r| split == Split::Unreliable || r.truth.is_some())
            .filter_map(|r| Some(r.attention?.spread))
            .collect()
    };
    let (reliable, unreliable) = (spreads(Split::Test), spreads(Split::Unreliable));
    results.iter().any(|r| r.attention.is_some()).then(|| AttentionMetrics {
        n_reliable: reliable.len(),
        n_unreliable: unreliable.len(),
        spread_median_reliable: quantile(&reliable, 0.5),
        spread_median_unreliable: quantile(&unreliable, 0.5),
        spread_auc: roc_auc(&unreliable, &reliable),
        coverage: coverage(results),
    })
}

/// The shares of the clean test images [`coverage`] keeps.
pub const COVERAGE_KEEP: [f64; 4] = [1.0, 0.9, 0.75, 0.5];

/// What answering only where the heat is narrow buys (a risk–coverage table): for each share
/// of [`COVERAGE_KEEP`], the ⌈share · n⌉ clean test images of narrowest spread (ties by file
/// name), the widest spread kept (the threshold a user would set on `predict --json`'s
/// `attention_spread`) and the CNN's R² and MAE on them.
fn coverage(results: &[ImageResult]) -> Vec<SpreadCoverage> {
    let mut clean: Vec<(&ImageResult, f64, f64)> = results
        .iter()
        .filter(|r| r.split == Split::Test && r.noise == Noise::Clean)
        .filter_map(|r| Some((r, r.truth?, r.attention?.spread)))
        .collect();
    if clean.is_empty() {
        return Vec::new();
    }
    clean.sort_by(|a, b| a.2.total_cmp(&b.2).then_with(|| a.0.file_name.cmp(&b.0.file_name)));
    COVERAGE_KEEP
        .iter()
        .map(|&keep| {
            let n = ((keep * clean.len() as f64).ceil() as usize).clamp(1, clean.len());
            let (truth, cnn): (Vec<f64>, Vec<f64>) = clean[..n].iter().map(|(r, t, _)| (*t, r.cnn)).unzip();
            SpreadCoverage {
                keep,
                n,
                max_spread: clean[n - 1].2,
                cnn_r2: r2_score(&truth, &cnn),
                cnn_mae: mae(&truth, &cnn),
            }
        })
        .collect()
}

/// Every number of metrics.json from the per-image results.
pub fn score(results: &[ImageResult], judgments: &Judgments, ctx: &ScoreContext) -> MetricsFile {
    let test_sets: Vec<TestSetMetrics> = Noise::ALL
        .iter()
        .filter_map(|&noise| {
            let rs: Vec<&ImageResult> =
                results.iter().filter(|r| r.split == Split::Test && r.noise == noise && r.truth.is_some()).collect();
            (!rs.is_empty()).then(|| test_set(noise, &rs, ctx))
        })
        .collect();

    let unreliable: Vec<&ImageResult> = results.iter().filter(|r| r.split == Split::Unreliable).collect();
    let unreliable = (!unreliable.is_empty() && !judgments.judged.is_empty()).then(|| {
        let cnn: HashMap<String, f64> = unreliable.iter().map(|r| (r.file_name.clone(), r.cnn)).collect();
        let tvs: HashMap<String, f64> =
            unreliable.iter().filter_map(|r| Some((r.file_name.clone(), r.tvs.omega()?))).collect();
        let c = score_predictions(&judgments.judged, &cnn);
        let t = score_predictions(&judgments.judged, &tvs);
        let max_abs = results
            .iter()
            .filter(|r| r.split == Split::Test)
            .filter_map(|r| r.truth.map(f64::abs))
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
        let cons = consistency(&judgments.judged);
        let cons_vals: Vec<f64> = cons.iter().filter_map(|c| c.consistency).collect();
        UnreliableMetrics {
            n_images: unreliable.len(),
            n_judgments: judgments.n_rows,
            n_unmatched: judgments.n_unmatched,
            per_pass: c.per_pass,
            accuracy_mean: c.accuracy_mean,
            fp_score_mean: c.fp_score_mean,
            max_test_abs_omega: max_abs,
            fp_score_pct_of_max: match (c.fp_score_mean, max_abs) {
                (Some(fp), Some(m)) if m > 0.0 => Some(100.0 * fp / m),
                _ => None,
            },
            consistency_mean: mean(&cons_vals),
            consistency: cons,
            fleiss_kappa: inter_judge_kappa(&judgments.judged).kappa,
            tvs_nil_rate: (unreliable.len() - tvs.len()) as f64 / unreliable.len() as f64,
            tvs_partial_rate: unreliable.iter().filter(|r| matches!(r.tvs, TvsOutcome::Partial { .. })).count() as f64
                / unreliable.len() as f64,
            tvs_accuracy_mean: t.accuracy_mean,
            tvs_fp_score_mean: t.fp_score_mean,
        }
    });

    MetricsFile {
        schema_version: corridor_schema::SCHEMA_VERSION,
        tool_version: corridor_core::TOOL_VERSION.into(),
        run: ctx.run.clone(),
        dataset: ctx.dataset.clone(),
        bootstrap: BootstrapSettings {
            resamples: ctx.bootstrap.resamples,
            level: ctx.bootstrap.level,
            seed: ctx.bootstrap.seed,
        },
        test_sets,
        unreliable,
        attention: attention(results),
        paper: PaperNumbers::PAPER,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::Choice;

    fn res(name: &str, noise: Noise, split: Split, truth: Option<f64>, cnn: f64, tvs: TvsOutcome) -> ImageResult {
        ImageResult {
            file_name: name.into(),
            noise,
            split,
            size: ImageSize::new(224, 224),
            truth,
            cnn,
            tvs,
            gt_vp_u: None,
            attention: None,
        }
    }

    fn ctx() -> ScoreContext {
        ScoreContext {
            run: "r".into(),
            dataset: "d".into(),
            bootstrap: Bootstrap { resamples: 200, level: 0.95, seed: 3 },
            lambda: Some(100.0),
        }
    }

    /// The deep feature's VP of ω = λ(x + x³) at x = 10/5675 (10 px right of centre on a
    /// 224-wide image) is u = 122; on a 448-wide image the same x is u = 244.
    #[test]
    fn deep_feature_vp_in_pixels() {
        let x = 10.0 / 5675.0;
        let w = 100.0 * (x + x * x * x);
        assert!((deep_feature_vp_u(w, 100.0, ImageSize::new(224, 224)) - 122.0).abs() < 1e-9);
        assert!((deep_feature_vp_u(w, 100.0, ImageSize::new(448, 100)) - 244.0).abs() < 1e-9);
        assert!((deep_feature_vp_u(0.0, 100.0, ImageSize::new(224, 224)) - 112.0).abs() < 1e-12);
    }

    /// Clean set of four: the CNN is perfect, TVS answers three of four exactly and NILs one.
    /// Motion set: the CNN predicts the mean (R² 0). Unreliable: two images judged by one judge.
    #[test]
    fn score_puts_each_result_in_its_place() {
        let ans = |w: f64| TvsOutcome::Answered { omega: w, vp_u: 112.0 + w / 100.0 * 5675.0 };
        let nil = || TvsOutcome::Nil { reason: "too few segments".into() };
        let t = [-1.0, -0.5, 0.5, 1.0];
        let mut rs: Vec<ImageResult> = t
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                res(&format!("c{i}"), Noise::Clean, Split::Test, Some(w), w, if i == 0 { nil() } else { ans(w) })
            })
            .collect();
        rs.extend(
            t.iter().enumerate().map(|(i, &w)| res(&format!("m{i}"), Noise::Motion, Split::Test, Some(w), 0.0, nil())),
        );
        rs.push(res("train", Noise::Clean, Split::Train, Some(3.0), 0.0, nil()));
        rs.push(res("u0", Noise::Clean, Split::Unreliable, None, 0.4, ans(-0.2)));
        rs.push(res("u1", Noise::Clean, Split::Unreliable, None, -0.3, nil()));
        let judged = vec![
            Judged { image: "u0".into(), annotator: "a".into(), pass: 1, choice: Choice::Right },
            Judged { image: "u1".into(), annotator: "a".into(), pass: 1, choice: Choice::Right },
        ];
        let m = score(&rs, &Judgments { judged, n_rows: 3, n_unmatched: 1 }, &ctx());
        assert_eq!(
            m.test_sets.iter().map(|s| (s.noise, s.n_images)).collect::<Vec<_>>(),
            [(Noise::Clean, 4), (Noise::Motion, 4)]
        );
        let clean = &m.test_sets[0];
        assert_eq!(clean.cnn.r2, Some(1.0));
        assert_eq!((clean.cnn.mae, clean.cnn.r2_ci), (0.0, Some([1.0, 1.0])));
        assert_eq!(clean.tvs.nil_rate, 0.25);
        assert_eq!(clean.tvs.nil_reasons.get("too few segments"), Some(&1));
        assert_eq!(clean.tvs.answered.unwrap().n, 3);
        assert_eq!(clean.tvs.answered.unwrap().r2, Some(1.0));
        // NIL as straight: SS_res = 1 (the NIL'd −1 → 0), SS_tot = 2.5 → R² = 0.6.
        assert!((clean.tvs.r2_nil_as_straight.unwrap() - 0.6).abs() < 1e-12);
        // The x_v of a perfect CNN is exact; TVS's VP was put at the deep-feature u ± a linear
        // approximation error: |x − (x + x³)| ⋅ 5675 px is tiny but not zero.
        assert_eq!(clean.x_v.ground_truth, "deep_feature");
        assert!(clean.x_v.cnn_mae_px.unwrap() < 1e-9);
        assert!(clean.x_v.tvs_mae_px.unwrap() < 0.01);
        let motion = &m.test_sets[1];
        assert_eq!(motion.cnn.r2, Some(0.0));
        assert_eq!(motion.tvs.nil_rate, 1.0);
        assert_eq!(motion.tvs.answered, None);
        let u = m.unreliable.unwrap();
        // CNN: u0 right (+0.4) ✓, u1 right (−0.3) ✗ → accuracy 1/2, FP 0.3.
        assert_eq!((u.n_images, u.n_judgments, u.n_unmatched), (2, 3, 1));
        assert_eq!(u.accuracy_mean, Some(0.5));
        assert!((u.fp_score_mean.unwrap() - 0.3).abs() < 1e-12);
        // Largest test |ω| is 1 (the train row's 3 does not count) → FP is 30 % of it.
        assert_eq!(u.max_test_abs_omega, Some(1.0));
        assert!((u.fp_score_pct_of_max.unwrap() - 30.0).abs() < 1e-9);
        // TVS answered u0 only, with the wrong sign.
        assert_eq!((u.tvs_nil_rate, u.tvs_accuracy_mean, u.tvs_fp_score_mean), (0.5, Some(0.0), Some(0.2)));
        assert_eq!(u.fleiss_kappa, None);
        // Without partial answers the second way agrees with the first.
        assert_eq!((clean.tvs.n_ok, clean.tvs.n_partial, clean.tvs.n_nil), (3, 0, 1));
        assert_eq!(clean.tvs.answered_with_partial, clean.tvs.answered);
    }

    /// A partial answer is a NIL for the paper-style figures and an answer for the second way.
    /// Clean set ω = −1, −0.5, 0.5, 1: image 0 NIL, image 1 partial with ω = −0.4, the rest
    /// exact.
    #[test]
    fn partial_answers_are_scored_both_ways() {
        let ans = |w: f64| TvsOutcome::Answered { omega: w, vp_u: 112.0 + w / 100.0 * 5675.0 };
        let t = [-1.0, -0.5, 0.5, 1.0];
        let rs: Vec<ImageResult> = t
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                let tv = match i {
                    0 => TvsOutcome::Nil { reason: "no consistent VP".into() },
                    1 => TvsOutcome::Partial { omega: -0.4, vp_u: 0.0, reason: "no floor–wall edge pair".into() },
                    _ => ans(w),
                };
                res(&format!("c{i}"), Noise::Clean, Split::Test, Some(w), w, tv)
            })
            .collect();
        let m = score(&rs, &Judgments { judged: vec![], n_rows: 0, n_unmatched: 0 }, &ctx());
        let tv = &m.test_sets[0].tvs;
        assert_eq!((tv.n_ok, tv.n_partial, tv.n_nil), (2, 1, 1));
        assert_eq!(tv.nil_rate, 0.5);
        assert_eq!(tv.partial_reasons.get("no floor–wall edge pair"), Some(&1));
        assert_eq!(tv.answered.unwrap().n, 2);
        let wp = tv.answered_with_partial.unwrap();
        assert_eq!(wp.n, 3);
        // Truth (−0.5, 0.5, 1), TVS (−0.4, 0.5, 1): MAE 0.1/3; SS_res 0.01, mean 1/3,
        // SS_tot = 0.694… + 0.0277… + 0.444… = 7/6 → R² = 1 − 0.01·6/7.
        assert!((wp.mae - 0.1 / 3.0).abs() < 1e-12);
        assert!((wp.r2.unwrap() - (1.0 - 0.06 / 7.0)).abs() < 1e-12);
        // NIL as straight with partial: residuals 1 (NIL) and 0.1: SS_res 1.01 over SS_tot 2.5.
        assert!((tv.r2_nil_as_straight_with_partial.unwrap() - (1.0 - 1.01 / 2.5)).abs() < 1e-12);
        // Partial VPs count in the x_v error of the second way only (vp_u 0 is far off).
        assert!(m.test_sets[0].x_v.tvs_mae_px.unwrap() < 0.01);
        assert!(m.test_sets[0].x_v.tvs_mae_px_with_partial.unwrap() > 10.0);
    }

    /// A heatmap run's figures by hand. Clean test images with the annotated VP at u = 100 and
    /// the heat's centroid at 100, 104, 110, 130 (errors 0, 4, 10, 30: mean 11, median 7) and
    /// spreads 0.2, 0.3, 0.4, 0.6; a motion copy (errors not mixed into the clean set's, spread
    /// not counted as reliable); unreliable spreads 0.5, 0.7 (the clean ones) and 0.1 on a motion
    /// copy, left out. Pairs where an unreliable spread is higher: 0.5 beats 3 of 4, 0.7 all 4 →
    /// AUC 7/8. A run without attention has no such block and no such errors.
    #[test]
    fn attention_is_scored_against_the_vp_and_the_unreliable_split() {
        let looked = |u_px: f64, spread: f64| Some(CnnAttention { u_px, v_px: 50.0, spread });
        let mut rs = Vec::new();
        for (i, (u, sp)) in [(100.0, 0.2), (104.0, 0.3), (110.0, 0.4), (130.0, 0.6)].into_iter().enumerate() {
            for noise in [Noise::Clean, Noise::Motion] {
                let mut r = res(
                    &format!("c{i}{noise}"),
                    noise,
                    Split::Test,
                    Some(0.1 * i as f64),
                    0.0,
                    TvsOutcome::Nil { reason: "x".into() },
                );
                r.gt_vp_u = Some(100.0);
                r.attention = if noise == Noise::Clean { looked(u, sp) } else { looked(100.0, 0.99) };
                rs.push(r);
            }
        }
        for (name, noise, sp) in [("u0", Noise::Clean, 0.5), ("u1", Noise::Clean, 0.7), ("u2", Noise::Motion, 0.1)] {
            let mut r = res(name, noise, Split::Unreliable, None, 0.0, TvsOutcome::Nil { reason: "x".into() });
            r.attention = looked(0.0, sp);
            rs.push(r);
        }
        let none = Judgments { judged: vec![], n_rows: 0, n_unmatched: 0 };
        let m = score(&rs, &none, &ctx());
        let x = &m.test_sets[0].x_v;
        assert_eq!(x.ground_truth, "labels");
        assert_eq!((x.attention_mae_px, x.attention_median_px), (Some(11.0), Some(7.0)));
        assert_eq!(m.test_sets[1].x_v.attention_mae_px, Some(0.0));
        let a = m.attention.unwrap();
        assert_eq!((a.n_reliable, a.n_unreliable), (4, 2));
        assert_eq!((a.spread_median_reliable, a.spread_median_unreliable), (Some(0.35), Some(0.6)));
        assert_eq!(a.spread_auc, Some(7.0 / 8.0));
        // Coverage: ω truths 0, 0.1, 0.2, 0.3 in spread order, the CNN says 0 everywhere. All
        // four: MAE 0.15, R² 1 − 0.14/0.05 = −1.8; ⌈0.9·4⌉ = 4 again; ⌈0.75·4⌉ = 3 (spread ≤ 0.4):
        // MAE 0.1, R² 1 − 0.05/0.02 = −1.5; half: 2 (≤ 0.3), MAE 0.05, R² 1 − 0.01/0.005 = −1.
        let got: Vec<(usize, f64)> = a.coverage.iter().map(|c| (c.n, c.max_spread)).collect();
        assert_eq!(got, [(4, 0.6), (4, 0.6), (3, 0.4), (2, 0.3)]);
        for (c, (mae, r2)) in a.coverage.iter().zip([(0.15, -1.8), (0.15, -1.8), (0.1, -1.5), (0.05, -1.0)]) {
            assert!((c.cnn_mae - mae).abs() < 1e-12 && (c.cnn_r2.unwrap() - r2).abs() < 1e-9, "{c:?}");
        }
        for r in &mut rs {
            r.attention = None;
        }
        let m = score(&rs, &none, &ctx());
        assert_eq!((m.attention, m.test_sets[0].x_v.attention_mae_px), (None, None));
    }
}
