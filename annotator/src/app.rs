//! The app: which screen is up (annotate or judge) and the help overlay, routed like
//! egui_demo_app's wrap_app. Annotations never go through eframe's storage: the journal is the
//! one place they live.

use crate::judge::JudgeSession;
use crate::session::Session;
use crate::view_annotate::AnnotateView;
use crate::view_judge::JudgeView;
use anyhow::Result;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Mark VPs and median lines (or floor–wall edges), flag unreliable images.
    Annotate,
    /// LEFT / RIGHT judgments of the unreliable images, three shuffled passes.
    Judge,
}

pub enum Screen {
    Annotate(Box<AnnotateView>),
    Judge(Box<JudgeView>),
}

pub struct AnnotatorApp {
    pub screen: Screen,
    pub help_open: bool,
}

impl AnnotatorApp {
    /// Open `dir` for `annotator`; `seed` fixes judge-mode shuffles (otherwise fresh ones).
    pub fn open(dir: &Path, annotator: &str, mode: Mode, seed: Option<u64>) -> Result<Self> {
        let screen = match mode {
            Mode::Annotate => Screen::Annotate(Box::new(AnnotateView::new(Session::open(dir, annotator)?))),
            Mode::Judge => Screen::Judge(Box::new(JudgeView::new(JudgeSession::open(dir, annotator, seed)?))),
        };
        Ok(AnnotatorApp { screen, help_open: false })
    }

    pub fn annotate(&self) -> Option<&AnnotateView> {
        match &self.screen {
            Screen::Annotate(v) => Some(v),
            Screen::Judge(_) => None,
        }
    }

    pub fn annotate_mut(&mut self) -> Option<&mut AnnotateView> {
        match &mut self.screen {
            Screen::Annotate(v) => Some(v),
            Screen::Judge(_) => None,
        }
    }

    pub fn judge(&self) -> Option<&JudgeView> {
        match &self.screen {
            Screen::Judge(v) => Some(v),
            Screen::Annotate(_) => None,
        }
    }

    /// Draw one frame into `ui` (the eframe root, or a kittest harness).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        match &mut self.screen {
            Screen::Annotate(v) => v.ui(ui, &mut self.help_open),
            Screen::Judge(v) => v.ui(ui, &mut self.help_open),
        }
    }
}

impl eframe::App for AnnotatorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}
