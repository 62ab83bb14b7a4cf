//! File formats of corridor (DESIGN §4): one serde type per file, readers that name the file and
//! line of every problem, and atomic writers. The JSON Schemas and CSV column tables live next to
//! this crate in `schema/*.schema.json` and `schema/README.md`.
//!
//! Every crate of the workspace sees the on-disk world through this crate (DESIGN §5). Must never
//! depend on any other corridor crate, burn, plotters or clap.

pub mod annotation;
pub mod cv;
pub mod dataset;
pub mod error;
pub mod exif;
pub mod folder;
pub mod image_io;
pub mod io;
pub mod judgment;
pub mod labels;
pub mod metrics;
pub mod predictions;
pub mod truth;

pub use annotation::{AnnotationRecord, Intrinsics, Marks, Op, Origin, PROPOSALS_FILE, Segments, Status, read_journal};
pub use dataset::{AugmentRow, DatasetManifest, MetadataRow, Noise, Split, SplitProtocol};
pub use error::{Located, SchemaError};
pub use judgment::{Choice, JudgmentRow};
pub use labels::LabelRow;
pub use metrics::MetricsFile;
pub use truth::{SynthFormat, SynthManifest, SynthRanges, TruthRow};

/// The one schema version every file of this release writes. Readers reject any other value.
pub const SCHEMA_VERSION: u32 = 1;
