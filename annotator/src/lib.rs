//! corridor-annotator: the desktop app that marks vanishing points and median lines (or
//! floor–wall edges), flags unreliable images, and collects LEFT/RIGHT judgments (paper §III–IV).
//!
//! State and logic ([`session`], [`judge`], [`journal`], [`loader`]) are kept apart from drawing
//! ([`canvas`], [`view_annotate`], [`view_judge`], [`help`]) so tests drive the real state through
//! the real UI with egui_kittest.

pub mod app;
pub mod canvas;
pub mod help;
pub mod journal;
pub mod judge;
pub mod loader;
pub mod session;
pub mod view_annotate;
pub mod view_judge;

pub use app::{AnnotatorApp, Mode};
