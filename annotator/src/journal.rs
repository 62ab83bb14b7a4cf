//! The annotation journal on disk (DESIGN §4): every confirmed change becomes one appended,
//! fsync'd line of `DIR/annotations.jsonl`; opening a folder replays the file into the exact
//! in-memory state, undo/redo history included.
//!
//! Why append-only: a crash (or SIGKILL) can at worst tear the line being written, and every
//! earlier line stays intact. The app never rewrites the file and never uses eframe's storage.

use anyhow::{Context, Result};
use corridor_schema::annotation::{self, AnnotationRecord};
use corridor_schema::io::append_line_durable;
use std::path::{Path, PathBuf};

/// File name of the journal inside the annotated folder.
pub const JOURNAL_FILE: &str = "annotations.jsonl";

/// What opening the journal found, for the UI to report.
#[derive(Debug, Default, Clone)]
pub struct OpenReport {
    /// Good records read.
    pub records: usize,
    /// Every line that did not parse, as `file:line: problem`.
    pub problems: Vec<String>,
    /// The last line was torn by a crash mid-write; it was ignored.
    pub torn_tail: bool,
}

/// The append side of the journal.
#[derive(Debug)]
pub struct JournalWriter {
    path: PathBuf,
}

impl JournalWriter {
    /// Open (or prepare to create) `dir/annotations.jsonl` and read what it holds.
    ///
    /// A torn last line is reported and then closed with a newline, so the next append starts
    /// on a line of its own instead of being glued onto the fragment (which would corrupt it).
    pub fn open(dir: &Path) -> Result<(JournalWriter, Vec<AnnotationRecord>, OpenReport)> {
        let path = dir.join(JOURNAL_FILE);
        let mut report = OpenReport::default();
        let mut records = Vec::new();
        if path.exists() {
            let journal = annotation::read_journal(&path)?;
            if let Some((line, version)) = journal.unsupported_versions.first() {
                anyhow::bail!(
                    "{}:{line}: schema_version {version}, and this build reads {}: a newer corridor-annotator \
                     wrote it. Not opening the folder: records appended by this build would shadow the newer \
                     ones. Use the newer build ({} such lines).",
                    path.display(),
                    corridor_schema::SCHEMA_VERSION,
                    journal.unsupported_versions.len()
                );
            }
            report.torn_tail = journal.torn_tail;
            report.problems = journal.errors.iter().map(|e| e.to_string()).collect();
            report.records = journal.records.len();
            records = journal.records.into_iter().map(|(_, r)| r).collect();
            let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            if !bytes.is_empty() && !bytes.ends_with(b"\n") {
                append_line_durable(&path, "")?;
            }
        }
        Ok((JournalWriter { path }, records, report))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Append one record and fsync it. When this returns `Ok`, the change survives a crash.
    pub fn append(&self, record: &AnnotationRecord) -> Result<()> {
        record.validate().map_err(|e| anyhow::anyhow!("refusing to journal an invalid record: {e}"))?;
        let line = serde_json::to_string(record)?;
        append_line_durable(&self.path, &line)?;
        Ok(())
    }
}

/// RFC 3339 time of now, UTC.
pub fn now_rfc3339() -> String {
    time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap_or_else(|_| "1970-01-01T00:00:00Z".into())
}
