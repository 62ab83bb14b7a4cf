//! `corridor eval`: score a trained run on a dataset's test sets and unreliable images, beside
//! the traditional baseline (TVS), and write metrics.json, PNG plots and report.html.
//!
//! The flow: `infer` runs the CNN and TVS over every test and unreliable image →
//! [`score::ImageResult`]s; `score` turns them (and the human judgments, `unreliable`) into a
//! [`corridor_schema::MetricsFile`]; [`crate::report::write`] draws and writes the report.

pub mod ground_truth;
pub mod judgments;
pub mod score;
pub mod unreliable;
