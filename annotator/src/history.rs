//! The saved state of one image and its unlimited undo/redo history, rebuilt from the journal.
//!
//! Each state carries the [`Origin`] of its marks, so an undo back to an accepted proposal
//! journals `origin: "proposal"` again and the last record of an image always says how the
//! marks it holds came about (what `corridor stats` counts).

use corridor_schema::{AnnotationRecord, Marks, Op, Origin, Status};

/// The saved state of one image for this annotator (what its last journal record says).
#[derive(Debug, Clone, PartialEq)]
pub enum ImageState {
    /// Never annotated, or back to that by an undo.
    Cleared,
    Annotated(Marks),
    Unreliable,
    Skipped,
}

impl ImageState {
    pub fn from_record(r: &AnnotationRecord) -> Self {
        match r.status {
            Status::Cleared => ImageState::Cleared,
            Status::Unreliable => ImageState::Unreliable,
            Status::Skipped => ImageState::Skipped,
            // The reader validated that annotated records carry marks.
            Status::Annotated => r.marks().map(ImageState::Annotated).unwrap_or(ImageState::Cleared),
        }
    }

    pub fn status(&self) -> Status {
        match self {
            ImageState::Cleared => Status::Cleared,
            ImageState::Annotated(_) => Status::Annotated,
            ImageState::Unreliable => Status::Unreliable,
            ImageState::Skipped => Status::Skipped,
        }
    }

    /// Annotated or unreliable: the image needs nothing more from this annotator.
    pub fn is_decided(&self) -> bool {
        matches!(self, ImageState::Annotated(_) | ImageState::Unreliable)
    }
}

/// A state with the origin of its marks.
#[derive(Debug, Clone, PartialEq)]
pub struct Saved {
    pub state: ImageState,
    pub origin: Origin,
}

impl Saved {
    pub fn new(state: ImageState, origin: Origin) -> Self {
        Saved { state, origin }
    }
}

impl Default for Saved {
    fn default() -> Self {
        Saved { state: ImageState::Cleared, origin: Origin::Human }
    }
}

/// Saved state of an image plus its unlimited undo/redo stacks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct History {
    current: Saved,
    undo: Vec<Saved>,
    redo: Vec<Saved>,
}

impl History {
    /// Apply one journaled action. Replaying the journal's records through this in file order
    /// rebuilds exactly the stacks the session had when it wrote them: a `set` pushes the old
    /// state for undo and forgets redo; an `undo` record holds the state it returned to; a
    /// `redo` record the state it restored.
    pub fn apply(&mut self, op: Op, saved: Saved) {
        let old = std::mem::replace(&mut self.current, saved);
        match op {
            Op::Set => {
                self.undo.push(old);
                self.redo.clear();
            }
            Op::Undo => {
                self.undo.pop();
                self.redo.push(old);
            }
            Op::Redo => {
                self.redo.pop();
                self.undo.push(old);
            }
        }
    }

    /// Replay one journal record of this image.
    pub fn apply_record(&mut self, r: &AnnotationRecord) {
        self.apply(r.op, Saved::new(ImageState::from_record(r), r.origin.unwrap_or_default()));
    }

    /// The saved state.
    pub fn state(&self) -> &ImageState {
        &self.current.state
    }
    /// How the saved marks came about.
    pub fn origin(&self) -> Origin {
        self.current.origin
    }
    pub fn saved(&self) -> &Saved {
        &self.current
    }
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
    pub fn undo_target(&self) -> Option<&Saved> {
        self.undo.last()
    }
    pub fn redo_target(&self) -> Option<&Saved> {
        self.redo.last()
    }
    pub fn undo_depth(&self) -> usize {
        self.undo.len()
    }
    pub fn redo_depth(&self) -> usize {
        self.redo.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(a: f64) -> Saved {
        Saved::new(ImageState::Annotated(Marks::Points { vp: [a, 1.0], median: [a, 9.0] }), Origin::Human)
    }

    #[test]
    fn history_replay_rebuilds_undo_and_redo_stacks() {
        // Live: set A, set B, undo (→A), undo (→Cleared), redo (→A).
        let mut h = History::default();
        h.apply(Op::Set, pts(1.0));
        h.apply(Op::Set, pts(2.0));
        h.apply(Op::Undo, pts(1.0));
        h.apply(Op::Undo, Saved::default());
        h.apply(Op::Redo, pts(1.0));
        assert_eq!(h.saved(), &pts(1.0));
        assert_eq!(h.undo_target(), Some(&Saved::default()));
        assert_eq!(h.redo_target(), Some(&pts(2.0)));
        assert_eq!((h.undo_depth(), h.redo_depth()), (1, 1));
        // A new set forgets the redo branch.
        h.apply(Op::Set, pts(3.0));
        assert!(!h.can_redo());
        assert_eq!(h.undo_target(), Some(&pts(1.0)));
    }

    #[test]
    fn the_origin_travels_with_its_state_through_undo_and_redo() {
        let accepted = Saved { origin: Origin::Proposal, ..pts(1.0) };
        let mut h = History::default();
        h.apply(Op::Set, accepted.clone());
        h.apply(Op::Set, pts(2.0));
        assert_eq!(h.origin(), Origin::Human);
        assert_eq!(h.undo_target().map(|s| s.origin), Some(Origin::Proposal));
        h.apply(Op::Undo, accepted.clone());
        assert_eq!((h.state(), h.origin()), (&accepted.state, Origin::Proposal));
    }
}
