//! Errors that say `file:line: problem`, in the style of compilers and ripgrep.

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem at a place in a file. `line` is 1-based; `None` for whole-file problems.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    pub path: PathBuf,
    pub line: Option<u64>,
    pub message: String,
}

impl Located {
    pub fn new(path: &Path, line: Option<u64>, message: impl Into<String>) -> Self {
        Located { path: path.to_path_buf(), line, message: message.into() }
    }
}

impl fmt::Display for Located {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}: {}", self.path.display(), line, self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for Located {}

/// Everything a reader or writer of this crate can report.
#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    #[error("{0}")]
    At(#[from] Located),
    /// The I/O error is part of the message, not a `source`: anyhow's `{:#}` would print it twice.
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
}

impl SchemaError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SchemaError::Io { path: path.to_path_buf(), error: source }
    }
    pub fn at(path: &Path, line: Option<u64>, message: impl Into<String>) -> Self {
        SchemaError::At(Located::new(path, line, message))
    }
}
