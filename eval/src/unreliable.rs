//! Scoring on unreliable images (VP outside the frame, no ω label) against human LEFT/RIGHT
//! judgments, the way the paper does (§IV-C): accuracy (eq. 11) and false-positive score
//! (eq. 12) per judge per pass, then averaged; plus what the paper leaves out — how consistent
//! each judge is across passes and how much judges agree (Fleiss' κ).

pub use corridor_core::judges::Judged;
use corridor_core::judges::{judge_consistency, latest};
use corridor_core::metrics::{false_positive_score, mean, sign_accuracy};
use corridor_schema::metrics::{Consistency, PassScore};
use std::collections::{BTreeMap, HashMap};

/// The judged scores of one predictor.
#[derive(Debug, Clone, PartialEq)]
pub struct JudgedScores {
    pub per_pass: Vec<PassScore>,
    pub accuracy_mean: Option<f64>,
    pub fp_score_mean: Option<f64>,
}

/// Accuracy and FP score of `predictions` (image key → ω, clockwise-positive) per judge per pass,
/// and their means over the (judge, pass) pairs where each is defined. Unsure answers and images
/// without a prediction (e.g. TVS returned NIL) are left out of that pass.
pub fn score_predictions(judged: &[Judged], predictions: &HashMap<String, f64>) -> JudgedScores {
    let mut groups: BTreeMap<(String, u8), (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for ((annotator, pass, image), choice) in latest(judged) {
        let entry = groups.entry((annotator, pass)).or_default();
        if let (Some(sign), Some(&w)) = (choice.omega_sign(), predictions.get(&image)) {
            entry.0.push(w);
            entry.1.push(sign);
        }
    }
    let per_pass: Vec<PassScore> = groups
        .into_iter()
        .map(|((annotator, pass), (pred, human))| PassScore {
            annotator,
            pass,
            n: pred.len(),
            accuracy: sign_accuracy(&pred, &human),
            fp_score: false_positive_score(&pred, &human),
        })
        .collect();
    let acc: Vec<f64> = per_pass.iter().filter_map(|p| p.accuracy).collect();
    let fp: Vec<f64> = per_pass.iter().filter_map(|p| p.fp_score).collect();
    JudgedScores { accuracy_mean: mean(&acc), fp_score_mean: mean(&fp), per_pass }
}

/// Per judge: of the images they saw in two or more passes, the share answered identically in
/// every pass ([`corridor_core::judges::judge_consistency`], as the annotator's end screen).
pub fn consistency(judged: &[Judged]) -> Vec<Consistency> {
    judge_consistency(judged)
        .into_iter()
        .map(|c| Consistency { consistency: c.consistency(), annotator: c.annotator, n_images: c.n_images })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::Choice;

    fn j(image: &str, annotator: &str, pass: u8, choice: Choice) -> Judged {
        Judged { image: image.into(), annotator: annotator.into(), pass, choice }
    }

    /// Two judges, two passes over three images a, b, c; the model says a → +0.5, b → −0.4,
    /// c → +0.2.
    ///   ann pass 1: a R, b R, c L  → right: a        → acc 1/3, FP (0.4 + 0.2)/2 = 0.3
    ///   ann pass 2: a R, b L, c L  → right: a, b     → acc 2/3, FP 0.2
    ///   bob pass 1: a R, b L, c ?  → unsure left out → acc 2/2 = 1, FP undefined
    ///   bob pass 2: a L, b L, c R  → right: b, c     → acc 2/3, FP 0.5
    /// Mean accuracy (1/3 + 2/3 + 1 + 2/3)/4 = 2/3; mean FP over defined ones (0.3+0.2+0.5)/3.
    fn table() -> Vec<Judged> {
        use Choice::*;
        vec![
            j("a", "ann", 1, Right),
            j("b", "ann", 1, Right),
            j("c", "ann", 1, Left),
            j("a", "ann", 2, Right),
            j("b", "ann", 2, Left),
            j("c", "ann", 2, Left),
            j("a", "bob", 1, Right),
            j("b", "bob", 1, Left),
            j("c", "bob", 1, Unsure),
            j("a", "bob", 2, Left),
            j("b", "bob", 2, Left),
            j("c", "bob", 2, Right),
        ]
    }

    fn preds() -> HashMap<String, f64> {
        HashMap::from([("a".to_string(), 0.5), ("b".to_string(), -0.4), ("c".to_string(), 0.2)])
    }

    #[test]
    fn per_pass_scores_and_their_means_on_a_hand_made_table() {
        let s = score_predictions(&table(), &preds());
        type Row<'a> = (&'a str, u8, usize, Option<f64>, Option<f64>);
        let got: Vec<Row<'_>> =
            s.per_pass.iter().map(|p| (p.annotator.as_str(), p.pass, p.n, p.accuracy, p.fp_score)).collect();
        let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() < 1e-12,
            (None, None) => true,
            _ => false,
        };
        let want = [
            ("ann", 1, 3, Some(1.0 / 3.0), Some(0.3)),
            ("ann", 2, 3, Some(2.0 / 3.0), Some(0.2)),
            ("bob", 1, 2, Some(1.0), None),
            ("bob", 2, 3, Some(2.0 / 3.0), Some(0.5)),
        ];
        assert_eq!(got.len(), 4);
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.0, g.1, g.2), (w.0, w.1, w.2));
            assert!(close(g.3, w.3) && close(g.4, w.4), "{g:?} vs {w:?}");
        }
        assert!(close(s.accuracy_mean, Some(2.0 / 3.0)));
        assert!(close(s.fp_score_mean, Some(1.0 / 3.0)));
    }

    #[test]
    fn a_predictor_missing_an_image_is_scored_on_the_rest() {
        // TVS answered only `a`: every pass is scored on `a` alone.
        let tvs = HashMap::from([("a".to_string(), 0.5)]);
        let s = score_predictions(&table(), &tvs);
        let acc: Vec<Option<f64>> = s.per_pass.iter().map(|p| p.accuracy).collect();
        assert_eq!(acc, vec![Some(1.0), Some(1.0), Some(1.0), Some(0.0)]);
        assert_eq!(s.per_pass.iter().map(|p| p.n).collect::<Vec<_>>(), vec![1, 1, 1, 1]);
        assert_eq!(s.fp_score_mean, Some(0.5));
    }

    #[test]
    fn a_repeated_answer_in_one_pass_counts_once_with_the_later_choice() {
        let mut t = vec![j("a", "ann", 1, Choice::Left)];
        t.push(j("a", "ann", 1, Choice::Right));
        let s = score_predictions(&t, &preds());
        assert_eq!(s.per_pass.len(), 1);
        assert_eq!((s.per_pass[0].n, s.per_pass[0].accuracy), (1, Some(1.0)));
    }
}
