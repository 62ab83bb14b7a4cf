//! The annotate-mode state, apart from any drawing: the images of the folder, the saved state
//! and undo/redo history of each, the marks in progress, and the journal every confirmed change
//! goes through. Tests drive this state through the UI; nothing here knows about egui.

use crate::journal::{JournalWriter, OpenReport, now_rfc3339};
use anyhow::{Result, bail};
use corridor_core::camera::{ImageSize, Pixel};
use corridor_core::control::{ControlError, Features, LabelProfile, OmegaCw, label_pixels};
use corridor_core::geometry::features_from_segments;
use corridor_schema::{AnnotationRecord, Marks, Op, SCHEMA_VERSION, Segments, Status};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Image file extensions the annotator lists (case-insensitive).
pub const IMAGE_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png"];

/// One image of the folder.
#[derive(Debug, Clone)]
pub struct ImageItem {
    /// Path relative to the folder, `/`-separated: the journal's `image` field.
    pub rel: String,
    pub path: PathBuf,
}

/// What the journal needs to know about an image's file, filled in by the loader.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageMeta {
    pub sha256: String,
    pub width: u32,
    pub height: u32,
}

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
}

/// Saved state of an image plus its unlimited undo/redo stacks.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    pub current: ImageState,
    undo: Vec<ImageState>,
    redo: Vec<ImageState>,
}

impl Default for History {
    fn default() -> Self {
        History { current: ImageState::Cleared, undo: Vec::new(), redo: Vec::new() }
    }
}

impl History {
    /// Apply one journaled action. Replaying the journal's records through this in file order
    /// rebuilds exactly the stacks the session had when it wrote them: a `set` pushes the old
    /// state for undo and forgets redo; an `undo` record holds the state it returned to; a
    /// `redo` record the state it restored.
    pub fn apply(&mut self, op: Op, state: ImageState) {
        let old = std::mem::replace(&mut self.current, state);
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

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
    pub fn undo_target(&self) -> Option<&ImageState> {
        self.undo.last()
    }
    pub fn redo_target(&self) -> Option<&ImageState> {
        self.redo.last()
    }
    pub fn undo_depth(&self) -> usize {
        self.undo.len()
    }
    pub fn redo_depth(&self) -> usize {
        self.redo.len()
    }
}

/// Which way of marking the canvas clicks feed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkMode {
    /// Click the VP, then a second point of the median line below it.
    Points,
    /// Click the two ends of each floor–wall edge, left and right.
    Segments,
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

/// The marks in progress: what the canvas shows and edits. It becomes a journal record as soon
/// as it is complete (VP + median point, or ≥ 1 left and ≥ 1 right edge).
#[derive(Debug, Clone, PartialEq)]
pub struct Draft {
    pub vp: Option<[f64; 2]>,
    pub median: Option<[f64; 2]>,
    pub left: Vec<[f64; 4]>,
    pub right: Vec<[f64; 4]>,
    pub pending: Option<[f64; 2]>,
    pub side: Side,
}

impl Default for Draft {
    fn default() -> Self {
        Draft { vp: None, median: None, left: Vec::new(), right: Vec::new(), pending: None, side: Side::Left }
    }
}

impl Draft {
    /// The draft that shows a saved state (so its handles can be dragged).
    pub fn from_state(state: &ImageState) -> Draft {
        match state {
            ImageState::Annotated(Marks::Points { vp, median }) => {
                Draft { vp: Some(*vp), median: Some(*median), ..Draft::default() }
            }
            ImageState::Annotated(Marks::Segments(s)) => {
                Draft { left: s.left.clone(), right: s.right.clone(), ..Draft::default() }
            }
            _ => Draft::default(),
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

    fn move_handle(&mut self, h: Handle, p: [f64; 2]) {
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
}

/// The VP and a median-line point of some marks, in pixels (segments: least squares, DESIGN §4).
pub fn marks_points(marks: &Marks, height: u32) -> Result<(Pixel, Pixel), String> {
    match marks {
        Marks::Points { vp, median } => Ok((Pixel::new(vp[0], vp[1]), Pixel::new(median[0], median[1]))),
        Marks::Segments(s) => {
            features_from_segments(&s.left, &s.right, &s.ceiling, f64::from(height)).map_err(|e| e.to_string())
        }
    }
}

/// Features and ω of a VP + median point under a profile, as the labeler computes them.
pub fn features_of(
    vp: Pixel,
    median: Pixel,
    meta: &ImageMeta,
    profile: &LabelProfile,
) -> Result<(Features, OmegaCw), ControlError> {
    label_pixels(vp, median, ImageSize::new(meta.width, meta.height), None, profile)
}

/// Counts for the progress bar.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Progress {
    pub annotated: usize,
    pub unreliable: usize,
    pub skipped: usize,
    pub remaining: usize,
}

impl Progress {
    pub fn total(&self) -> usize {
        self.annotated + self.unreliable + self.skipped + self.remaining
    }
    /// Share of images with a decision (annotated or unreliable; skipped ones still wait).
    pub fn fraction_done(&self) -> f32 {
        let t = self.total();
        if t == 0 { 1.0 } else { (self.annotated + self.unreliable) as f32 / t as f32 }
    }
}

/// Annotate-mode session state.
#[derive(Debug)]
pub struct Session {
    pub dir: PathBuf,
    pub annotator: String,
    pub images: Vec<ImageItem>,
    pub histories: Vec<History>,
    pub meta: Vec<Option<ImageMeta>>,
    pub index: usize,
    pub mode: MarkMode,
    pub draft: Draft,
    /// Earlier drafts of the current image, for undoing clicks that are not journaled yet.
    draft_undo: Vec<Draft>,
    journal: JournalWriter,
    pub open_report: OpenReport,
    /// Journal records of images that are not in the folder (kept, not touched).
    pub foreign_records: usize,
    /// The last failure to save, shown until the next successful save.
    pub save_error: Option<String>,
    /// Number of lines this session appended (the "saved" indicator).
    pub saved_count: usize,
    pub profile: LabelProfile,
}

/// List the images under `dir` (recursively, hidden entries skipped), sorted by relative path.
pub fn list_images(dir: &Path) -> Result<Vec<ImageItem>> {
    fn walk(root: &Path, dir: &Path, depth: usize, out: &mut Vec<ImageItem>) -> Result<()> {
        let entries = std::fs::read_dir(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
        for entry in entries {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = entry.path();
            let ft = entry.file_type()?;
            if ft.is_dir() && depth < 8 {
                walk(root, &path, depth + 1, out)?;
            } else if ft.is_file() {
                let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
                if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
                    let rel = path.strip_prefix(root).unwrap_or(&path);
                    let rel = rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
                    out.push(ImageItem { rel, path });
                }
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, 0, &mut out)?;
    out.sort_by(|a, b| a.rel.cmp(&b.rel));
    Ok(out)
}

impl Session {
    /// Open a folder: list its images and replay this annotator's journal records.
    pub fn open(dir: &Path, annotator: &str) -> Result<Session> {
        if !dir.is_dir() {
            bail!("{}: not a folder", dir.display());
        }
        let images = list_images(dir)?;
        let (journal, records, open_report) = JournalWriter::open(dir)?;
        let by_rel: HashMap<&str, usize> = images.iter().enumerate().map(|(i, im)| (im.rel.as_str(), i)).collect();
        let mut histories = vec![History::default(); images.len()];
        let meta: Vec<Option<ImageMeta>> = vec![None; images.len()];
        let mut foreign_records = 0;
        for r in &records {
            if r.annotator != annotator {
                continue;
            }
            match by_rel.get(r.image.as_str()) {
                Some(&i) => histories[i].apply(r.op, ImageState::from_record(r)),
                None => foreign_records += 1,
            }
        }
        let mut s = Session {
            dir: dir.to_path_buf(),
            annotator: annotator.to_string(),
            images,
            histories,
            meta,
            index: 0,
            mode: MarkMode::Points,
            draft: Draft::default(),
            draft_undo: Vec::new(),
            journal,
            open_report,
            foreign_records,
            save_error: None,
            saved_count: 0,
            profile: LabelProfile::paper(),
        };
        // Start where the work is: the first image without a decision.
        if let Some(i) = s.next_unannotated_from(0) {
            s.index = i;
        }
        s.reset_draft();
        Ok(s)
    }

    pub fn journal_path(&self) -> &Path {
        self.journal.path()
    }

    pub fn current(&self) -> &History {
        &self.histories[self.index]
    }

    pub fn current_meta(&self) -> Option<&ImageMeta> {
        self.meta.get(self.index).and_then(|m| m.as_ref())
    }

    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// Rebuild the draft from the saved state of the current image.
    fn reset_draft(&mut self) {
        if self.images.is_empty() {
            return;
        }
        let cur = &self.histories[self.index].current;
        if let ImageState::Annotated(m) = cur {
            self.mode = match m {
                Marks::Points { .. } => MarkMode::Points,
                Marks::Segments(_) => MarkMode::Segments,
            };
        }
        self.draft = Draft::from_state(cur);
        self.draft_undo.clear();
    }

    pub fn go_to(&mut self, index: usize) {
        if index < self.images.len() && index != self.index {
            self.index = index;
            self.reset_draft();
        }
    }

    pub fn next(&mut self) {
        if self.index + 1 < self.images.len() {
            self.go_to(self.index + 1);
        }
    }

    pub fn prev(&mut self) {
        if self.index > 0 {
            self.go_to(self.index - 1);
        }
    }

    /// First image at or after `from` (wrapping) that is neither annotated nor unreliable.
    pub fn next_unannotated_from(&self, from: usize) -> Option<usize> {
        let n = self.images.len();
        (0..n)
            .map(|k| (from + k) % n)
            .find(|&i| matches!(self.histories[i].current, ImageState::Cleared | ImageState::Skipped))
    }

    /// Jump to the next image after this one still waiting for a decision.
    pub fn jump_next_unannotated(&mut self) {
        if self.images.is_empty() {
            return;
        }
        if let Some(i) = self.next_unannotated_from(self.index + 1) {
            self.go_to(i);
        }
    }

    pub fn progress(&self) -> Progress {
        let mut p = Progress::default();
        for h in &self.histories {
            match h.current {
                ImageState::Annotated(_) => p.annotated += 1,
                ImageState::Unreliable => p.unreliable += 1,
                ImageState::Skipped => p.skipped += 1,
                ImageState::Cleared => p.remaining += 1,
            }
        }
        p
    }

    pub fn set_mark_mode(&mut self, mode: MarkMode) {
        if mode != self.mode {
            self.mode = mode;
            self.draft_undo.clear();
            self.draft = match &self.current().current {
                ImageState::Annotated(m) if mode_of(m) == mode => Draft::from_state(&self.current().current),
                _ => Draft::default(),
            };
        }
    }

    pub fn toggle_mark_mode(&mut self) {
        self.set_mark_mode(match self.mode {
            MarkMode::Points => MarkMode::Segments,
            MarkMode::Segments => MarkMode::Points,
        });
    }

    pub fn toggle_side(&mut self) {
        self.draft.side = self.draft.side.other();
    }

    /// A click on the canvas at image pixel `p` (sub-pixel, may lie outside the frame).
    pub fn click(&mut self, p: [f64; 2]) {
        if self.images.is_empty() {
            return;
        }
        self.draft_undo.push(self.draft.clone());
        match self.mode {
            MarkMode::Points => match (self.draft.vp, self.draft.median) {
                (None, _) => self.draft.vp = Some(p),
                (Some(_), None) => self.draft.median = Some(p),
                // Both placed: a click elsewhere starts a fresh pair; the saved one stays until
                // the new pair is complete.
                (Some(_), Some(_)) => {
                    self.draft.vp = Some(p);
                    self.draft.median = None;
                }
            },
            MarkMode::Segments => match self.draft.pending.take() {
                None => self.draft.pending = Some(p),
                Some(a) => {
                    let seg = [a[0], a[1], p[0], p[1]];
                    let side = self.draft.side;
                    if side == Side::Left {
                        self.draft.left.push(seg)
                    } else {
                        self.draft.right.push(seg)
                    }
                    let other_empty = match side {
                        Side::Left => self.draft.right.is_empty(),
                        Side::Right => self.draft.left.is_empty(),
                    };
                    if other_empty {
                        self.draft.side = side.other();
                    }
                }
            },
        }
        self.commit_if_complete();
    }

    /// Start dragging a handle: remembers the draft so the drag can be undone in one step.
    pub fn begin_drag(&mut self) {
        self.draft_undo.push(self.draft.clone());
    }

    /// Move a handle while dragging (not journaled until [`Session::end_drag`]).
    pub fn drag_handle(&mut self, h: Handle, p: [f64; 2]) {
        self.draft.move_handle(h, p);
    }

    /// The drag ended: journal the adjusted marks if they are complete.
    pub fn end_drag(&mut self) {
        if self.draft_undo.last() == Some(&self.draft) {
            self.draft_undo.pop();
        }
        self.commit_if_complete();
    }

    /// Throw away the marks in progress (back to the saved state).
    pub fn cancel_draft(&mut self) {
        self.reset_draft();
    }

    fn commit_if_complete(&mut self) {
        if let Some(marks) = self.draft.marks(self.mode) {
            let state = ImageState::Annotated(marks);
            if state != self.current().current && self.journal_and_apply(Op::Set, state.clone()) {
                // The draft now equals the saved state: further undo goes through the journal.
                self.draft_undo.clear();
                let side = self.draft.side;
                self.draft = Draft::from_state(&state);
                self.draft.side = side;
            }
        }
    }

    /// Mark the current image unreliable / skipped / cleared (journaled at once).
    pub fn set_status(&mut self, state: ImageState) -> bool {
        if self.images.is_empty() || state == self.current().current {
            return false;
        }
        let ok = self.journal_and_apply(Op::Set, state);
        if ok {
            self.reset_draft();
        }
        ok
    }

    /// Undo: first the unsaved clicks of the draft, then the journaled history of the image.
    pub fn undo(&mut self) {
        if self.images.is_empty() {
            return;
        }
        if let Some(d) = self.draft_undo.pop() {
            self.draft = d;
            return;
        }
        if let Some(target) = self.current().undo_target().cloned()
            && self.journal_and_apply(Op::Undo, target)
        {
            self.reset_draft();
        }
    }

    /// Redo the last undone journaled change of the image (discards unsaved clicks).
    pub fn redo(&mut self) {
        if self.images.is_empty() {
            return;
        }
        if let Some(target) = self.current().redo_target().cloned()
            && self.journal_and_apply(Op::Redo, target)
        {
            self.reset_draft();
        }
    }

    /// The journal record that saves `state` for the current image.
    pub fn record_for(&self, state: &ImageState, op: Op) -> Option<AnnotationRecord> {
        let meta = self.current_meta()?;
        let (vp, median, segments) = match state {
            ImageState::Annotated(Marks::Points { vp, median }) => (Some(*vp), Some(*median), None),
            ImageState::Annotated(Marks::Segments(s)) => (None, None, Some(s.clone())),
            _ => (None, None, None),
        };
        Some(AnnotationRecord {
            schema_version: SCHEMA_VERSION,
            image: self.images[self.index].rel.clone(),
            sha256: meta.sha256.clone(),
            width: meta.width,
            height: meta.height,
            annotator: self.annotator.clone(),
            time: now_rfc3339(),
            status: state.status(),
            vp,
            median,
            segments,
            intrinsics: None,
            op,
        })
    }

    /// Append + fsync the record, and only then change the in-memory state: what the UI shows
    /// as saved is on disk.
    fn journal_and_apply(&mut self, op: Op, state: ImageState) -> bool {
        let Some(record) = self.record_for(&state, op) else {
            self.save_error = Some("the image is still loading; try again in a moment".into());
            return false;
        };
        match self.journal.append(&record) {
            Ok(()) => {
                self.histories[self.index].apply(op, state);
                self.save_error = None;
                self.saved_count += 1;
                true
            }
            Err(e) => {
                self.save_error = Some(format!("NOT SAVED: {e:#}"));
                false
            }
        }
    }

    /// VP + median point (pixels) of the draft, or of the draft completed by a hovered point.
    pub fn live_points(&self, hover: Option<[f64; 2]>) -> Option<(Pixel, Pixel)> {
        let meta = self.current_meta()?;
        match self.mode {
            MarkMode::Points => {
                let vp = self.draft.vp?;
                let m = self.draft.median.or(hover)?;
                Some((Pixel::new(vp[0], vp[1]), Pixel::new(m[0], m[1])))
            }
            MarkMode::Segments => {
                let mut d = self.draft.clone();
                if let (Some(a), Some(h)) = (d.pending, hover) {
                    let seg = [a[0], a[1], h[0], h[1]];
                    if d.side == Side::Left { d.left.push(seg) } else { d.right.push(seg) }
                }
                let marks = d.marks(MarkMode::Segments)?;
                marks_points(&marks, meta.height).ok()
            }
        }
    }
}

fn mode_of(m: &Marks) -> MarkMode {
    match m {
        Marks::Points { .. } => MarkMode::Points,
        Marks::Segments(_) => MarkMode::Segments,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(a: f64) -> ImageState {
        ImageState::Annotated(Marks::Points { vp: [a, 1.0], median: [a, 9.0] })
    }

    #[test]
    fn history_replay_rebuilds_undo_and_redo_stacks() {
        // Live: set A, set B, undo (→A), undo (→Cleared), redo (→A).
        let mut h = History::default();
        h.apply(Op::Set, pts(1.0));
        h.apply(Op::Set, pts(2.0));
        h.apply(Op::Undo, pts(1.0));
        h.apply(Op::Undo, ImageState::Cleared);
        h.apply(Op::Redo, pts(1.0));
        assert_eq!(h.current, pts(1.0));
        assert_eq!(h.undo_target(), Some(&ImageState::Cleared));
        assert_eq!(h.redo_target(), Some(&pts(2.0)));
        assert_eq!((h.undo_depth(), h.redo_depth()), (1, 1));
        // A new set forgets the redo branch.
        h.apply(Op::Set, pts(3.0));
        assert!(!h.can_redo());
        assert_eq!(h.undo_target(), Some(&pts(1.0)));
    }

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
}
