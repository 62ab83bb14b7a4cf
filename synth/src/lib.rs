//! corridor-synth: synthetic corridors with exact ground truth (issue 3): a camera inside a procedurally
//! textured box corridor, rendered by ray casting, with the vanishing point, median line, edges
//! and ω computed from the geometry rather than from the pixels.
//!
//! - [`scene`]: the corridor, the camera pose and the documented ranges they are drawn from;
//! - [`texture`]: materials and lighting of the classic look;
//! - [`real`]: the realistic look (issue 14): clutter, glass, people, lights, the camera's marks;
//! - [`lens`]: barrel distortion (division model), shared by the renderer and the ground truth;
//! - [`render`]: [`render()`] an image from any pose (the drive simulator uses it too);
//! - [`truth`]: [`truth()`] the exact features of that image;
//! - [`write`]: `corridor synth`'s outputs (images, annotations.jsonl, truth.csv, judgments.csv,
//!   synth.json), seeded per image so any thread count gives the same bytes;
//! - [`labels`]: the exact ω of unreliable frames for `corridor build --synthetic-unreliable-labels`.
//!
//! Must never depend on: burn, plotters, clap, TVS or the trainer (drive and eval sit above it).

pub mod bench;
pub mod labels;
pub mod lens;
pub mod real;
pub mod render;
pub mod scene;
pub mod texture;
pub mod truth;
pub mod vec3;
pub mod write;

pub use render::{DEFAULT_SUPERSAMPLING, render, render_with};
pub use scene::{CameraFrame, Occluder, Pose, Scene};
pub use texture::Look;
pub use truth::{Edges, Truth, TruthError, truth};
pub use write::{Item, SynthParams, SynthSummary, generate, item, unreliable_indices};
