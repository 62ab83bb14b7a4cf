//! Judge mode on screen: one unreliable image at a time, LEFT / RIGHT / unsure by arrow keys or
//! buttons, reaction time measured from the moment the image is drawn; at the end, each judge's
//! consistency over the three passes and Fleiss' κ between judges.

use crate::canvas::{self, CanvasInput, Interaction, View};
use crate::help::{self, Action};
use crate::judge::{JUDGMENTS_FILE, JudgeSession, PASSES, Position};
use crate::loader::{Loader, TextureCache};
use corridor_schema::Choice;
use egui::{Color32, RichText};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

pub struct JudgeView {
    pub session: JudgeSession,
    loader: Option<Loader>,
    textures: TextureCache,
    meta: HashMap<usize, [u32; 2]>,
    view: View,
    inter: Interaction,
    /// The position on screen and when its image was first drawn (reaction time starts there).
    shown: Option<(Position, Instant)>,
}

impl JudgeView {
    pub fn new(session: JudgeSession) -> Self {
        JudgeView {
            session,
            loader: None,
            textures: TextureCache::new(4),
            meta: HashMap::new(),
            view: View::default(),
            inter: Interaction::default(),
            shown: None,
        }
    }

    /// Whether the current image is on screen, so an answer would be accepted.
    pub fn ready(&self) -> bool {
        matches!((&self.shown, self.session.position()), (Some((p, _)), Some(q)) if *p == q)
    }

    /// Image indices to have decoded: the current one and the next two of its pass.
    fn upcoming(&self) -> Vec<usize> {
        let Some(pos) = self.session.position() else { return Vec::new() };
        let order = &self.session.passes[usize::from(pos.pass - 1)].1;
        let mut out: Vec<usize> = order.iter().skip(pos.place).take(3).copied().collect();
        if let Some(next_pass) = self.session.passes.get(usize::from(pos.pass)) {
            out.extend(next_pass.1.first());
        }
        out
    }

    fn index_of(&self, image: &str) -> Option<usize> {
        self.session.images.binary_search_by(|i| i.as_str().cmp(image)).ok()
    }

    fn pump_loader(&mut self, ctx: &egui::Context) {
        if self.session.images.is_empty() {
            return;
        }
        let want = self.upcoming();
        let loader = self.loader.get_or_insert_with(|| {
            let paths = self.session.images.iter().map(|rel| self.session.dir.join(rel)).collect();
            let ctx = ctx.clone();
            Loader::new(paths, 2, Arc::new(move || ctx.request_repaint()))
        });
        for done in loader.poll() {
            let index = done.0;
            if let Some(m) = self.textures.insert(ctx, done, &want) {
                self.meta.insert(index, [m.width, m.height]);
            }
        }
        let max_side = ctx.input(|i| i.max_texture_side);
        let textures = &self.textures;
        loader.want(&want, &|i| textures.contains(i), max_side);
        if self.textures.upload(ctx, &want, crate::view_annotate::TILES_PER_FRAME) {
            ctx.request_repaint();
        }
    }

    fn answer(&mut self, choice: Choice) {
        if !self.ready() {
            return;
        }
        let Some((_, t0)) = self.shown.take() else { return };
        let ms = t0.elapsed().as_millis() as u64;
        if self.session.answer(choice, ms).is_err() {
            // Not saved: keep the image on screen; the error shows in the panel.
            self.shown = None;
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, help_open: &mut bool) {
        let ctx = ui.ctx().clone();
        for a in help::pressed(ui, help::JUDGE_KEYS) {
            match a {
                Action::Help => *help_open = !*help_open,
                // The help covers the image: an answer now would judge a hidden picture (and its
                // reaction time would count the reading).
                _ if *help_open => {}
                Action::Left => self.answer(Choice::Left),
                Action::Right => self.answer(Choice::Right),
                Action::Unsure => self.answer(Choice::Unsure),
                _ => {}
            }
        }
        if *help_open && ui.input(|i| i.key_pressed(egui::Key::Escape)) {
            *help_open = false;
        }
        self.pump_loader(&ctx);
        let pos = self.session.position();
        egui::Panel::top("judge-top").show(ui, |ui| {
            let (done, total) = self.session.progress();
            ui.horizontal(|ui| {
                ui.strong("corridor-annotator · judge");
                ui.label(format!("· judge {}", self.session.annotator));
                if let Some(p) = &pos {
                    ui.label(format!(
                        "· pass {}/{PASSES} · image {}/{}",
                        p.pass,
                        p.place + 1,
                        self.session.images.len()
                    ));
                }
            });
            let frac = if total == 0 { 1.0 } else { done as f32 / total as f32 };
            ui.add(egui::ProgressBar::new(frac).text(format!("{done} / {total} answers saved")));
            if let Some(e) = &self.session.save_error {
                ui.colored_label(Color32::RED, e);
            }
            if let Some(r) = &self.session.repaired {
                ui.colored_label(Color32::YELLOW, r);
            }
        });
        let Some(pos) = pos else {
            egui::CentralPanel::default().show(ui, |ui| self.summary(ui));
            return;
        };
        egui::Panel::bottom("judge-buttons").show(ui, |ui| {
            ui.horizontal_centered(|ui| {
                let big = |t: &str| egui::Button::new(RichText::new(t).size(22.0)).min_size(egui::vec2(160.0, 44.0));
                if ui.add(big("<  LEFT")).clicked() {
                    self.answer(Choice::Left);
                }
                if ui.add(big("unsure (Down)")).clicked() {
                    self.answer(Choice::Unsure);
                }
                if ui.add(big("RIGHT  >")).clicked() {
                    self.answer(Choice::Right);
                }
                ui.label("Which way should the wheelchair turn to follow the corridor?");
            });
        });
        let index = self.index_of(&pos.image);
        let size = index.and_then(|i| self.meta.get(&i).copied());
        let texture = match (index, size) {
            (Some(i), Some(_)) => self.textures.get(i).cloned(),
            _ => None,
        };
        let placeholder = match index.and_then(|i| self.textures.errors.get(&i)) {
            Some(e) => format!("cannot show {}: {e}", pos.image),
            None => "loading…".into(),
        };
        egui::CentralPanel::no_frame().show(ui, |ui| {
            let input = CanvasInput {
                image: texture.as_ref(),
                size: texture.as_ref().map(|t| t.size),
                draft: None,
                mode: crate::draft::MarkMode::Points,
                live: None,
                editable: false,
                placeholder: &placeholder,
                // Judges are never shown proposals or model output: they must not be primed.
                proposal: None,
            };
            canvas::show(ui, &mut self.view, &mut self.inter, &input);
        });
        if texture.is_some() && self.shown.as_ref().map(|(p, _)| p) != Some(&pos) {
            self.view.reset();
            self.shown = Some((pos, Instant::now()));
        }
        if *help_open {
            help::overlay(&ctx, "Keys — judge", help::JUDGE_KEYS, &[], JUDGMENTS_FILE, help_open);
        }
    }

    fn summary(&self, ui: &mut egui::Ui) {
        if self.session.images.is_empty() {
            ui.heading("No unreliable images to judge");
            ui.label("Mark images unreliable in annotate mode (key U) first; judge mode shows only those.");
            return;
        }
        ui.heading("All passes done — thank you");
        let s = self.session.summary();
        ui.label(format!("{} unreliable images, {PASSES} passes each.", self.session.images.len()));
        egui::Grid::new("consistency").striped(true).num_columns(4).show(ui, |ui| {
            ui.strong("judge");
            ui.strong("images (≥ 2 passes)");
            ui.strong("same answer every pass");
            ui.strong("pass-pair agreement");
            ui.end_row();
            for j in &s.judges {
                ui.label(&j.annotator);
                ui.label(j.n_images.to_string());
                let pct = 100.0 * j.consistency().unwrap_or(0.0);
                ui.label(format!("{} ({pct:.0}%)", j.identical));
                ui.label(format!("{:.0}%", j.pairwise.unwrap_or(0.0) * 100.0));
                ui.end_row();
            }
        });
        match s.kappa {
            Some(k) => {
                ui.label(format!("Fleiss' κ between {} judges over {} images: {k:.3}", s.judges.len(), s.kappa_items))
            }
            None if s.judges.len() >= 2 => {
                ui.label("Fleiss' κ: undefined (too few shared images or one category only)")
            }
            None => ui.label("Fleiss' κ needs at least two judges."),
        };
    }
}
