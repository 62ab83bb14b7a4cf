//! corridor: from corridor photographs to a trained steering CNN (Dorbala, Hafez, Jawahar,
//! IROS 2019). The core library: camera units, median-line geometry, the control law, the
//! labeler, and the command line on top. See `DESIGN.md` in the shared folder for the math.

pub mod build;
pub mod camera;
pub mod check;
pub mod cli;
pub mod control;
pub mod drive;
pub mod eval;
pub mod geometry;
pub mod label;
pub mod metrics;
pub mod report;
pub mod split;
pub mod synth;
pub mod tvs;

pub use camera::{Camera, ImageSize, Pixel};
pub use control::{Features, Form, Gains, LabelProfile, OmegaCw, Units};

/// The version written into every manifest and run config.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
