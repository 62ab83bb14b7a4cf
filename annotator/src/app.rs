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

/// With `CORRIDOR_ANNOTATOR_TRACE` set, frames slower than this are printed to stderr
/// (`slow_frame_ms …`, eframe's CPU time of the previous frame, texture upload included), so
/// `annotator/scripts/switch_time.sh` can show that switching never stalls a real window.
pub const SLOW_FRAME_MS: f32 = 20.0;

pub fn trace_enabled() -> bool {
    std::env::var_os("CORRIDOR_ANNOTATOR_TRACE").is_some()
}

impl eframe::App for AnnotatorApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if let Some(s) = frame.info().cpu_usage
            && s * 1e3 >= SLOW_FRAME_MS
            && trace_enabled()
        {
            eprintln!("slow_frame_ms {:.1}", s * 1e3);
        }
        self.show(ui);
    }
}
