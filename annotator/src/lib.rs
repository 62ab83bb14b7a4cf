//! corridor-annotator: the desktop app that marks vanishing points and median lines (or
//! floor–wall edges), flags unreliable images, and collects LEFT/RIGHT judgments (paper §III–IV).
//!
//! State and logic — [`session`] (one entry per image), [`history`] (undo/redo), [`draft`] (the
//! marks being placed), [`proposal`], [`review`] (disagreement order), [`lock`] (one window per
//! folder and name), [`judge`], [`journal`], [`loader`] — are kept apart from drawing, one file
//! per view: [`canvas`], [`view_annotate`], [`view_grid`], [`view_judge`], [`help`]. Tests drive
//! the real state through the real UI with egui_kittest.
//!
//! Must never depend on: burn, plotters, the `corridor` CLI, or the TVS crate (proposals come
//! from `proposals.jsonl`, written by `corridor propose`): only corridor-core and -schema.

pub mod app;
pub mod canvas;
pub mod draft;
pub mod help;
pub mod history;
pub mod journal;
pub mod judge;
pub mod loader;
pub mod lock;
pub mod proposal;
pub mod review;
pub mod session;
pub mod view_annotate;
pub mod view_grid;
pub mod view_judge;

pub use app::{AnnotatorApp, Mode};
