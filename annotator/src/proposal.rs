//! Proposals: `DIR/proposals.jsonl` written by `corridor propose` (TVS marks in the journal's
//! record format, `annotator: "tvs"`). Annotate mode shows an image's proposal dashed for the
//! annotator to accept with one key, drag, or replace; judge mode never reads this file (judges
//! must not be primed). A proposal whose `sha256` is not the image's is for an older file and is
//! not offered.

use crate::history::ImageState;
use corridor_schema::{AnnotationRecord, PROPOSALS_FILE, Segments, Status, read_journal};
use std::collections::HashMap;
use std::path::Path;

/// The proposal of one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    /// `Annotated(VP + median point)` or `Unreliable` (the VP outside the frame).
    pub state: ImageState,
    /// The edges TVS used (drawn thin under the dashed proposal).
    pub edges: Option<Segments>,
    /// Hash of the file the proposal was computed on.
    pub sha256: String,
    /// Who proposed it (`tvs`).
    pub by: String,
    /// TVS found the VP but not the median line (why): the median point is straight below the VP
    /// and θ_v = 0 is an assumption, not a measurement — the panel says so.
    pub partial: Option<String>,
}

impl Proposal {
    /// The proposal a record makes, if any (skipped and cleared records propose nothing).
    pub fn from_record(r: &AnnotationRecord) -> Option<Proposal> {
        let state = match r.status {
            Status::Annotated => {
                // Proposals are VP + median point; the edges are only what TVS saw.
                let (vp, median) = (r.vp?, r.median?);
                ImageState::Annotated(corridor_schema::Marks::Points { vp, median })
            }
            Status::Unreliable => ImageState::Unreliable,
            Status::Skipped | Status::Cleared => return None,
        };
        Some(Proposal {
            state,
            edges: r.segments.clone(),
            sha256: r.sha256.clone(),
            by: r.annotator.clone(),
            partial: r.partial.clone(),
        })
    }

    /// Whether this proposal was computed on the file whose hash is `sha256`.
    pub fn matches(&self, sha256: &str) -> bool {
        self.sha256.is_empty() || self.sha256 == sha256
    }
}

/// What reading the proposals found.
#[derive(Debug, Default)]
pub struct Proposals {
    /// The last proposal per image (relative path).
    pub by_image: HashMap<String, Proposal>,
    /// Lines that did not parse, as `file:line: problem`.
    pub problems: Vec<String>,
}

/// Read `dir/proposals.jsonl`; no file means no proposals.
pub fn read_proposals(dir: &Path) -> Proposals {
    let path = dir.join(PROPOSALS_FILE);
    let mut out = Proposals::default();
    if !path.exists() {
        return out;
    }
    match read_journal(&path) {
        Ok(j) => {
            out.problems = j.errors.iter().map(|e| e.to_string()).collect();
            for (_, r) in &j.records {
                match Proposal::from_record(r) {
                    Some(p) => out.by_image.insert(r.image.clone(), p),
                    None => out.by_image.remove(&r.image),
                };
            }
        }
        Err(e) => out.problems.push(e.to_string()),
    }
    out
}
