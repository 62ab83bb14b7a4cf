//! The marks being placed on the current image: what the canvas shows and edits before (and
//! while) they become a journal record. A draft is complete with a VP + a median point, or with
//! at least one left and one right floor–wall edge; the session journals it the moment it is.
//!
//! A draft also knows where its marks came from: a proposal shown for acceptance starts as
//! [`Origin::Proposal`], a dragged handle turns it into [`Origin::ProposalEdited`], and any click
//! starts the annotator's own marks ([`Origin::Human`]).

use crate::history::ImageState;
use corridor_schema::{Marks, Origin, Segments};

/// Which way of marking the canvas clicks feed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkMode {
    /// Click the VP, then a second point of the median line below it.
    Points,
    /// Click the two ends of each floor–wall edge, left and right.
    Segments,
}

impl MarkMode {
    /// The mode that edits `marks`.
    pub fn of(marks: &Marks) -> MarkMode {
        match marks {
            Marks::Points { .. } => MarkMode::Points,
            Marks::Segments(_) => MarkMode::Segments,
        }
    }
}

/// Which floor–wall edge the next segment belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// A draggable point of the marks in progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handle {
    Vp,
    Median,
    /// Segment `index` of a side, end 0 or 1.
    SegmentEnd {
        side: Side,
        index: usize,
        end: usize,
    },
    /// The first end of a segment whose second end is not placed yet.
    Pending,
}

/// The marks in progress.
#[derive(Debug, Clone, PartialEq)]
pub struct Draft {
    pub vp: Option<[f64; 2]>,
    pub median: Option<[f64; 2]>,
    pub left: Vec<[f64; 4]>,
    pub right: Vec<[f64; 4]>,
    pub pending: Option<[f64; 2]>,
    pub side: Side,
    /// Where these marks came from (journaled as the record's `origin`).
    pub origin: Origin,
}

impl Default for Draft {
    fn default() -> Self {
        Draft {
            vp: None,
            median: None,
            left: Vec::new(),
            right: Vec::new(),
            pending: None,
            side: Side::Left,
            origin: Origin::Human,
        }
    }
}

impl Draft {
    /// The draft that shows a saved state (so its handles can be dragged).
    pub fn from_state(state: &ImageState, origin: Origin) -> Draft {
        match state {
            ImageState::Annotated(m) => Draft::from_marks(m, origin),
            _ => Draft::default(),
        }
    }

    /// The draft holding `marks`.
    pub fn from_marks(marks: &Marks, origin: Origin) -> Draft {
        match marks {
            Marks::Points { vp, median } => Draft { vp: Some(*vp), median: Some(*median), origin, ..Draft::default() },
            Marks::Segments(s) => Draft { left: s.left.clone(), right: s.right.clone(), origin, ..Draft::default() },
        }
    }

    /// The complete marks of this draft in `mode`, if any.
    pub fn marks(&self, mode: MarkMode) -> Option<Marks> {
        match mode {
            MarkMode::Points => Some(Marks::Points { vp: self.vp?, median: self.median? }),
            MarkMode::Segments if !self.left.is_empty() && !self.right.is_empty() => Some(Marks::Segments(Segments {
                left: self.left.clone(),
                right: self.right.clone(),
                ceiling: Vec::new(),
            })),
            MarkMode::Segments => None,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.vp.is_none()
            && self.median.is_none()
            && self.left.is_empty()
            && self.right.is_empty()
            && self.pending.is_none()
    }

    /// Where a handle currently is.
    pub fn handle_pos(&self, h: Handle) -> Option<[f64; 2]> {
        match h {
            Handle::Vp => self.vp,
            Handle::Median => self.median,
            Handle::Pending => self.pending,
            Handle::SegmentEnd { side, index, end } => {
                let segs = if side == Side::Left { &self.left } else { &self.right };
                segs.get(index).map(|s| [s[2 * end], s[2 * end + 1]])
            }
        }
    }

    /// Every handle of the draft in `mode`.
    pub fn handles(&self, mode: MarkMode) -> Vec<Handle> {
        let mut out = Vec::new();
        match mode {
            MarkMode::Points => {
                out.extend(self.vp.map(|_| Handle::Vp));
                out.extend(self.median.map(|_| Handle::Median));
            }
            MarkMode::Segments => {
                for (side, segs) in [(Side::Left, &self.left), (Side::Right, &self.right)] {
                    for index in 0..segs.len() {
                        for end in 0..2 {
                            out.push(Handle::SegmentEnd { side, index, end });
                        }
                    }
                }
                out.extend(self.pending.map(|_| Handle::Pending));
            }
        }
        out
    }

    /// A click at `p` in `mode`: the next point of the marks. Every click is the annotator's
    /// own mark, so the draft's origin becomes [`Origin::Human`].
    pub fn click(&mut self, mode: MarkMode, p: [f64; 2]) {
        self.origin = Origin::Human;
        match mode {
            MarkMode::Points => match (self.vp, self.median) {
                (None, _) => self.vp = Some(p),
                (Some(_), None) => self.median = Some(p),
                // Both placed: a click elsewhere starts a fresh pair; the saved one stays until
                // the new pair is complete.
                (Some(_), Some(_)) => {
                    self.vp = Some(p);
                    self.median = None;
                }
            },
            MarkMode::Segments => match self.pending.take() {
                None => self.pending = Some(p),
                Some(a) => {
                    let seg = [a[0], a[1], p[0], p[1]];
                    let side = self.side;
                    if side == Side::Left {
                        self.left.push(seg)
                    } else {
                        self.right.push(seg)
                    }
                    let other_empty = match side {
                        Side::Left => self.right.is_empty(),
                        Side::Right => self.left.is_empty(),
                    };
                    if other_empty {
                        self.side = side.other();
                    }
                }
            },
        }
    }

    /// Move a handle; moving a proposal's handle makes it an edited proposal.
    pub fn move_handle(&mut self, h: Handle, p: [f64; 2]) {
        if self.handle_pos(h) == Some(p) {
            return;
        }
        if self.origin == Origin::Proposal {
            self.origin = Origin::ProposalEdited;
        }
        match h {
            Handle::Vp => self.vp = Some(p),
            Handle::Median => self.median = Some(p),
            Handle::Pending => self.pending = Some(p),
            Handle::SegmentEnd { side, index, end } => {
                let segs = if side == Side::Left { &mut self.left } else { &mut self.right };
                if let Some(s) = segs.get_mut(index) {
                    s[2 * end] = p[0];
                    s[2 * end + 1] = p[1];
                }
            }
        }
    }

    /// The draft with a hovered point added where the next click would go (for live ω).
    pub fn with_hover(&self, mode: MarkMode, hover: [f64; 2]) -> Draft {
        let mut d = self.clone();
        match mode {
            MarkMode::Points => {
                if d.vp.is_some() && d.median.is_none() {
                    d.median = Some(hover);
                }
            }
            MarkMode::Segments => {
                if let Some(a) = d.pending.take() {
                    let seg = [a[0], a[1], hover[0], hover[1]];
                    if d.side == Side::Left { d.left.push(seg) } else { d.right.push(seg) }
                }
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draft_completes_after_two_points_or_one_edge_each_side() {
        let mut d = Draft::default();
        assert!(d.marks(MarkMode::Points).is_none());
        d.vp = Some([1.0, 2.0]);
        assert!(d.marks(MarkMode::Points).is_none());
        d.median = Some([1.0, 5.0]);
        assert_eq!(d.marks(MarkMode::Points), Some(Marks::Points { vp: [1.0, 2.0], median: [1.0, 5.0] }));
        let mut s = Draft::default();
        s.left.push([0.0, 10.0, 5.0, 5.0]);
        assert!(s.marks(MarkMode::Segments).is_none());
        s.right.push([20.0, 10.0, 15.0, 5.0]);
        assert!(s.marks(MarkMode::Segments).is_some());
    }

    #[test]
    fn a_drag_edits_a_proposal_and_a_click_replaces_it() {
        let proposal = Marks::Points { vp: [100.0, 80.0], median: [90.0, 240.0] };
        let mut d = Draft::from_marks(&proposal, Origin::Proposal);
        // Grabbing a handle without moving it changes nothing.
        d.move_handle(Handle::Vp, [100.0, 80.0]);
        assert_eq!(d.origin, Origin::Proposal);
        d.move_handle(Handle::Vp, [104.0, 79.0]);
        assert_eq!(d.origin, Origin::ProposalEdited);
        assert_eq!(d.marks(MarkMode::Points), Some(Marks::Points { vp: [104.0, 79.0], median: [90.0, 240.0] }));
        let mut r = Draft::from_marks(&proposal, Origin::Proposal);
        r.click(MarkMode::Points, [50.0, 60.0]);
        assert_eq!((r.origin, r.vp, r.median), (Origin::Human, Some([50.0, 60.0]), None));
    }
}
