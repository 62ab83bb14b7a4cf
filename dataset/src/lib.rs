//! corridor-dataset: `corridor build` and `corridor check` — a source folder (images/,
//! annotations.jsonl, judgments.csv) is labelled ([`corridor_core::label`]), split grouped by
//! source image ([`split`]), augmented (corridor-augment) and exported as a folder PyTorch and
//! Hugging Face read ([`build`]); [`check`] re-verifies such a folder; [`folds`] derives the
//! per-fold datasets of cross-validation.
//!
//! Must never depend on: burn, plotters, clap, or the stages after it (trainer, eval).

pub mod build;
pub mod check;
pub mod folds;
pub mod split;
