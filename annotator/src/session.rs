//! The annotate-mode state, apart from any drawing: one [`Entry`] per image of the folder (its
//! saved state and undo/redo [`History`], what the loader found, its proposal, the other
//! annotators' marks, the active time spent on it), the [`Draft`] in progress, and the journal
//! every confirmed change goes through. Tests drive this state through the UI; nothing here
//! knows about egui.

pub use crate::draft::{Draft, Handle, MarkMode, Side};
pub use crate::history::{History, ImageState, Saved};
use crate::journal::{JournalWriter, OpenReport, now_rfc3339};
use crate::lock::{FolderLock, Holder, lock_folder};
use crate::proposal::{Proposal, read_proposals};
use anyhow::{Result, bail};
use corridor_core::camera::{ImageSize, Pixel};
use corridor_core::control::{ControlError, Features, LabelProfile, OmegaCw, label_pixels};
use corridor_core::label::marks_pixels;
use corridor_schema::{AnnotationRecord, Marks, Op, Origin, SCHEMA_VERSION};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub use corridor_schema::folder::{FolderImage as ImageItem, IMAGE_EXTENSIONS, list_images};

/// A pause between two inputs longer than this counts as this much active time: a coffee break
/// with the window open does not inflate `elapsed_ms`.
pub const IDLE_CAP: Duration = Duration::from_secs(30);

/// What the journal needs to know about an image's file, filled in by the loader.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageMeta {
    pub sha256: String,
    pub width: u32,
    pub height: u32,
}

/// One image of the folder and everything the session knows about it.
#[derive(Debug, Clone)]
pub struct Entry {
    image: ImageItem,
    history: History,
    meta: Option<ImageMeta>,
    load_error: Option<String>,
    proposal: Option<Proposal>,
    /// The current state of every other annotator's marks of this image (the review grid).
    others: BTreeMap<String, ImageState>,
    /// Active time this annotator spent on the image, over every visit and session.
    active: Duration,
}

impl Entry {
    fn new(image: ImageItem) -> Entry {
        Entry {
            image,
            history: History::default(),
            meta: None,
            load_error: None,
            proposal: None,
            others: BTreeMap::new(),
            active: Duration::ZERO,
        }
    }
    /// Path relative to the folder, as the journal stores it.
    pub fn rel(&self) -> &str {
        &self.image.rel
    }
    pub fn path(&self) -> &Path {
        &self.image.path
    }
    pub fn history(&self) -> &History {
        &self.history
    }
    pub fn state(&self) -> &ImageState {
        self.history.state()
    }
    pub fn meta(&self) -> Option<&ImageMeta> {
        self.meta.as_ref()
    }
    /// Why the image could not be decoded, naming the file.
    pub fn load_error(&self) -> Option<&str> {
        self.load_error.as_deref()
    }
    /// The proposal, if one was made for this very file (or the file's hash is not known yet).
    pub fn proposal(&self) -> Option<&Proposal> {
        let p = self.proposal.as_ref()?;
        match &self.meta {
            Some(m) if !p.matches(&m.sha256) => None,
            _ => Some(p),
        }
    }
    /// A proposal computed on another version of the file (the photo was replaced since).
    pub fn stale_proposal(&self) -> bool {
        matches!((&self.proposal, &self.meta), (Some(p), Some(m)) if !p.matches(&m.sha256))
    }
    pub fn others(&self) -> &BTreeMap<String, ImageState> {
        &self.others
    }
    /// Active milliseconds so far, rounded up (any time spent counts as at least 1 ms).
    pub fn active_ms(&self) -> u64 {
        u64::try_from(self.active.as_micros().div_ceil(1000)).unwrap_or(u64::MAX)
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

/// The VP and a median-line point of some marks, in pixels (segments: least squares, DESIGN §4).
pub fn marks_points(marks: &Marks, height: u32) -> Result<(Pixel, Pixel), String> {
    marks_pixels(marks, height)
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
    dir: PathBuf,
    annotator: String,
    entries: Vec<Entry>,
    index: usize,
    mode: MarkMode,
    draft: Draft,
    /// Earlier drafts of the current image, for undoing clicks that are not journaled yet.
    draft_undo: Vec<Draft>,
    journal: JournalWriter,
    open_report: OpenReport,
    /// Journal records of images that are not in the folder (kept, not touched).
    foreign_records: usize,
    /// Photos of the folder in a format we do not decode (HEIC …), said on screen.
    undecoded_note: Option<String>,
    /// The last failure to save, shown until the next successful save.
    save_error: Option<String>,
    /// A hint for the last key that could do nothing (e.g. Enter with nothing to accept).
    notice: Option<String>,
    /// Number of lines this session appended (the "saved" indicator).
    saved_count: usize,
    profile: LabelProfile,
    proposal_problems: Vec<String>,
    /// Last moment active time was counted up to; `None` while paused (window unfocused).
    clock: Option<Instant>,
    lock: FolderLock,
}

impl Session {
    /// Open a folder: take the (folder, annotator) lock, list the images, replay the journal
    /// and read the proposals.
    pub fn open(dir: &Path, annotator: &str) -> Result<Session> {
        if !dir.is_dir() {
            bail!("{}: not a folder", dir.display());
        }
        let lock = lock_folder(dir, annotator)?;
        let listing = list_images(dir)?;
        let undecoded_note = listing.undecoded_note();
        let mut entries: Vec<Entry> = listing.images.into_iter().map(Entry::new).collect();
        let (journal, records, open_report) = JournalWriter::open(dir)?;
        let by_rel: HashMap<String, usize> =
            entries.iter().enumerate().map(|(i, e)| (e.image.rel.clone(), i)).collect();
        let mut foreign_records = 0;
        for r in &records {
            let Some(&i) = by_rel.get(r.image.as_str()) else {
                if r.annotator == annotator {
                    foreign_records += 1;
                }
                continue;
            };
            let e = &mut entries[i];
            if r.annotator == annotator {
                e.history.apply_record(r);
                if let Some(ms) = r.elapsed_ms {
                    e.active = Duration::from_millis(ms);
                }
            } else {
                e.others.insert(r.annotator.clone(), ImageState::from_record(r));
            }
        }
        let proposals = read_proposals(dir);
        for (rel, p) in proposals.by_image {
            if let Some(&i) = by_rel.get(&rel) {
                entries[i].proposal = Some(p);
            }
        }
        let mut s = Session {
            dir: dir.to_path_buf(),
            annotator: annotator.to_string(),
            entries,
            index: 0,
            mode: MarkMode::Points,
            draft: Draft::default(),
            draft_undo: Vec::new(),
            journal,
            open_report,
            foreign_records,
            undecoded_note,
            save_error: None,
            notice: None,
            saved_count: 0,
            profile: LabelProfile::paper(),
            proposal_problems: proposals.problems,
            clock: Some(Instant::now()),
            lock,
        };
        // Start where the work is: the first image without a decision.
        if let Some(i) = s.next_unannotated_from(0) {
            s.index = i;
        }
        s.reset_draft();
        Ok(s)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
    pub fn annotator(&self) -> &str {
        &self.annotator
    }
    pub fn journal_path(&self) -> &Path {
        self.journal.path()
    }
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }
    pub fn entry(&self, i: usize) -> &Entry {
        &self.entries[i]
    }
    /// Index of the image on screen.
    pub fn index(&self) -> usize {
        self.index
    }
    pub fn current_entry(&self) -> &Entry {
        &self.entries[self.index]
    }
    pub fn current(&self) -> &History {
        &self.entries[self.index].history
    }
    pub fn current_meta(&self) -> Option<&ImageMeta> {
        self.entries.get(self.index).and_then(|e| e.meta.as_ref())
    }
    pub fn mode(&self) -> MarkMode {
        self.mode
    }
    pub fn draft(&self) -> &Draft {
        &self.draft
    }
    pub fn open_report(&self) -> &OpenReport {
        &self.open_report
    }
    pub fn foreign_records(&self) -> usize {
        self.foreign_records
    }
    /// "3 photos left out (IMG_0001.HEIC and 2 more): …" when the folder holds HEIC, AVIF or raw files.
    pub fn undecoded_note(&self) -> Option<&str> {
        self.undecoded_note.as_deref()
    }
    pub fn save_error(&self) -> Option<&str> {
        self.save_error.as_deref()
    }
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }
    pub fn saved_count(&self) -> usize {
        self.saved_count
    }
    pub fn profile(&self) -> &LabelProfile {
        &self.profile
    }
    pub fn proposal_problems(&self) -> &[String] {
        &self.proposal_problems
    }
    /// The earlier window whose dead lock this session took over, if any.
    pub fn took_over_lock(&self) -> Option<&Holder> {
        self.lock.took_over.as_ref()
    }

    /// The loader decoded image `i`.
    pub fn set_meta(&mut self, i: usize, meta: ImageMeta) {
        let Some(e) = self.entries.get_mut(i) else { return };
        e.meta = Some(meta);
        e.load_error = None;
        if i == self.index && self.draft.is_empty() && self.draft_undo.is_empty() {
            self.offer_proposal(true);
        }
    }

    /// The loader could not decode image `i`: `error` names the file; `meta` is what its header
    /// and bytes still tell (size, hash), enough to journal it as unreliable or skipped.
    pub fn set_load_error(&mut self, i: usize, error: String, meta: Option<ImageMeta>) {
        let Some(e) = self.entries.get_mut(i) else { return };
        e.load_error = Some(error);
        e.meta = meta;
    }

    /// Count active time on the current image up to `now` (called every frame and before
    /// every record).
    pub fn tick(&mut self, now: Instant) {
        if let (Some(last), Some(e)) = (self.clock, self.entries.get_mut(self.index)) {
            e.active += now.saturating_duration_since(last).min(IDLE_CAP);
        }
        self.clock = Some(now);
    }

    /// Stop counting (the window lost focus); the next [`Session::tick`] starts again.
    pub fn pause_clock(&mut self) {
        self.clock = None;
    }

    /// Rebuild the draft from the saved state of the current image, offering its proposal.
    fn reset_draft(&mut self) {
        if self.entries.is_empty() {
            return;
        }
        let h = &self.entries[self.index].history;
        if let ImageState::Annotated(m) = h.state() {
            self.mode = MarkMode::of(m);
        }
        self.draft = Draft::from_state(h.state(), h.origin());
        self.draft_undo.clear();
        self.offer_proposal(true);
    }

    /// Show the proposal as the draft of an undecided image (dashed on the canvas); `switch`
    /// lets it turn edge marking back to points.
    fn offer_proposal(&mut self, switch: bool) {
        let e = &self.entries[self.index];
        if e.state().is_decided() || !self.draft.is_empty() || e.meta.is_none() {
            return;
        }
        if let Some(Proposal { state: ImageState::Annotated(m), .. }) = e.proposal()
            && (switch || self.mode == MarkMode::Points)
        {
            self.mode = MarkMode::Points;
            self.draft = Draft::from_marks(m, Origin::Proposal);
        }
    }

    /// The proposal on offer: the image is undecided, the proposal is for this file, and the
    /// annotator has not started own marks or moved a handle.
    pub fn offered_proposal(&self) -> Option<&Proposal> {
        let e = self.entries.get(self.index)?;
        e.meta.as_ref()?;
        let p = e.proposal()?;
        if e.state().is_decided() {
            return None;
        }
        match &p.state {
            ImageState::Annotated(m) => (self.draft.origin == Origin::Proposal
                && self.draft.marks(MarkMode::Points).as_ref() == Some(m))
            .then_some(p),
            ImageState::Unreliable => self.draft.is_empty().then_some(p),
            _ => None,
        }
    }

    pub fn go_to(&mut self, index: usize) {
        if index < self.entries.len() && index != self.index {
            self.tick(Instant::now());
            self.index = index;
            self.notice = None;
            // A refused save was this image's (its change was not applied): shown on the next
            // image it read as that one not saving.
            self.save_error = None;
            self.reset_draft();
        }
    }

    pub fn next(&mut self) {
        if self.index + 1 < self.entries.len() {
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
        let n = self.entries.len();
        (0..n).map(|k| (from + k) % n).find(|&i| !self.entries[i].state().is_decided())
    }

    /// Jump to the next image after this one still waiting for a decision.
    pub fn jump_next_unannotated(&mut self) {
        if self.entries.is_empty() {
            return;
        }
        if let Some(i) = self.next_unannotated_from(self.index + 1) {
            self.go_to(i);
        }
    }

    pub fn progress(&self) -> Progress {
        let mut p = Progress::default();
        for e in &self.entries {
            match e.state() {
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
            let h = self.current();
            self.draft = match h.state() {
                ImageState::Annotated(m) if MarkMode::of(m) == mode => Draft::from_state(h.state(), h.origin()),
                _ => Draft::default(),
            };
            self.offer_proposal(false);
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

    /// A click on the canvas at image pixel `p` (sub-pixel, may lie outside the frame). A click
    /// always starts or continues the annotator's own marks (a shown proposal gives way).
    pub fn click(&mut self, p: [f64; 2]) {
        if self.entries.is_empty() {
            return;
        }
        self.draft_undo.push(self.draft.clone());
        self.draft.click(self.mode, p);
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

    /// Throw away the marks in progress (back to the saved state, or the proposal).
    pub fn cancel_draft(&mut self) {
        self.reset_draft();
    }

    fn commit_if_complete(&mut self) {
        let Some(marks) = self.draft.marks(self.mode) else { return };
        // A proposal shown unchanged is saved only by accepting it (Enter).
        if self.draft.origin == Origin::Proposal {
            return;
        }
        let saved = Saved::new(ImageState::Annotated(marks), self.draft.origin);
        if &saved.state != self.current().state() && self.journal_and_apply(Op::Set, saved.clone()) {
            // The draft now equals the saved state: further undo goes through the journal.
            self.draft_undo.clear();
            let side = self.draft.side;
            self.draft = Draft::from_state(&saved.state, saved.origin);
            self.draft.side = side;
        }
    }

    /// Mark the current image unreliable / skipped / cleared (journaled at once).
    pub fn set_status(&mut self, state: ImageState) -> bool {
        if self.entries.is_empty() || &state == self.current().state() {
            return false;
        }
        let ok = self.journal_and_apply(Op::Set, Saved::new(state, Origin::Human));
        if ok {
            self.reset_draft();
        }
        ok
    }

    /// S, "skip for now and go on": an undecided image is journaled `skipped` (to come back
    /// to); an image already marked or flagged unreliable is only left — journaling `skipped`
    /// there replaced the decision (the last record wins) while the annotator meant to move on.
    /// Goes to the next image unless the journal refused the write.
    pub fn skip(&mut self) {
        let decided = self.current_state().is_some_and(ImageState::is_decided);
        if decided || self.set_status(ImageState::Skipped) || self.current_state() == Some(&ImageState::Skipped) {
            self.next();
        }
    }

    fn current_state(&self) -> Option<&ImageState> {
        (!self.entries.is_empty()).then(|| self.current().state())
    }

    /// Enter: accept the proposal on offer unchanged (`origin: "proposal"`) and go to the next
    /// image without a decision; on an image already decided, just go on. Returns whether
    /// anything happened.
    pub fn accept(&mut self) -> bool {
        if self.entries.is_empty() {
            return false;
        }
        if let Some(p) = self.offered_proposal().cloned() {
            if !self.journal_and_apply(Op::Set, Saved::new(p.state, Origin::Proposal)) {
                return false;
            }
            self.reset_draft();
            self.jump_next_unannotated();
            return true;
        }
        if self.current().state().is_decided() {
            self.jump_next_unannotated();
            return true;
        }
        self.notice = Some(if self.current_entry().stale_proposal() {
            "the proposal is for an older version of this file (rerun `corridor propose`): click the VP yourself".into()
        } else {
            "nothing to accept: no proposal for this image; click the VP, or press U / S".into()
        });
        false
    }

    /// Put the proposal on offer aside so clicks start own marks anywhere, also on its handles
    /// (Delete; undo brings it back). Returns whether a proposal was on offer.
    pub fn dismiss_proposal(&mut self) -> bool {
        if self.offered_proposal().is_none() {
            return false;
        }
        self.draft_undo.push(self.draft.clone());
        self.draft = Draft::default();
        true
    }

    /// Undo: first the unsaved clicks of the draft, then the journaled history of the image.
    pub fn undo(&mut self) {
        if self.entries.is_empty() {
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
        if self.entries.is_empty() {
            return;
        }
        if let Some(target) = self.current().redo_target().cloned()
            && self.journal_and_apply(Op::Redo, target)
        {
            self.reset_draft();
        }
    }

    /// The journal record that saves `saved` for the current image.
    pub fn record_for(&self, saved: &Saved, op: Op) -> Option<AnnotationRecord> {
        let e = &self.entries[self.index];
        let meta = e.meta.as_ref()?;
        let (vp, median, segments) = match &saved.state {
            ImageState::Annotated(Marks::Points { vp, median }) => (Some(*vp), Some(*median), None),
            ImageState::Annotated(Marks::Segments(s)) => (None, None, Some(s.clone())),
            _ => (None, None, None),
        };
        // Own marks say `human`; an own status needs no origin; an accepted proposal always says so.
        let annotated = matches!(saved.state, ImageState::Annotated(_));
        let origin = (annotated || saved.origin != Origin::Human).then_some(saved.origin);
        Some(AnnotationRecord {
            schema_version: SCHEMA_VERSION,
            image: e.image.rel.clone(),
            sha256: meta.sha256.clone(),
            width: meta.width,
            height: meta.height,
            annotator: self.annotator.clone(),
            time: now_rfc3339(),
            status: saved.state.status(),
            vp,
            median,
            segments,
            intrinsics: None,
            op,
            origin,
            elapsed_ms: Some(e.active_ms()),
            partial: None,
        })
    }

    /// Append + fsync the record, and only then change the in-memory state: what the UI shows
    /// as saved is on disk.
    fn journal_and_apply(&mut self, op: Op, saved: Saved) -> bool {
        self.tick(Instant::now());
        self.notice = None;
        let Some(record) = self.record_for(&saved, op) else {
            let e = self.current_entry();
            self.save_error = Some(match e.load_error() {
                Some(err) => format!("NOT SAVED: the image's size is unknown ({err}); remove or replace the file"),
                None => "the image is still loading; try again in a moment".into(),
            });
            return false;
        };
        match self.journal.append(&record) {
            Ok(()) => {
                self.entries[self.index].history.apply(op, saved);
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
        let d = match hover {
            Some(h) => self.draft.with_hover(self.mode, h),
            None => self.draft.clone(),
        };
        marks_points(&d.marks(self.mode)?, meta.height).ok()
    }

    /// Re-read the other annotators' marks from the journal (they may be working right now).
    pub fn reload_others(&mut self) {
        let Ok(j) = corridor_schema::read_journal(self.journal.path()) else { return };
        let by_rel: HashMap<&str, usize> = self.entries.iter().enumerate().map(|(i, e)| (e.rel(), i)).collect();
        let mut others: Vec<BTreeMap<String, ImageState>> = vec![BTreeMap::new(); self.entries.len()];
        for (_, r) in &j.records {
            if r.annotator != self.annotator
                && let Some(&i) = by_rel.get(r.image.as_str())
            {
                others[i].insert(r.annotator.clone(), ImageState::from_record(r));
            }
        }
        for (e, o) in self.entries.iter_mut().zip(others) {
            e.others = o;
        }
    }
}
