//! Every failure of the trainer, each naming the file (or setting) it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    /// A dataset or run file that did not read or parse (the schema error names file and line).
    #[error(transparent)]
    Schema(#[from] corridor_schema::SchemaError),
    /// The I/O error is part of the message, not a `source` (a field named `source` is one to
    /// thiserror): `{:#}` printed "…: No such file or directory (os error 2): No such file…".
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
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
    /// A failure of `train` and what became of the run folder because of it. The failure is
    /// part of the message, not a `source`, so `{:#}` does not print it twice.
    #[error("{inner}; {note}")]
    Noted { inner: Box<TrainerError>, note: String },
}

impl TrainerError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        TrainerError::Io { path: path.into(), error: source }
    }
    pub fn file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        TrainerError::File { path: path.into(), message: message.into() }
    }

    /// This error with `note` after it ("…; RUN held no finished epoch and was removed"). A
    /// divergence stays a [`TrainerError::Diverged`], its message extended.
    pub fn with_note(self, note: impl Into<String>) -> Self {
        match self {
            TrainerError::Diverged { message } => {
                TrainerError::Diverged { message: format!("{message}; {}", note.into()) }
            }
            inner => TrainerError::Noted { inner: Box::new(inner), note: note.into() },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// anyhow's `{:#}` prints each `source()` after the message: none may repeat it.
    #[test]
    fn no_message_is_printed_twice() {
        let io = TrainerError::io("run/config.json", std::io::Error::from(std::io::ErrorKind::NotFound));
        assert!(std::error::Error::source(&io).is_none());
        assert_eq!(io.to_string(), "run/config.json: entity not found");
    }
}
