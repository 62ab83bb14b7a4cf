//! corridor-core: the mathematics every other crate shares — camera units ([`camera`]), the
//! paper's control law ([`control`], eq. 1–9), median-line geometry ([`geometry`]), annotation →
//! label ([`label`]) and every score ([`metrics`]: R², MAE, RMSE, bootstrap, accuracy / FP
//! score, Fleiss' κ; [`judges`]: judge consistency and κ over judgments; [`annotation_stats`]:
//! annotator throughput and agreement), one implementation of each, used by the trainer, eval
//! and the annotator alike. See `DESIGN.md` in the shared folder for the math.
//!
//! Must never depend on: clap (the CLI maps its own enums), burn, plotters, image decoding
//! beyond what corridor-schema provides, or any other corridor crate but corridor-schema.

pub mod annotation_stats;
pub mod camera;
pub mod control;
pub mod geometry;
pub mod judges;
pub mod label;
pub mod metrics;

pub use camera::{Camera, ImageSize, Pixel};
pub use control::{Features, Form, Gains, LabelProfile, OmegaCw, Units};

/// The version written into every manifest and run config.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
