//! Annotate mode on screen: toolbar with progress, the canvas (or the review grid, key G), and
//! a side panel with the live features and ω and the proposal on offer. All state changes go
//! through [`Session`]; this file only draws and routes.

use crate::canvas::{self, CanvasEvent, CanvasInput, Interaction, ProposalOverlay, View};
use crate::draft::{MarkMode, Side};
use crate::help::{self, Action};
use crate::history::ImageState;
use crate::journal::JOURNAL_FILE;
use crate::loader::{Loader, TextureCache, prefetch_order};
use crate::session::{IMAGE_EXTENSIONS, Session, features_of, marks_points};
use crate::view_grid::GridView;
use corridor_schema::{Marks, Origin};
use egui::{Color32, RichText};
use std::sync::Arc;
use std::time::Instant;

/// Decoded images kept as textures: current, two ahead, one behind, and one spare.
pub const CACHE_IMAGES: usize = 5;
/// Full-resolution tiles (1024², 4 MB) uploaded per frame: keeps every frame short.
pub const TILES_PER_FRAME: usize = 1;
/// Worker threads decoding images.
pub const DECODE_THREADS: usize = 2;

/// Time from pressing "next" to the new image being drawn.
#[derive(Debug, Default, Clone)]
pub struct SwitchClock {
    started: Option<(usize, Instant)>,
    /// Every measured switch (ms), for the side panel and the switch-time benchmark.
    pub samples_ms: Vec<f64>,
    /// Worker time of every decode (decode + hash + pixel conversion), ms.
    pub decode_ms: Vec<f64>,
}

impl SwitchClock {
    pub fn last_ms(&self) -> Option<f64> {
        self.samples_ms.last().copied()
    }
}

pub struct AnnotateView {
    pub session: Session,
    loader: Option<Loader>,
    textures: TextureCache,
    pub view: View,
    inter: Interaction,
    pub switch: SwitchClock,
    /// Where the canvas was last drawn (tests and the screenshot script aim clicks with it).
    pub last_canvas_rect: Option<egui::Rect>,
    shown_index: Option<usize>,
    hover: Option<[f64; 2]>,
    last_hover_screen: Option<egui::Pos2>,
    /// Screen pixels per image pixel of the last frame (the side panel's real zoom).
    pub last_scale: Option<f64>,
    /// The review grid, while it is open.
    pub grid: Option<GridView>,
}

impl AnnotateView {
    pub fn new(session: Session) -> Self {
        AnnotateView {
            session,
            loader: None,
            textures: TextureCache::new(CACHE_IMAGES),
            view: View::default(),
            inter: Interaction::default(),
            switch: SwitchClock::default(),
            last_canvas_rect: None,
            shown_index: None,
            hover: None,
            last_hover_screen: None,
            last_scale: None,
            grid: None,
        }
    }

    /// Whether the current image is decoded and on screen (its marks can be saved).
    pub fn current_ready(&self) -> bool {
        self.session.current_meta().is_some() && self.shown_index == Some(self.session.index())
    }

    pub fn cached_textures(&self) -> usize {
        self.textures.len()
    }

    fn pump_loader(&mut self, ctx: &egui::Context) {
        if self.session.is_empty() {
            return;
        }
        let loader = self.loader.get_or_insert_with(|| {
            let paths = self.session.entries().iter().map(|e| e.path().to_path_buf()).collect();
            let ctx = ctx.clone();
            Loader::new(paths, DECODE_THREADS, Arc::new(move || ctx.request_repaint()))
        });
        let keep = prefetch_order(self.session.index(), self.session.len());
        for done in loader.poll() {
            let index = done.0;
            match &done.1 {
                Ok(d) => {
                    self.switch.decode_ms.push(d.decode_ms);
                    if crate::app::trace_enabled() {
                        eprintln!("decode_ms {:.1} image {index}", d.decode_ms);
                    }
                }
                Err(f) => self.session.set_load_error(index, f.message.clone(), f.meta.clone()),
            }
            if let Some(meta) = self.textures.insert(ctx, done, &keep) {
                self.session.set_meta(index, meta);
            }
        }
        let max_side = ctx.input(|i| i.max_texture_side);
        let textures = &self.textures;
        loader.want(&keep, &|i| textures.contains(i), max_side);
        if self.textures.upload(ctx, &keep, TILES_PER_FRAME) {
            ctx.request_repaint();
        }
    }

    fn apply(&mut self, action: Action, help_open: &mut bool) {
        if let Some(grid) = &mut self.grid {
            // The grid takes only its own keys; marks are made on the canvas.
            match action {
                Action::ReviewGrid | Action::CancelDraft => self.grid = None,
                Action::GridSort => grid.next_sort(),
                Action::Help => *help_open = !*help_open,
                _ => {}
            }
            return;
        }
        let s = &mut self.session;
        match action {
            Action::Next => s.next(),
            Action::Prev => s.prev(),
            Action::NextUnannotated => s.jump_next_unannotated(),
            Action::Unreliable => {
                if s.set_status(ImageState::Unreliable) || s.current().state() == &ImageState::Unreliable {
                    s.next();
                }
            }
            Action::Skip => s.skip(),
            Action::Clear => {
                if !s.dismiss_proposal() {
                    s.set_status(ImageState::Cleared);
                }
            }
            Action::Undo => s.undo(),
            Action::Redo => s.redo(),
            Action::ToggleMarkMode => s.toggle_mark_mode(),
            Action::ToggleSide => s.toggle_side(),
            Action::CancelDraft => {
                if *help_open {
                    *help_open = false;
                } else {
                    s.cancel_draft();
                }
            }
            Action::ZoomReset => self.view.reset(),
            Action::ZoomIn | Action::ZoomOut => {
                if let (Some(rect), Some(meta)) = (self.last_canvas_rect, s.current_meta()) {
                    let at = self.last_hover_screen.unwrap_or(rect.center());
                    let f = if action == Action::ZoomIn { 2f64.sqrt() } else { 1.0 / 2f64.sqrt() };
                    self.view.zoom_at(rect, [meta.width, meta.height], at, f);
                }
            }
            Action::Help => *help_open = !*help_open,
            Action::Accept => {
                s.accept();
            }
            Action::ReviewGrid => {
                s.reload_others();
                self.grid = Some(GridView::default());
            }
            Action::GridSort | Action::Left | Action::Right | Action::Unsure => {}
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, help_open: &mut bool) {
        let ctx = ui.ctx().clone();
        // Active time: every frame counts the time since the last one (capped), except across
        // a spell without focus.
        let (focused, refocused) =
            ctx.input(|i| (i.focused, i.events.iter().any(|e| matches!(e, egui::Event::WindowFocused(true)))));
        if refocused || !focused {
            self.session.pause_clock();
        }
        if focused {
            self.session.tick(Instant::now());
        }
        self.pump_loader(&ctx);
        for a in help::pressed(ui, help::ANNOTATE_KEYS) {
            self.apply(a, help_open);
        }
        let index = self.session.index();
        if self.shown_index != Some(index) && !self.session.is_empty() {
            // A new image: fit it, and start the switch clock if it isn't on screen yet.
            if self.switch.started.map(|(i, _)| i) != Some(index) {
                self.switch.started = Some((index, Instant::now()));
                self.view.reset();
                self.inter = Interaction::default();
            }
        }
        // Ask for the new image at once rather than next frame.
        self.pump_loader(&ctx);

        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        egui::Panel::right("side").default_size(280.0).resizable(true).show(ui, |ui| self.side_panel(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_line(ui));
        if let Some(grid) = &mut self.grid {
            let mut picked = None;
            egui::CentralPanel::default().show(ui, |ui| picked = grid.ui(ui, &mut self.session));
            if let Some(i) = picked {
                self.grid = None;
                self.session.go_to(i);
            }
        } else {
            egui::CentralPanel::no_frame().show(ui, |ui| self.canvas(ui));
        }

        if *help_open {
            help::overlay(&ctx, "Keys — annotate", help::ANNOTATE_KEYS, help::ANNOTATE_MOUSE, JOURNAL_FILE, help_open);
        }
    }

    /// The label of the proposal on offer: who proposed it and its ω.
    fn proposal_overlay(s: &Session) -> Option<ProposalOverlay<'_>> {
        let p = s.offered_proposal()?;
        let ImageState::Annotated(m) = &p.state else { return None };
        let meta = s.current_meta()?;
        let omega = marks_points(m, meta.height).ok().and_then(|(vp, md)| features_of(vp, md, meta, s.profile()).ok());
        let missing = if p.partial.is_some() { ", θ_v missing" } else { "" };
        let label = match omega {
            Some((_, w)) => format!("proposal ({}) ω {:+.3}{missing} · Enter accepts", p.by, w.0),
            None => format!("proposal ({}){missing} · Enter accepts", p.by),
        };
        Some(ProposalOverlay { label, edges: p.edges.as_ref() })
    }

    fn canvas(&mut self, ui: &mut egui::Ui) {
        let index = self.session.index();
        let meta = self.session.current_meta().cloned();
        let live = self.session.live_points(self.hover);
        let placeholder = match self.textures.errors.get(&index) {
            Some(e) if meta.is_some() => format!(
                "cannot show this image: {e}\n\nU: mark it unreliable · S: skip it · Right arrow: next image. \
                 Or replace the file and reopen the folder."
            ),
            Some(e) => format!(
                "cannot show this image: {e}\n\nIts size cannot be read either, so it cannot be marked: \
                 Right arrow: next image; remove or replace the file and reopen the folder."
            ),
            None if self.session.is_empty() => format!(
                "no images in this folder (read: {}){}",
                IMAGE_EXTENSIONS.join(", "),
                self.session.undecoded_note().map(|n| format!("\n\n{n}")).unwrap_or_default()
            ),
            None => "loading…".to_string(),
        };
        let texture = if meta.is_some() { self.textures.get(index).cloned() } else { None };
        let proposal = Self::proposal_overlay(&self.session);
        let input = CanvasInput {
            image: texture.as_ref(),
            size: texture.as_ref().map(|t| t.size),
            draft: Some(self.session.draft()),
            mode: self.session.mode(),
            live,
            editable: true,
            placeholder: &placeholder,
            proposal,
        };
        let out = canvas::show(ui, &mut self.view, &mut self.inter, &input);
        self.last_canvas_rect = Some(out.rect);
        self.last_scale = out.mapping.map(|m| m.scale * f64::from(ui.ctx().pixels_per_point()));
        self.hover = out.hover_image;
        self.last_hover_screen = ui.input(|i| i.pointer.hover_pos()).filter(|p| out.rect.contains(*p));
        if texture.is_some() && self.shown_index != Some(index) {
            self.shown_index = Some(index);
            // For annotator/scripts/screenshot.sh, which aims real clicks at image pixels.
            if std::env::var_os("CORRIDOR_ANNOTATOR_PRINT_CANVAS").is_some()
                && let Some(m) = &meta
            {
                let r = out.rect;
                eprintln!("canvas {} {} {} {} image {} {}", r.min.x, r.min.y, r.max.x, r.max.y, m.width, m.height);
            }
            if let Some((i, t0)) = self.switch.started.take()
                && i == index
            {
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                self.switch.samples_ms.push(ms);
                if crate::app::trace_enabled() {
                    eprintln!("switch_ms {ms:.1} image {index}");
                }
            }
        }
        for e in out.events {
            match e {
                CanvasEvent::Click(p) => self.session.click(p),
                CanvasEvent::BeginDrag(_) => self.session.begin_drag(),
                CanvasEvent::Drag(h, p) => self.session.drag_handle(h, p),
                CanvasEvent::EndDrag => self.session.end_drag(),
            }
        }
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        let p = self.session.progress();
        ui.horizontal(|ui| {
            ui.strong("corridor-annotator");
            ui.label(format!("· {} · annotator {}", self.session.dir().display(), self.session.annotator()));
        });
        let text = format!(
            "done {} · unreliable {} · skipped {} · remaining {}  (of {})",
            p.annotated,
            p.unreliable,
            p.skipped,
            p.remaining,
            p.total()
        );
        ui.add(egui::ProgressBar::new(p.fraction_done()).text(text));
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        let s = &self.session;
        if s.is_empty() {
            ui.label("No images.");
            if let Some(n) = s.undecoded_note() {
                ui.colored_label(Color32::YELLOW, n);
            }
            return;
        }
        let e = s.current_entry();
        ui.heading(format!("Image {} / {}", s.index() + 1, s.len()));
        ui.label(RichText::new(e.rel()).monospace());
        if let Some(m) = s.current_meta() {
            ui.label(format!("{} × {} px", m.width, m.height));
        }
        if let Some(err) = e.load_error() {
            ui.colored_label(Color32::from_rgb(255, 110, 90), format!("cannot decode: {err}"));
        }
        ui.separator();
        let h = s.current();
        let status = match h.state() {
            ImageState::Cleared => "not annotated".to_string(),
            ImageState::Annotated(Marks::Points { .. }) => "annotated (VP + median point)".into(),
            ImageState::Annotated(Marks::Segments(_)) => "annotated (floor–wall edges)".into(),
            ImageState::Unreliable => "UNRELIABLE".into(),
            ImageState::Skipped => "skipped".into(),
        };
        let origin = match (h.state(), h.origin()) {
            (ImageState::Annotated(_), Origin::Proposal) => " — proposal accepted",
            (ImageState::Annotated(_), Origin::ProposalEdited) => " — edited proposal",
            _ => "",
        };
        ui.label(RichText::new(format!("Saved: {status}{origin}")).strong());
        match s.save_error() {
            Some(e) => {
                ui.colored_label(Color32::RED, e);
            }
            None if s.saved_count() > 0 => {
                ui.colored_label(Color32::LIGHT_GREEN, format!("{} change(s) saved and fsync'd", s.saved_count()));
            }
            None => {}
        }
        if let Some(n) = s.notice() {
            ui.colored_label(Color32::YELLOW, n);
        }
        ui.label(format!("undo {} · redo {}", h.undo_depth(), h.redo_depth()));
        ui.label(format!("active time on this image {:.1} s", e.active_ms() as f64 / 1e3));
        ui.separator();
        self.proposal_panel(ui);
        let s = &self.session;
        let d = s.draft();
        let mode = match s.mode() {
            MarkMode::Points => "VP + median point".to_string(),
            MarkMode::Segments => {
                format!("floor–wall edges, now: {} (Tab)", if d.side == Side::Left { "LEFT" } else { "RIGHT" })
            }
        };
        ui.label(format!("Marking (M): {mode}"));
        let next = match s.mode() {
            MarkMode::Points if s.offered_proposal().is_some() => {
                "Enter accepts the dashed proposal; drag a handle to adjust it; a click starts your own"
            }
            MarkMode::Points => match (d.vp, d.median) {
                (None, _) => "click the vanishing point",
                (Some(_), None) => "click a point on the median line below the VP",
                _ => "drag a handle to adjust; a click starts a new pair",
            },
            MarkMode::Segments => match d.pending {
                None => "click the first end of an edge",
                Some(_) => "click the second end of the edge",
            },
        };
        ui.label(RichText::new(next).italics());
        ui.separator();
        ui.strong("Features (paper profile)");
        match (s.live_points(self.hover), s.current_meta()) {
            (Some((vp, med)), Some(meta)) => {
                ui.monospace(format!("VP      ({:.2}, {:.2})", vp.u, vp.v));
                ui.monospace(format!("median  ({:.2}, {:.2})", med.u, med.v));
                match features_of(vp, med, meta, s.profile()) {
                    Ok((f, w)) => {
                        ui.monospace(format!("x_v   {:+.6}", f.x_v));
                        ui.monospace(format!("θ_v   {:+.6} rad", f.theta_v));
                        ui.monospace(format!("ρ     {:+.6}", f.rho));
                        ui.monospace(RichText::new(format!("ω     {:+.6} rad/s", w.0)).strong());
                        ui.label(if w.0 > 0.0 {
                            "-> turn right (clockwise)"
                        } else {
                            "<- turn left (counter-clockwise)"
                        });
                    }
                    Err(e) => {
                        ui.colored_label(Color32::YELLOW, e.to_string());
                    }
                }
            }
            _ => {
                ui.label("—");
            }
        }
        ui.separator();
        // The real scale: 100% is one image pixel per screen pixel (zoom 1 is "fit").
        match self.last_scale {
            Some(k) => ui.label(format!("zoom {:.0}% ({:.2}× fit)", k * 100.0, self.view.zoom)),
            None => ui.label(format!("zoom {:.2}× fit", self.view.zoom)),
        };
        if let Some(p) = self.hover {
            ui.monospace(format!("cursor ({:.2}, {:.2})", p[0], p[1]));
        }
        if let Some(ms) = self.switch.last_ms() {
            ui.label(format!("last switch {ms:.0} ms"));
        }
        // A torn last line is among the problems, named "record cut short" with its line.
        let r = s.open_report();
        for p in r
            .problems
            .iter()
            .map(String::as_str)
            .chain(s.undecoded_note())
            .chain(s.proposal_problems().iter().map(String::as_str))
            .take(5)
        {
            ui.colored_label(Color32::YELLOW, p);
        }
        if let Some(h) = s.took_over_lock() {
            ui.colored_label(Color32::YELLOW, format!("Took over the lock of a window that had died ({h})."));
        }
    }

    /// The proposal of the current image: what it says, and whether it is on offer.
    fn proposal_panel(&self, ui: &mut egui::Ui) {
        let s = &self.session;
        let e = s.current_entry();
        if e.stale_proposal() {
            ui.colored_label(Color32::YELLOW, "Proposal: for an older version of this file (not shown)");
            ui.separator();
            return;
        }
        let Some(p) = e.proposal() else { return };
        let offered = s.offered_proposal().is_some();
        match (&p.state, s.current_meta()) {
            (ImageState::Annotated(m), Some(meta)) => {
                let law =
                    marks_points(m, meta.height).ok().and_then(|(vp, md)| features_of(vp, md, meta, s.profile()).ok());
                match (law, &p.partial) {
                    (Some((_, w)), Some(why)) => ui.label(format!(
                        "Proposal ({}): ω {:+.3} from the VP alone — θ_v missing ({why}): the median line is a guess \
                         straight below the VP; drag its handle",
                        p.by, w.0
                    )),
                    (Some((f, w)), None) => {
                        ui.label(format!("Proposal ({}): ω {:+.3}, θ_v {:+.3}", p.by, w.0, f.theta_v))
                    }
                    (None, _) => ui.label(format!("Proposal ({}): no ω (VP outside the frame)", p.by)),
                };
            }
            (ImageState::Unreliable, _) => {
                ui.label(format!("Proposal ({}): unreliable (VP outside the frame)", p.by));
            }
            _ => {}
        }
        if offered {
            ui.label(RichText::new("Enter: accept as it is and go on").strong());
        }
        ui.separator();
    }

    fn status_line(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label(format!("journal: {}", self.session.journal_path().display()));
            ui.separator();
            ui.label("F1 / H: keys · G: review grid");
        });
    }
}
