//! Human LEFT/RIGHT judgments of unreliable images (paper §IV-C): each judge's consistency over
//! the three shuffled passes and Fleiss' κ between judges. One implementation, used by both the
//! annotator's end screen and `corridor eval`'s report, so the two always show the same figures
//! for the same judgments.csv — including a judge who stopped mid-pass: an image counts for a
//! judge once it was answered in two or more passes, and the judge's answer to it is the
//! [`majority`] over the passes given.

use crate::metrics::fleiss_kappa;
use corridor_schema::Choice;
use std::collections::{BTreeMap, BTreeSet};

/// One judgment whose image has been resolved to the caller's image key.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    pub image: String,
    pub annotator: String,
    pub pass: u8,
    pub choice: Choice,
}

/// The last choice of each (annotator, pass, image): a judge who answers twice in one pass
/// (a re-run of the session) is counted once, with the later answer.
pub fn latest(judged: &[Judged]) -> BTreeMap<(String, u8, String), Choice> {
    judged.iter().map(|j| ((j.annotator.clone(), j.pass, j.image.clone()), j.choice)).collect()
}

/// judge → image → the choices of its passes, in pass order.
fn by_judge(judged: &[Judged]) -> BTreeMap<String, BTreeMap<String, Vec<Choice>>> {
    let mut by: BTreeMap<String, BTreeMap<String, Vec<Choice>>> = BTreeMap::new();
    for ((annotator, _pass, image), choice) in latest(judged) {
        by.entry(annotator).or_default().entry(image).or_default().push(choice);
    }
    by
}

/// A judge's answer to one image over their passes: the choice given in more than half of them,
/// else unsure.
pub fn majority(choices: &[Choice]) -> Choice {
    [Choice::Left, Choice::Right]
        .into_iter()
        .find(|&c| choices.iter().filter(|&&x| x == c).count() * 2 > choices.len())
        .unwrap_or(Choice::Unsure)
}

/// How consistent one judge is across passes.
#[derive(Debug, Clone, PartialEq)]
pub struct JudgeConsistency {
    pub annotator: String,
    /// Images this judge answered in two or more passes.
    pub n_images: usize,
    /// Of those, the images with one answer in every pass (unsure counts as an answer).
    pub identical: usize,
    /// Mean share of agreeing pass pairs over those images; `None` when there are none.
    pub pairwise: Option<f64>,
}

impl JudgeConsistency {
    /// identical / n_images; `None` when the judge repeated no image.
    pub fn consistency(&self) -> Option<f64> {
        (self.n_images > 0).then(|| self.identical as f64 / self.n_images as f64)
    }
}

/// Per judge (sorted by name): consistency over the images seen in two or more passes.
pub fn judge_consistency(judged: &[Judged]) -> Vec<JudgeConsistency> {
    by_judge(judged)
        .into_iter()
        .map(|(annotator, images)| {
            let repeated: Vec<&Vec<Choice>> = images.values().filter(|c| c.len() >= 2).collect();
            let identical = repeated.iter().filter(|c| c.iter().all(|x| *x == c[0])).count();
            let pair_share = |c: &Vec<Choice>| {
                let (mut agree, mut pairs) = (0usize, 0usize);
                for i in 0..c.len() {
                    for j in i + 1..c.len() {
                        pairs += 1;
                        agree += usize::from(c[i] == c[j]);
                    }
                }
                agree as f64 / pairs as f64
            };
            let pairwise = (!repeated.is_empty())
                .then(|| repeated.iter().map(|c| pair_share(c)).sum::<f64>() / repeated.len() as f64);
            JudgeConsistency { annotator, n_images: repeated.len(), identical, pairwise }
        })
        .collect()
}

/// Fleiss' κ between judges and the number of images it is computed over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterJudge {
    /// `None` with fewer than two judges, no shared image, or when undefined.
    pub kappa: Option<f64>,
    pub items: usize,
}

/// Fleiss' κ among judges over left/right/unsure: each judge's [`majority`] answer per image
/// are the ratings, the images every judge answered the items.
pub fn inter_judge_kappa(judged: &[Judged]) -> InterJudge {
    let by = by_judge(judged);
    if by.len() < 2 {
        return InterJudge { kappa: None, items: 0 };
    }
    let images: BTreeSet<&String> = by.values().flat_map(|m| m.keys()).collect();
    let counts: Vec<Vec<u32>> = images
        .into_iter()
        .filter_map(|image| {
            let answers: Vec<Choice> = by.values().map(|m| m.get(image).map(|c| majority(c))).collect::<Option<_>>()?;
            Some(
                [Choice::Left, Choice::Right, Choice::Unsure]
                    .iter()
                    .map(|k| answers.iter().filter(|x| *x == k).count() as u32)
                    .collect(),
            )
        })
        .collect();
    InterJudge { kappa: fleiss_kappa(&counts), items: counts.len() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn j(image: &str, annotator: &str, pass: u8, choice: Choice) -> Judged {
        Judged { image: image.into(), annotator: annotator.into(), pass, choice }
    }

    /// Two judges, two passes over three images a, b, c (the table of eval's tests).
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

    #[test]
    fn consistency_across_passes() {
        // ann: a same, b differs, c same → 2/3. bob: a differs, b same, c differs → 1/3.
        let c = judge_consistency(&table());
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].annotator.as_str(), c[0].n_images), ("ann", 3));
        assert!((c[0].consistency().unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert!((c[1].consistency().unwrap() - 1.0 / 3.0).abs() < 1e-12);
        // Two passes: one pair per image, so pairwise = consistency.
        assert!((c[1].pairwise.unwrap() - 1.0 / 3.0).abs() < 1e-12);
    }

    /// Majorities: ann a R (R,R), b unsure (R,L), c L; bob a unsure (R,L), b L, c unsure (?,R).
    /// Items a [0,1,1], b [1,0,1], c [1,0,1] (left, right, unsure): every P_i = 0, so P̄ = 0;
    /// p = (2/6, 1/6, 3/6), P_e = 14/36; κ = (0 − 14/36)/(1 − 14/36) = −7/11.
    #[test]
    fn fleiss_kappa_over_judges_majority_answers() {
        let k = inter_judge_kappa(&table());
        assert!((k.kappa.unwrap() - (-7.0 / 11.0)).abs() < 1e-12, "{k:?}");
        assert_eq!(k.items, 3);
        let one_judge: Vec<Judged> = table().into_iter().filter(|j| j.annotator == "ann").collect();
        assert_eq!(inter_judge_kappa(&one_judge).kappa, None);
        use Choice::*;
        assert_eq!(
            (majority(&[Left, Left, Right]), majority(&[Left, Right]), majority(&[Right])),
            (Left, Unsure, Right)
        );
    }

    /// Three passes with pair agreement worked out by hand: L L L → 3/3, R R L → 1/3.
    #[test]
    fn pairwise_agreement_over_three_passes() {
        use Choice::*;
        let mut t = Vec::new();
        for (p, c) in [(1, Left), (2, Left), (3, Left)] {
            t.push(j("a", "x", p, c));
        }
        for (p, c) in [(1, Right), (2, Right), (3, Left)] {
            t.push(j("b", "x", p, c));
        }
        let c = &judge_consistency(&t)[0];
        assert_eq!((c.n_images, c.identical), (2, 1));
        assert!((c.pairwise.unwrap() - (1.0 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
    }
}
