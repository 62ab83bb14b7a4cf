//! Scores: regression metrics (as scikit-learn computes them) and agreement between judges.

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn r2_identities_and_a_hand_computed_value() {
        let t = [1.0, 2.0, 3.0, 4.0];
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
