//! Scores: regression metrics (as scikit-learn computes them), seeded bootstrap intervals, the
//! paper's sign accuracy and false-positive score (eq. 11–12), and agreement between judges.

/// Coefficient of determination, as `sklearn.metrics.r2_score`: 1 − SS_res / SS_tot.
/// A perfect predictor scores 1, the mean predictor 0; `None` when fewer than two samples or the
/// truth is constant (sklearn then returns 1.0 or 0.0 by convention; we refuse to guess).
pub fn r2_score(truth: &[f64], pred: &[f64]) -> Option<f64> {
    assert_eq!(truth.len(), pred.len(), "r2_score: truth and prediction lengths differ");
    if truth.len() < 2 {
        return None;
    }
    let mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let ss_tot: f64 = truth.iter().map(|t| (t - mean).powi(2)).sum();
    let ss_res: f64 = truth.iter().zip(pred).map(|(t, p)| (t - p).powi(2)).sum();
    (ss_tot > 0.0).then(|| 1.0 - ss_res / ss_tot)
}

/// Mean absolute error.
pub fn mae(truth: &[f64], pred: &[f64]) -> f64 {
    truth.iter().zip(pred).map(|(t, p)| (t - p).abs()).sum::<f64>() / truth.len().max(1) as f64
}

/// Root mean squared error.
pub fn rmse(truth: &[f64], pred: &[f64]) -> f64 {
    (truth.iter().zip(pred).map(|(t, p)| (t - p).powi(2)).sum::<f64>() / truth.len().max(1) as f64).sqrt()
}

/// Fleiss' κ for `counts[item][category]` = number of raters who put the item in that category.
/// Every item must have the same number of raters n ≥ 2. `None` when undefined (no items, n < 2,
/// or chance agreement P̄_e = 1, i.e. everyone always used one category).
pub fn fleiss_kappa(counts: &[Vec<u32>]) -> Option<f64> {
    let n_items = counts.len();
    let n = counts.first()?.iter().sum::<u32>();
    if n < 2 || counts.iter().any(|row| row.iter().sum::<u32>() != n) {
        return None;
    }
    let (nf, items) = (f64::from(n), n_items as f64);
    let k = counts[0].len();
    let p_j: Vec<f64> = (0..k).map(|j| counts.iter().map(|r| f64::from(r[j])).sum::<f64>() / (items * nf)).collect();
    let p_bar = counts
        .iter()
        .map(|r| (r.iter().map(|&c| f64::from(c) * f64::from(c)).sum::<f64>() - nf) / (nf * (nf - 1.0)))
        .sum::<f64>()
        / items;
    let pe: f64 = p_j.iter().map(|p| p * p).sum();
    (pe < 1.0).then(|| (p_bar - pe) / (1.0 - pe))
}

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// Sample standard deviation, n − 1 in the denominator (pandas' `std`, numpy's `std(ddof=1)`):
/// the spread of a score over cross-validation folds. `None` for fewer than two values.
pub fn sample_std(xs: &[f64]) -> Option<f64> {
    let m = mean(xs).filter(|_| xs.len() >= 2)?;
    Some((xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt())
}

/// The q-quantile (0 ≤ q ≤ 1) of a sample by linear interpolation between order statistics
/// (numpy's default `linear` method). `None` for an empty sample.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(s[lo] + (s[hi] - s[lo]) * (pos - lo as f64))
}

/// A two-sided confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

/// How to bootstrap: number of resamples, confidence level and the seed of the resampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    pub resamples: usize,
    /// e.g. 0.95 for a 95 % interval.
    pub level: f64,
    pub seed: u64,
}

impl Default for Bootstrap {
    fn default() -> Self {
        Bootstrap { resamples: 2000, level: 0.95, seed: 0 }
    }
}

/// A 64-bit seed for the random stream of one named item, from the run seed and the item's key
/// (sha256 of both), so each stream depends on what it is for, never on processing order.
pub fn stream_seed(seed: u64, key: &str) -> u64 {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(seed.to_le_bytes());
    h.update(key.as_bytes());
    let d = h.finalize();
    u64::from_le_bytes([d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7]])
}

/// A statistic of paired samples (truth, prediction); `None` where undefined.
pub type Statistic<'a> = &'a dyn Fn(&[f64], &[f64]) -> Option<f64>;

/// Percentile-bootstrap intervals of several statistics of paired samples (truth, prediction).
///
/// Every resample draws n pairs with replacement from a `ChaCha8Rng` seeded by
/// `stream_seed(b.seed, key)`, so the same key and seed give the same intervals, and every
/// statistic sees the same resamples (the intervals of R², MAE and RMSE are coherent). A
/// resample on which a statistic is undefined (e.g. R² of a constant truth) is left out of that
/// statistic's distribution; `None` when fewer than two samples or no resample was defined.
pub fn bootstrap_intervals(
    truth: &[f64],
    pred: &[f64],
    stats: &[Statistic<'_>],
    b: &Bootstrap,
    key: &str,
) -> Vec<Option<Interval>> {
    use rand::{Rng, SeedableRng};
    assert_eq!(truth.len(), pred.len(), "bootstrap: truth and prediction lengths differ");
    let n = truth.len();
    if n < 2 || b.resamples == 0 {
        return vec![None; stats.len()];
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(stream_seed(b.seed, key));
    let mut dist: Vec<Vec<f64>> = vec![Vec::with_capacity(b.resamples); stats.len()];
    let (mut t, mut p) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..b.resamples {
        for i in 0..n {
            let j = rng.random_range(0..n);
            t[i] = truth[j];
            p[i] = pred[j];
        }
        for (d, stat) in dist.iter_mut().zip(stats) {
            if let Some(v) = stat(&t, &p).filter(|v| v.is_finite()) {
                d.push(v);
            }
        }
    }
    let alpha = (1.0 - b.level) / 2.0;
    dist.iter().map(|d| Some(Interval { lo: quantile(d, alpha)?, hi: quantile(d, 1.0 - alpha)? })).collect()
}

/// The sign a prediction ω commits to: +1 right (clockwise), −1 left, 0 for exactly zero.
fn omega_sign(w: f64) -> f64 {
    if w > 0.0 {
        1.0
    } else if w < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Paper eq. 11: the share of images whose predicted ω has the sign of the human direction
/// (`human_sign` = +1 right, −1 left). A prediction of exactly 0 turns neither way and counts as
/// wrong. `None` for no images.
pub fn sign_accuracy(pred: &[f64], human_sign: &[f64]) -> Option<f64> {
    assert_eq!(pred.len(), human_sign.len(), "sign_accuracy: lengths differ");
    let right = pred.iter().zip(human_sign).filter(|(w, h)| omega_sign(**w) == **h).count();
    (!pred.is_empty()).then(|| right as f64 / pred.len() as f64)
}

/// Paper eq. 12: the false-positive score, the mean |ω| over the wrongly-signed predictions —
/// how hard the model turns when it turns the wrong way. `None` when no prediction is wrong.
pub fn false_positive_score(pred: &[f64], human_sign: &[f64]) -> Option<f64> {
    assert_eq!(pred.len(), human_sign.len(), "false_positive_score: lengths differ");
    let wrong: Vec<f64> =
        pred.iter().zip(human_sign).filter(|(w, h)| omega_sign(**w) != **h).map(|(w, _)| w.abs()).collect();
    mean(&wrong)
}

/// The area under the ROC curve of a score meant to be higher on `positives` than on
/// `negatives`, as `sklearn.metrics.roc_auc_score`: the chance that a random positive scores
/// above a random negative, a tie counting half (the Mann–Whitney U over n₊·n₋, from the
/// positives' mid-ranks). 0.5 is a coin, 1 a perfect separation. `None` when either side is empty.
pub fn roc_auc(positives: &[f64], negatives: &[f64]) -> Option<f64> {
    if positives.is_empty() || negatives.is_empty() {
        return None;
    }
    let mut all: Vec<(f64, bool)> =
        positives.iter().map(|&s| (s, true)).chain(negatives.iter().map(|&s| (s, false))).collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Mid-ranks (1-based) of tied runs, summed over the positives.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < all.len() {
        let j = i + all[i..].iter().take_while(|(s, _)| *s == all[i].0).count();
        let mid = (i + 1 + j) as f64 / 2.0;
        rank_sum += mid * all[i..j].iter().filter(|(_, pos)| *pos).count() as f64;
        i = j;
    }
    let (np, nn) = (positives.len() as f64, negatives.len() as f64);
    Some((rank_sum - np * (np + 1.0) / 2.0) / (np * nn))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Positives {0.8, 0.4, 0.6}, negatives {0.1, 0.4, 0.7}: of the nine pairs a positive wins
    /// 0.8 > all three, 0.6 > 0.1 and 0.4, 0.4 > 0.1 and ties 0.4 (½): (3 + 2 + 1.5)/9 = 13/18.
    #[test]
    fn roc_auc_counts_pairs_with_ties_as_half() {
        let auc = roc_auc(&[0.8, 0.4, 0.6], &[0.1, 0.4, 0.7]).unwrap();
        assert!((auc - 13.0 / 18.0).abs() < 1e-12, "{auc}");
        assert_eq!(roc_auc(&[2.0, 3.0], &[0.0, 1.0]), Some(1.0));
        assert_eq!(roc_auc(&[0.0], &[1.0]), Some(0.0));
        assert_eq!(roc_auc(&[1.0, 1.0], &[1.0]), Some(0.5));
        assert_eq!(roc_auc(&[], &[1.0]), None);
    }

    /// [2, 4, 4, 4, 5, 5, 7, 9]: mean 5, squared deviations sum to 32 → √(32/7) with n − 1.
    #[test]
    fn sample_std_uses_n_minus_one() {
        let s = sample_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert!((s - (32.0_f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(sample_std(&[1.0]), None);
        assert_eq!(sample_std(&[3.0, 3.0]), Some(0.0));
    }

    #[test]
    fn quantile_interpolates_like_numpy() {
        let xs = [3.0, 1.0, 4.0, 2.0];
        // sorted 1 2 3 4: q=0.5 at position 1.5 → 2.5; q=0.25 at 0.75 → 1.75 (numpy.quantile)
        assert_eq!(quantile(&xs, 0.5), Some(2.5));
        assert_eq!(quantile(&xs, 0.25), Some(1.75));
        assert_eq!(quantile(&xs, 0.0), Some(1.0));
        assert_eq!(quantile(&xs, 1.0), Some(4.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn bootstrap_is_seeded_and_degenerate_errors_give_a_point_interval() {
        let t: Vec<f64> = (0..40).map(|i| f64::from(i) * 0.1 - 2.0).collect();
        let p: Vec<f64> = t.iter().map(|x| x + 0.3).collect();
        let b = Bootstrap { resamples: 300, level: 0.95, seed: 7 };
        let stats: [Statistic<'_>; 2] = [&|t, p| Some(mae(t, p)), &r2_score];
        let a = bootstrap_intervals(&t, &p, &stats, &b, "clean");
        // Every error is exactly 0.3, so every resample's MAE is 0.3.
        let m = a[0].unwrap();
        assert!((m.lo - 0.3).abs() < 1e-12 && (m.hi - 0.3).abs() < 1e-12, "{m:?}");
        // Same seed and key → the same interval; another key → another resample stream.
        assert_eq!(a, bootstrap_intervals(&t, &p, &stats, &b, "clean"));
        assert_ne!(a[1], bootstrap_intervals(&t, &p, &stats, &b, "motion")[1]);
        let r2 = r2_score(&t, &p).unwrap();
        let ci = a[1].unwrap();
        assert!(ci.lo < r2 && r2 < ci.hi + 1e-9, "{ci:?} vs {r2}");
    }

    /// The bootstrap CI of a mean must match the normal-theory interval mean ± 1.96·s/√n
    /// (a second method) on a large, well-behaved sample.
    #[test]
    fn bootstrap_interval_of_a_mean_matches_normal_theory() {
        let n = 400;
        // A deterministic, uniform-looking sample on [0, 1): multiples of the golden ratio mod 1.
        let x: Vec<f64> = (0..n).map(|i| (f64::from(i) * 0.618_033_988_749_895) % 1.0).collect();
        let zeros = vec![0.0; n as usize];
        let b = Bootstrap { resamples: 4000, level: 0.95, seed: 1 };
        let stat: [Statistic<'_>; 1] = [&|t, _| mean(t)];
        let ci = bootstrap_intervals(&x, &zeros, &stat, &b, "mean")[0].unwrap();
        let m = mean(&x).unwrap();
        let sd = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / f64::from(n - 1)).sqrt();
        let half = 1.96 * sd / f64::from(n).sqrt();
        assert!(((ci.hi - ci.lo) / 2.0 - half).abs() < 0.1 * half, "{ci:?} vs ±{half}");
        assert!((((ci.hi + ci.lo) / 2.0) - m).abs() < 0.1 * half);
    }

    /// A hand-made table: 5 images, human says R R L L R, the model predicts
    /// +0.5, −0.2, −1.0, +0.4, 0.0. Right: images 1 and 3 → 2/5. Wrong: |−0.2|, |0.4|, |0.0| →
    /// FP = 0.6/3 = 0.2.
    #[test]
    fn accuracy_and_false_positive_score_on_a_hand_made_table() {
        let pred = [0.5, -0.2, -1.0, 0.4, 0.0];
        let human = [1.0, 1.0, -1.0, -1.0, 1.0];
        assert!((sign_accuracy(&pred, &human).unwrap() - 0.4).abs() < 1e-12);
        assert!((false_positive_score(&pred, &human).unwrap() - 0.2).abs() < 1e-12);
        // A perfect model: accuracy 1, no false positives to score.
        assert_eq!(sign_accuracy(&[0.1, -3.0], &[1.0, -1.0]), Some(1.0));
        assert_eq!(false_positive_score(&[0.1, -3.0], &[1.0, -1.0]), None);
        assert_eq!(sign_accuracy(&[], &[]), None);
    }

    #[test]
    fn stream_seeds_depend_on_seed_and_key() {
        assert_eq!(stream_seed(1, "a"), stream_seed(1, "a"));
        assert_ne!(stream_seed(1, "a"), stream_seed(2, "a"));
        assert_ne!(stream_seed(1, "a"), stream_seed(1, "b"));
    }

    #[test]
    fn r2_identities_and_a_hand_computed_value() {
        let t = [1.0, 2.0, 3.0, 4.0];
        // By hand (moved from the trainer): truth 1,2,3 (mean 2, SS_tot 2); pred 1,2,4 → SS_res 1.
        assert!((r2_score(&[1.0, 2.0, 3.0], &[1.0, 2.0, 4.0]).unwrap() - 0.5).abs() < 1e-12);
        assert!(r2_score(&[1.0, 2.0, 3.0], &[2.0, 2.0, 2.0]).unwrap().abs() < 1e-12);
        assert_eq!(r2_score(&t, &t), Some(1.0));
        assert_eq!(r2_score(&t, &[2.5; 4]), Some(0.0));
        // SS_tot = 5, SS_res = 0.25 + 0 + 0.25 + 1 = 1.5 → 0.7
        let r = r2_score(&t, &[1.5, 2.0, 2.5, 5.0]).unwrap();
        assert!((r - 0.7).abs() < 1e-12, "{r}");
        assert_eq!(r2_score(&[1.0, 1.0], &[1.0, 2.0]), None);
        assert!((mae(&t, &[1.5, 2.0, 2.5, 5.0]) - 0.5).abs() < 1e-12);
        assert!((rmse(&t, &[1.5, 2.0, 2.5, 5.0]) - (1.5f64 / 4.0).sqrt()).abs() < 1e-12);
    }

    /// The worked example of Fleiss (1971) as given on Wikipedia: 10 items, 14 raters, 5
    /// categories, κ = 0.210.
    #[test]
    fn fleiss_kappa_matches_the_textbook_example() {
        let counts: Vec<Vec<u32>> = vec![
            vec![0, 0, 0, 0, 14],
            vec![0, 2, 6, 4, 2],
            vec![0, 0, 3, 5, 6],
            vec![0, 3, 9, 2, 0],
            vec![2, 2, 8, 1, 1],
            vec![7, 7, 0, 0, 0],
            vec![3, 2, 6, 3, 0],
            vec![2, 5, 3, 2, 2],
            vec![6, 5, 2, 1, 0],
            vec![0, 2, 2, 3, 7],
        ];
        let k = fleiss_kappa(&counts).unwrap();
        assert!((k - 0.210).abs() < 5e-4, "{k}");
        // Perfect agreement over two categories is κ = 1.
        assert_eq!(fleiss_kappa(&[vec![3, 0], vec![0, 3]]), Some(1.0));
        assert_eq!(fleiss_kappa(&[vec![3, 0], vec![3, 0]]), None);
    }
}
