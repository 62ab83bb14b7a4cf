//! Every failure of the trainer, each naming the file (or setting) it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    /// A dataset or run file that did not read or parse (the schema error names file and line).
    #[error(transparent)]
    Schema(#[from] corridor_schema::SchemaError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    /// A missing or mis-shaped tensor in a pretrained-weights file.
    #[error("{path}: tensor `{name}`: {message}")]
    Tensor { path: PathBuf, name: String, message: String },
    #[error("invalid setting: {0}")]
    Config(String),
    /// A non-finite training loss; the message says where, and what became of the run folder.
    #[error("{message}")]
    Diverged { message: String },
    #[error("{0}")]
    Device(String),
}

impl TrainerError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        TrainerError::Io { path: path.into(), source }
    }
    pub fn file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        TrainerError::File { path: path.into(), message: message.into() }
    }
}
