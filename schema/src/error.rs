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
    /// Transparent: `#[from]` alone would also make the `Located` the error's `source`, and
    /// anyhow's `{:#}` printed every such message twice (`a.csv:1: … : a.csv:1: …`).
    #[error(transparent)]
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

#[cfg(test)]
mod tests {
    use super::*;

    /// anyhow's `{:#}` prints an error, then each `source()` after a colon: a message that is
    /// also its own source is printed twice.
    #[test]
    fn a_message_is_not_its_own_source() {
        for e in [
            SchemaError::at(Path::new("a.csv"), Some(1), "unexpected columns"),
            SchemaError::io(Path::new("b.csv"), std::io::Error::from(std::io::ErrorKind::NotFound)),
        ] {
            assert!(std::error::Error::source(&e).is_none(), "{e}");
        }
        assert_eq!(SchemaError::at(Path::new("a.csv"), Some(1), "bad").to_string(), "a.csv:1: bad");
    }
}
