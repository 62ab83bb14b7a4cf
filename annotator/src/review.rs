//! The review grid's state: how much an image's saved marks disagree with the other annotators'
//! and with its proposal, and the order that puts the most suspicious images first. Scores are
//! |Δω| (rad/s) from corridor-core's [`agreement`], the same figure `corridor stats` reports;
//! a different status (annotated here, unreliable there) counts as infinite disagreement.

use crate::history::ImageState;
use crate::session::Entry;
use corridor_core::annotation_stats::{Agreement, agreement, mark_features};
use corridor_core::camera::ImageSize;
use corridor_core::control::LabelProfile;

/// The orders the grid offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SortBy {
    /// As in the folder.
    #[default]
    Folder,
    /// Largest disagreement with another annotator first.
    Annotators,
    /// Largest disagreement with the proposal first.
    Proposal,
}

impl SortBy {
    pub const ALL: [SortBy; 3] = [SortBy::Folder, SortBy::Annotators, SortBy::Proposal];
    pub fn label(self) -> &'static str {
        match self {
            SortBy::Folder => "folder order",
            SortBy::Annotators => "disagreement between annotators",
            SortBy::Proposal => "disagreement with the proposal",
        }
    }
}

/// Disagreement of two states of the same image: `None` when there is nothing to compare
/// (either undecided, or ω undefined), infinity when the statuses differ.
pub fn state_disagreement(a: &ImageState, b: &ImageState, size: ImageSize, profile: &LabelProfile) -> Option<f64> {
    match (a, b) {
        (ImageState::Annotated(x), ImageState::Annotated(y)) => compare(x, y, size, profile)?.d_omega,
        (ImageState::Unreliable, ImageState::Unreliable) => Some(0.0),
        (ImageState::Annotated(_), ImageState::Unreliable) | (ImageState::Unreliable, ImageState::Annotated(_)) => {
            Some(f64::INFINITY)
        }
        _ => None,
    }
}

/// The full agreement of two sets of marks on an image of `size`.
pub fn compare(
    a: &corridor_schema::Marks,
    b: &corridor_schema::Marks,
    size: ImageSize,
    profile: &LabelProfile,
) -> Option<Agreement> {
    let fa = mark_features(a, size, None, profile).ok()?;
    let fb = mark_features(b, size, None, profile).ok()?;
    Some(agreement(&fa, &fb))
}

/// An image's disagreement scores (|Δω|, rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disagreement {
    /// The largest over the other annotators.
    pub annotators: Option<f64>,
    pub proposal: Option<f64>,
}

pub fn disagreement(e: &Entry, profile: &LabelProfile) -> Disagreement {
    let Some(meta) = e.meta() else { return Disagreement::default() };
    let size = ImageSize::new(meta.width, meta.height);
    let annotators =
        e.others().values().filter_map(|o| state_disagreement(e.state(), o, size, profile)).reduce(f64::max);
    let proposal = e.proposal().and_then(|p| state_disagreement(e.state(), &p.state, size, profile));
    Disagreement { annotators, proposal }
}

/// Image indices in the order `by`: scored images by decreasing score, then the rest in
/// folder order. Images whose size is not known yet (not decoded) have no score.
pub fn review_order(entries: &[Entry], by: SortBy, profile: &LabelProfile) -> Vec<usize> {
    let mut scored: Vec<(usize, Option<f64>)> = entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let d = disagreement(e, profile);
            (
                i,
                match by {
                    SortBy::Folder => None,
                    SortBy::Annotators => d.annotators,
                    SortBy::Proposal => d.proposal,
                },
            )
        })
        .collect();
    // Stable: equal scores keep folder order.
    scored.sort_by(|a, b| match (a.1, b.1) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    scored.into_iter().map(|(i, _)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::Marks;

    #[test]
    fn disagreement_is_delta_omega_and_a_status_mismatch_is_infinite() {
        let p = LabelProfile::paper();
        let size = ImageSize::new(224, 224);
        // DESIGN §2 examples 1 and 3: ω 0.823595 and 2.084474.
        let a = ImageState::Annotated(Marks::Points { vp: [150.0, 100.0], median: [60.0, 224.0] });
        let b = ImageState::Annotated(Marks::Points { vp: [220.0, 105.0], median: [180.0, 224.0] });
        let d = state_disagreement(&a, &b, size, &p).unwrap();
        assert!((d - (2.084474 - 0.823595)).abs() < 2e-6, "{d}");
        assert_eq!(state_disagreement(&a, &ImageState::Unreliable, size, &p), Some(f64::INFINITY));
        assert_eq!(state_disagreement(&ImageState::Unreliable, &ImageState::Unreliable, size, &p), Some(0.0));
        assert_eq!(state_disagreement(&a, &ImageState::Skipped, size, &p), None);
    }
}
