//! Annotator statistics (`corridor stats`) and the agreement of two sets of marks (the
//! annotator's review grid sorts by it): throughput per annotator from the journal's
//! `elapsed_ms`, agreement between annotators on the images they share, and how the proposals of
//! `proposals.jsonl` were used (accepted unchanged, edited, replaced by the annotator's own).
//!
//! Every figure is computed on the *current* state: the last record per (image, annotator), as
//! the labeler reads the journal (DESIGN §4). ω and θ_v come from the control law under the
//! given profile (paper eq. 1–4), exactly as `corridor label` computes them.

use crate::camera::{ImageSize, Pixel};
use crate::control::{LabelProfile, label_pixels};
use crate::label::marks_pixels;
use crate::metrics::{mean, quantile};
use corridor_schema::{AnnotationRecord, Intrinsics, Marks, Origin, Status};
use serde::Serialize;
use std::collections::BTreeMap;

/// VP, θ_v and ω of one set of marks. θ_v and ω are `None` where the control law refuses the
/// marks (the paper profile wants the VP inside the frame); the VP is always known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkFeatures {
    pub vp: Pixel,
    pub theta_v: Option<f64>,
    pub omega: Option<f64>,
}

/// The features of `marks` on an image of `size`.
pub fn mark_features(
    marks: &Marks,
    size: ImageSize,
    intrinsics: Option<Intrinsics>,
    profile: &LabelProfile,
) -> Result<MarkFeatures, String> {
    let (vp, median) = marks_pixels(marks, size.height)?;
    let law = label_pixels(vp, median, size, intrinsics, profile).ok();
    Ok(MarkFeatures { vp, theta_v: law.map(|(f, _)| f.theta_v), omega: law.map(|(_, w)| w.0) })
}

/// How far apart two sets of marks of the same image are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Distance between the two vanishing points, pixels.
    pub vp_px: f64,
    /// |Δθ_v|, radians (the profile's units).
    pub d_theta_v: Option<f64>,
    /// |Δω|, rad/s.
    pub d_omega: Option<f64>,
    /// Whether both ω turn the same way (ω = 0 counts as right, as `f64::signum` does).
    pub same_sign: Option<bool>,
}

pub fn agreement(a: &MarkFeatures, b: &MarkFeatures) -> Agreement {
    let both = |x: Option<f64>, y: Option<f64>| x.zip(y);
    Agreement {
        vp_px: (a.vp.u - b.vp.u).hypot(a.vp.v - b.vp.v),
        d_theta_v: both(a.theta_v, b.theta_v).map(|(x, y)| (x - y).abs()),
        d_omega: both(a.omega, b.omega).map(|(x, y)| (x - y).abs()),
        same_sign: both(a.omega, b.omega).map(|(x, y)| x.signum() == y.signum()),
    }
}

/// Mean, median and maximum of a sample (`None` fields for an empty one).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: Option<f64>,
    pub median: Option<f64>,
    pub max: Option<f64>,
}

impl Summary {
    pub fn of(xs: &[f64]) -> Summary {
        Summary { n: xs.len(), mean: mean(xs), median: quantile(xs, 0.5), max: xs.iter().copied().reduce(f64::max) }
    }
}

/// How one annotator used the proposals, over the images that have one (an annotated proposal
/// or an `unreliable` one) and that the annotator decided (annotated or unreliable).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct ProposalUse {
    /// Decided images that had a proposal.
    pub with_proposal: usize,
    /// Saved exactly as proposed (`origin: "proposal"`).
    pub accepted: usize,
    /// A proposal's handles dragged before saving (`proposal_edited`).
    pub edited: usize,
    /// The annotator's own marks or status instead (`human`).
    pub replaced: usize,
}

/// Throughput and decisions of one annotator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnnotatorStats {
    pub annotator: String,
    /// Annotated + unreliable: images that need nothing more from this annotator.
    pub done: usize,
    pub annotated: usize,
    pub unreliable: usize,
    pub skipped: usize,
    /// Done images whose last record carries `elapsed_ms` (journals from before it have none).
    pub timed: usize,
    /// Median active seconds per done image.
    pub median_active_s: Option<f64>,
    /// Active time over every image of the annotator (skipped and cleared ones included), s.
    pub active_s: f64,
    /// Done images per hour of active time.
    pub images_per_hour: Option<f64>,
    pub proposals: ProposalUse,
}

/// Agreement of two annotators (or an annotator and the proposals) on the images both decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairAgreement {
    pub a: String,
    pub b: String,
    /// Images both decided (annotated or unreliable).
    pub shared: usize,
    /// Of those, how many got the same status (both annotated or both unreliable).
    pub same_status: usize,
    /// Images both annotated: the distances below are over these.
    pub both_annotated: usize,
    pub vp_px: Summary,
    pub d_theta_v: Summary,
    pub d_omega: Summary,
    /// Share of the both-annotated images (with ω for both) whose ω have the same sign.
    pub sign_agreement: Option<f64>,
}

/// Everything `corridor stats` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Images with at least one current record.
    pub images: usize,
    /// Images with an annotated or unreliable proposal.
    pub proposals: usize,
    pub annotators: Vec<AnnotatorStats>,
    /// Every pair of annotators, names in order.
    pub pairs: Vec<PairAgreement>,
    /// Each annotator against the proposals (`b` = "proposals").
    pub vs_proposals: Vec<PairAgreement>,
}

/// The last record per (image, annotator), as the labeler reads a journal.
pub fn current_records(records: &[AnnotationRecord]) -> BTreeMap<(String, String), &AnnotationRecord> {
    let mut out = BTreeMap::new();
    for r in records {
        out.insert((r.image.clone(), r.annotator.clone()), r);
    }
    out
}

fn is_decided(s: Status) -> bool {
    matches!(s, Status::Annotated | Status::Unreliable)
}

fn features_of(r: &AnnotationRecord, profile: &LabelProfile) -> Option<MarkFeatures> {
    let marks = r.marks().ok()?;
    mark_features(&marks, ImageSize::new(r.width, r.height), r.intrinsics, profile).ok()
}

/// Agreement of two annotators' current records, keyed by image.
fn pair(
    a: &str,
    b: &str,
    ra: &BTreeMap<&str, &AnnotationRecord>,
    rb: &BTreeMap<&str, &AnnotationRecord>,
    profile: &LabelProfile,
) -> PairAgreement {
    let (mut shared, mut same_status) = (0, 0);
    let (mut vp, mut th, mut om, mut signs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (image, x) in ra {
        let Some(y) = rb.get(image) else { continue };
        if !is_decided(x.status) || !is_decided(y.status) {
            continue;
        }
        shared += 1;
        if x.status == y.status {
            same_status += 1;
        }
        if x.status != Status::Annotated || y.status != Status::Annotated {
            continue;
        }
        let (Some(fx), Some(fy)) = (features_of(x, profile), features_of(y, profile)) else { continue };
        let g = agreement(&fx, &fy);
        vp.push(g.vp_px);
        th.extend(g.d_theta_v);
        om.extend(g.d_omega);
        signs.extend(g.same_sign);
    }
    let agree = signs.iter().filter(|s| **s).count();
    PairAgreement {
        a: a.to_string(),
        b: b.to_string(),
        shared,
        same_status,
        both_annotated: vp.len(),
        vp_px: Summary::of(&vp),
        d_theta_v: Summary::of(&th),
        d_omega: Summary::of(&om),
        sign_agreement: (!signs.is_empty()).then(|| agree as f64 / signs.len() as f64),
    }
}

/// The statistics of a journal's records and the proposals' records (both in file order).
pub fn compute(journal: &[AnnotationRecord], proposals: &[AnnotationRecord], profile: &LabelProfile) -> Stats {
    let current = current_records(journal);
    let mut by_annotator: BTreeMap<&str, BTreeMap<&str, &AnnotationRecord>> = BTreeMap::new();
    for ((image, who), r) in &current {
        by_annotator.entry(who.as_str()).or_default().insert(image.as_str(), r);
    }
    // The last proposal per image, whoever proposed it; skipped/cleared proposals propose nothing.
    let mut proposed: BTreeMap<&str, &AnnotationRecord> = BTreeMap::new();
    for r in proposals {
        proposed.insert(r.image.as_str(), r);
    }
    proposed.retain(|_, r| is_decided(r.status));

    let mut annotators = Vec::new();
    for (who, recs) in &by_annotator {
        let count = |s: Status| recs.values().filter(|r| r.status == s).count();
        let (annotated, unreliable, skipped) =
            (count(Status::Annotated), count(Status::Unreliable), count(Status::Skipped));
        let done: Vec<&&AnnotationRecord> = recs.values().filter(|r| is_decided(r.status)).collect();
        let secs: Vec<f64> = done.iter().filter_map(|r| r.elapsed_ms).map(|ms| ms as f64 / 1e3).collect();
        // (A fold from +0: `Sum` for floats starts at −0.0, which `stats --json` printed as
        // `"active_s": -0.0` for an annotator with no timed record.)
        let active_s = recs.values().filter_map(|r| r.elapsed_ms).fold(0.0, |s, ms| s + ms as f64 / 1e3);
        let mut use_ = ProposalUse::default();
        for (image, r) in recs {
            if !is_decided(r.status) || !proposed.contains_key(image) {
                continue;
            }
            use_.with_proposal += 1;
            match r.origin.unwrap_or_default() {
                Origin::Proposal => use_.accepted += 1,
                Origin::ProposalEdited => use_.edited += 1,
                Origin::Human => use_.replaced += 1,
            }
        }
        annotators.push(AnnotatorStats {
            annotator: who.to_string(),
            done: done.len(),
            annotated,
            unreliable,
            skipped,
            timed: secs.len(),
            median_active_s: quantile(&secs, 0.5),
            active_s,
            images_per_hour: (active_s > 0.0 && !secs.is_empty()).then(|| done.len() as f64 / (active_s / 3600.0)),
            proposals: use_,
        });
    }

    let names: Vec<&str> = by_annotator.keys().copied().collect();
    let mut pairs = Vec::new();
    for (i, a) in names.iter().enumerate() {
        for b in &names[i + 1..] {
            pairs.push(pair(a, b, &by_annotator[a], &by_annotator[b], profile));
        }
    }
    let vs_proposals = names.iter().map(|a| pair(a, "proposals", &by_annotator[a], &proposed, profile)).collect();
    let images = current.keys().map(|(image, _)| image.as_str()).collect::<std::collections::BTreeSet<_>>().len();
    Stats { images, proposals: proposed.len(), annotators, pairs, vs_proposals }
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::{Op, SCHEMA_VERSION};

    fn rec(image: &str, who: &str, status: Status, marks: Option<([f64; 2], [f64; 2])>) -> AnnotationRecord {
        AnnotationRecord {
            schema_version: SCHEMA_VERSION,
            image: image.into(),
            sha256: String::new(),
            width: 224,
            height: 224,
            annotator: who.into(),
            time: "2026-01-01T00:00:00Z".into(),
            status,
            vp: marks.map(|m| m.0),
            median: marks.map(|m| m.1),
            segments: None,
            intrinsics: None,
            op: Op::Set,
            origin: None,
            elapsed_ms: None,
            partial: None,
        }
    }

    #[test]
    fn agreement_of_two_design_examples_is_their_difference() {
        // DESIGN §2's worked examples 1 and 2 (paper profile, 224×224).
        let p = LabelProfile::paper();
        let size = ImageSize::new(224, 224);
        let a = mark_features(&Marks::Points { vp: [150.0, 100.0], median: [60.0, 224.0] }, size, None, &p).unwrap();
        let b = mark_features(&Marks::Points { vp: [70.0, 110.0], median: [70.0, 224.0] }, size, None, &p).unwrap();
        let g = agreement(&a, &b);
        assert!((g.vp_px - 80f64.hypot(10.0)).abs() < 1e-12);
        assert!((g.d_theta_v.unwrap() - 0.627837).abs() < 1e-6);
        assert!((g.d_omega.unwrap() - (0.823595 + 0.740048)).abs() < 2e-6);
        assert_eq!(g.same_sign, Some(false));
        // A VP outside the frame has a position but no ω under the paper profile.
        let out = mark_features(&Marks::Points { vp: [-40.0, 100.0], median: [60.0, 224.0] }, size, None, &p).unwrap();
        assert_eq!((out.theta_v, out.omega), (None, None));
        assert_eq!(agreement(&a, &out).d_omega, None);
    }

    #[test]
    fn current_state_wins_and_skipped_proposals_do_not_count() {
        let mut first = rec("a.png", "ann", Status::Annotated, Some(([150.0, 100.0], [60.0, 224.0])));
        first.elapsed_ms = Some(1000);
        let mut later = rec("a.png", "ann", Status::Unreliable, None);
        later.elapsed_ms = Some(3000);
        let props = [rec("a.png", "tvs", Status::Skipped, None)];
        let s = compute(&[first, later], &props, &LabelProfile::paper());
        let a = &s.annotators[0];
        assert_eq!((a.done, a.annotated, a.unreliable, a.timed), (1, 0, 1, 1));
        assert_eq!(a.median_active_s, Some(3.0));
        assert_eq!(a.images_per_hour, Some(1200.0));
        assert_eq!((s.proposals, a.proposals.with_proposal), (0, 0));
        // No timed record: zero seconds, not −0.
        let s = compute(&[rec("b.png", "bob", Status::Unreliable, None)], &[], &LabelProfile::paper());
        assert!(s.annotators[0].active_s == 0.0 && s.annotators[0].active_s.is_sign_positive());
    }
}
