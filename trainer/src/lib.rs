//! corridor-trainer: the paper's ResNet-18 (and a small CNN) regressing the clockwise-positive
//! angular velocity ω from a corridor image, trained on `corridor build`'s dataset/ folder, and
//! the inference API that `corridor predict`, `eval` and `drive` use. Backend: burn's pure-Rust
//! `flex` CPU backend by default; `cuda` and `wgpu` cargo features add GPUs.
//!
//! The only crate that links burn. Must never depend on: plotters (pictures are corridor-eval's),
//! clap, or the other stages.

pub mod attention;
pub mod bench;
pub mod contrast;
pub mod data;
pub mod engine;
pub mod error;
pub mod infer;
pub mod model;
pub mod training;
pub mod weights;

pub use data::Augment;
pub use error::TrainerError;
pub use infer::Predictor;
pub use model::{ModelKind, Regressor};
pub use training::{DeviceChoice, EpochHook, EpochLog, RunControl, TrainConfig, TrainSummary, train, train_with};
