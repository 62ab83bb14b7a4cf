//! The review grid on screen (key G): a thumbnail of every image with the annotator's saved
//! marks (solid), its proposal (dashed) and the other annotators' marks (thin), ω and the
//! disagreement scores of [`crate::review`], sortable so a reviewer starts with the suspicious
//! ones. A click on a thumbnail opens that image. Thumbnails are decoded in the background,
//! only for the rows on screen.

use crate::canvas::{Mapping, clip_segment};
use crate::history::ImageState;
use crate::loader::{Loader, TextureCache};
use crate::review::{SortBy, disagreement, review_order};
use crate::session::{Session, features_of, marks_points};
use corridor_schema::{Marks, Origin};
use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Shape, Stroke, pos2, vec2};
use std::sync::Arc;

/// Longest side of a decoded thumbnail (pixels).
pub const THUMB_SIDE: usize = 240;
/// Thumbnails kept as textures (240×180 RGBA ≈ 170 kB each).
pub const THUMB_CACHE: usize = 200;
const CELL: egui::Vec2 = vec2(232.0, 232.0);
const THUMB_H: f32 = 168.0;

const OWN: Color32 = Color32::from_rgb(255, 140, 0);
const PROPOSED: Color32 = Color32::from_rgb(0, 230, 255);
const OTHER: Color32 = Color32::from_rgb(235, 235, 235);

pub struct GridView {
    loader: Option<Loader>,
    thumbs: TextureCache,
    pub sort: SortBy,
    /// The image order last drawn.
    pub order: Vec<usize>,
    /// Every cell drawn last frame: (image index, screen rect). Tests click them.
    pub cells: Vec<(usize, Rect)>,
}

impl Default for GridView {
    fn default() -> Self {
        GridView {
            loader: None,
            thumbs: TextureCache::new(THUMB_CACHE),
            sort: SortBy::default(),
            order: Vec::new(),
            cells: Vec::new(),
        }
    }
}

/// Extend the line a→b to the edges of `clip` (the median line runs through the VP).
fn line_through(a: Pos2, b: Pos2, clip: Rect) -> Option<[Pos2; 2]> {
    let d = b - a;
    if d.length() < 1e-6 {
        return None;
    }
    let reach = clip.size().length() * 4.0 + a.distance(clip.center());
    let u = d.normalized();
    Some([a - u * reach, a + u * reach])
}

fn draw_marks(painter: &egui::Painter, m: &Mapping, marks: &Marks, height: u32, color: Color32, dashed: bool, w: f32) {
    let Ok((vp, med)) = marks_points(marks, height) else { return };
    let a = m.to_screen([vp.u, vp.v]);
    let b = m.to_screen([med.u, med.v]);
    if let Some([p, q]) = line_through(a, b, painter.clip_rect()) {
        if dashed {
            // Only the visible part: dashes far off the thumbnail would cost frames.
            if let Some(pq) = clip_segment(p, q, painter.clip_rect()) {
                painter.add(Shape::dashed_line(&pq, Stroke::new(w, color), 6.0, 4.0));
            }
        } else {
            painter.line_segment([p, q], Stroke::new(w, color));
        }
    }
    painter.circle_stroke(a, 4.0, Stroke::new(w, color));
}

impl GridView {
    /// Key O: the next sort order.
    pub fn next_sort(&mut self) {
        let k = SortBy::ALL.iter().position(|s| *s == self.sort).unwrap_or(0);
        self.sort = SortBy::ALL[(k + 1) % SortBy::ALL.len()];
    }

    /// Draw the grid; returns the image the user clicked.
    pub fn ui(&mut self, ui: &mut egui::Ui, session: &mut Session) -> Option<usize> {
        let ctx = ui.ctx().clone();
        let mut picked = None;
        ui.horizontal(|ui| {
            ui.strong("Review");
            ui.label("sort by:");
            for by in SortBy::ALL {
                ui.radio_value(&mut self.sort, by, by.label());
            }
            ui.separator();
            ui.label("O: next order · click an image to open it · G / Esc: back");
        });
        ui.horizontal(|ui| {
            ui.colored_label(OWN, "solid: your marks");
            ui.colored_label(PROPOSED, "dashed: the proposal");
            ui.colored_label(OTHER, "thin: other annotators");
        });
        ui.separator();
        self.order = review_order(session.entries(), self.sort, session.profile());
        let cols = ((ui.available_width() / CELL.x).floor() as usize).max(1);
        let rows = self.order.len().div_ceil(cols);
        self.cells.clear();
        let mut visible = Vec::new();
        let order = self.order.clone();
        egui::ScrollArea::vertical().auto_shrink([false, false]).show_rows(ui, CELL.y, rows, |ui, range| {
            for row in range {
                ui.horizontal(|ui| {
                    for &i in order.iter().skip(row * cols).take(cols) {
                        visible.push(i);
                        let (rect, resp) = ui.allocate_exact_size(CELL, Sense::click());
                        self.cell(ui, rect, i, session);
                        self.cells.push((i, rect));
                        if resp.clicked() {
                            picked = Some(i);
                        }
                    }
                });
            }
        });
        self.pump(&ctx, session, &visible);
        picked
    }

    fn pump(&mut self, ctx: &egui::Context, session: &mut Session, visible: &[usize]) {
        let loader = self.loader.get_or_insert_with(|| {
            let paths = session.entries().iter().map(|e| e.path().to_path_buf()).collect();
            let ctx = ctx.clone();
            Loader::thumbnails(paths, 2, Arc::new(move || ctx.request_repaint()))
        });
        for (index, result) in loader.poll() {
            let failure = result.as_ref().err().cloned();
            if let Some(meta) = self.thumbs.insert(ctx, (index, result), visible) {
                if session.entry(index).meta().is_none() {
                    session.set_meta(index, meta);
                }
            } else if let Some(f) = failure
                && session.entry(index).meta().is_none()
            {
                session.set_load_error(index, f.message, f.meta);
            }
        }
        let thumbs = &self.thumbs;
        loader.want(visible, &|i| thumbs.contains(i), THUMB_SIDE);
    }

    fn cell(&mut self, ui: &egui::Ui, rect: Rect, i: usize, session: &Session) {
        let e = session.entry(i);
        let painter = ui.painter_at(rect);
        let current = i == session.index();
        painter.rect_filled(rect.shrink(2.0), 4.0, Color32::from_gray(if current { 60 } else { 38 }));
        if current {
            painter.rect_stroke(rect.shrink(2.0), 4.0, Stroke::new(2.0, OWN), egui::StrokeKind::Inside);
        }
        let area = Rect::from_min_size(rect.min + vec2(6.0, 6.0), vec2(rect.width() - 12.0, THUMB_H));
        if let Some(meta) = e.meta() {
            let (w, h) = (f64::from(meta.width), f64::from(meta.height));
            let scale = (f64::from(area.width()) / w).min(f64::from(area.height()) / h);
            let m = Mapping { origin: area.center(), center: [w / 2.0, h / 2.0], scale };
            let img_rect = Rect::from_min_max(m.to_screen([0.0, 0.0]), m.to_screen([w, h]));
            if let Some(t) = self.thumbs.get(i) {
                let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
                painter.image(t.overview.id(), img_rect, uv, Color32::WHITE);
            }
            let sub = painter.with_clip_rect(img_rect);
            for other in e.others().values() {
                if let ImageState::Annotated(mk) = other {
                    draw_marks(&sub, &m, mk, meta.height, OTHER, false, 1.0);
                }
            }
            if let Some(p) = e.proposal()
                && let ImageState::Annotated(mk) = &p.state
            {
                draw_marks(&sub, &m, mk, meta.height, PROPOSED, true, 1.5);
            }
            if let ImageState::Annotated(mk) = e.state() {
                draw_marks(&sub, &m, mk, meta.height, OWN, false, 2.0);
            }
        } else {
            let text = if e.load_error().is_some() { "cannot decode" } else { "loading…" };
            painter.text(area.center(), Align2::CENTER_CENTER, text, FontId::proportional(13.0), Color32::GRAY);
        }
        let mut y = area.bottom() + 4.0;
        let mut line = |text: String, color: Color32| {
            let galley = painter.layout_no_wrap(text, FontId::proportional(12.0), color);
            painter.galley(pos2(rect.left() + 6.0, y), galley, color);
            y += 15.0;
        };
        let name = e.rel().rsplit('/').next().unwrap_or(e.rel());
        line(format!("{}. {name}", i + 1), Color32::LIGHT_GRAY);
        let state = match (e.state(), e.meta()) {
            (ImageState::Annotated(mk), Some(meta)) => match marks_points(mk, meta.height)
                .ok()
                .and_then(|(vp, med)| features_of(vp, med, meta, session.profile()).ok())
            {
                Some((_, w)) => {
                    let how = match e.history().origin() {
                        Origin::Human => "own",
                        Origin::Proposal => "accepted",
                        Origin::ProposalEdited => "edited proposal",
                    };
                    format!("ω {:+.3} ({how})", w.0)
                }
                None => "annotated (no ω)".into(),
            },
            (ImageState::Annotated(_), None) => "annotated".into(),
            (ImageState::Unreliable, _) => "UNRELIABLE".into(),
            (ImageState::Skipped, _) => "skipped".into(),
            (ImageState::Cleared, _) => "—".into(),
        };
        line(state, OWN);
        let d = disagreement(e, session.profile());
        let fmt = |x: Option<f64>| match x {
            Some(v) if v.is_infinite() => "status".to_string(),
            Some(v) => format!("{v:.3}"),
            None => "–".into(),
        };
        line(format!("Δω others {} · proposal {}", fmt(d.annotators), fmt(d.proposal)), Color32::GRAY);
    }
}
