//! Writes that never leave a half file under the final name, and CSV reading with line numbers.

use crate::error::SchemaError;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary sibling a write goes to before the rename: same folder (so the rename is atomic
/// on one filesystem), a name that marks it as ours and unfinished.
pub fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Write `bytes` to `path` atomically: temp file, fsync, rename, fsync of the folder.
/// A crash leaves either the old file or the new one, never a mix.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SchemaError> {
    let tmp = temp_sibling(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Make the rename itself durable; not every platform allows opening a folder.
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(|e| SchemaError::io(path, e))
}

/// Serialize rows (header from the type's field names) into CSV bytes.
pub fn csv_bytes<T: Serialize>(rows: &[T]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Write rows as CSV atomically.
pub fn write_csv_atomic<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), SchemaError> {
    let bytes = csv_bytes(rows).map_err(|e| SchemaError::at(path, None, e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Read a CSV whose header must be exactly `expected` (the format's column table), every row
/// deserialized into `T`. Errors name the file and the 1-based line.
pub fn read_csv<T: DeserializeOwned>(path: &Path, expected: &[&str]) -> Result<Vec<T>, SchemaError> {
    let file = File::open(path).map_err(|e| SchemaError::io(path, e))?;
    read_csv_from(path, file, expected)
}

/// Like [`read_csv`], from any reader; `path` only names the source in errors.
pub fn read_csv_from<T: DeserializeOwned, R: std::io::Read>(
    path: &Path,
    reader: R,
    expected: &[&str],
) -> Result<Vec<T>, SchemaError> {
    let mut r = csv::ReaderBuilder::new().has_headers(true).from_reader(reader);
    let header = r.headers().map_err(|e| SchemaError::at(path, Some(1), e.to_string()))?.clone();
    let got: Vec<&str> = header.iter().collect();
    if got != expected {
        return Err(SchemaError::at(
            path,
            Some(1),
            format!("unexpected columns {got:?}; this schema version expects {expected:?}"),
        ));
    }
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line());
            SchemaError::at(path, line, e.to_string())
        })?;
        let line = rec.position().map(|p| p.line());
        let row: T =
            rec.deserialize(Some(&header)).map_err(|e| SchemaError::at(path, line, format!("bad record: {e}")))?;
        rows.push(row);
    }
    Ok(rows)
}

/// Read a JSON document that carries a `schema_version`, rejecting any version but this build's
/// before deserializing (so an old or future file gets a version error, not a confusing field one).
pub fn read_versioned_json<T: DeserializeOwned>(path: &Path) -> Result<T, SchemaError> {
    let bytes = fs::read(path).map_err(|e| SchemaError::io(path, e))?;
    let value: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|e| SchemaError::at(path, Some(e.line() as u64), e.to_string()))?;
    match value.get("schema_version").and_then(|v| v.as_u64()) {
        Some(v) if v == u64::from(crate::SCHEMA_VERSION) => {}
        Some(other) => {
            return Err(SchemaError::at(
                path,
                None,
                format!("unsupported schema_version {other} (this build reads {})", crate::SCHEMA_VERSION),
            ));
        }
        None => {
            return Err(SchemaError::at(
                path,
                None,
                format!("missing or non-integer schema_version (this build reads {})", crate::SCHEMA_VERSION),
            ));
        }
    }
    serde_json::from_value(value).map_err(|e| SchemaError::at(path, None, e.to_string()))
}

/// Append one line to a journal and fsync it before returning: when this returns Ok, the line
/// survives a crash or a SIGKILL (DESIGN §4: the journal is fsync'd per write).
pub fn append_line_durable(path: &Path, line: &str) -> Result<(), SchemaError> {
    let mut f = OpenOptions::new().create(true).append(true).open(path).map_err(|e| SchemaError::io(path, e))?;
    let mut buf = String::with_capacity(line.len() + 1);
    buf.push_str(line);
    buf.push('\n');
    f.write_all(buf.as_bytes()).map_err(|e| SchemaError::io(path, e))?;
    f.sync_data().map_err(|e| SchemaError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "temp file left behind: {names:?}");
    }

    #[test]
    fn csv_header_mismatch_names_line_one() {
        #[derive(Debug, serde::Deserialize)]
        struct R {
            #[allow(dead_code)]
            a: u32,
        }
        let err = read_csv_from::<R, _>(Path::new("x.csv"), "b\n1\n".as_bytes(), &["a"]).unwrap_err();
        assert!(err.to_string().starts_with("x.csv:1: unexpected columns"), "{err}");
    }

    #[test]
    fn csv_bad_value_names_its_line() {
        #[derive(Debug, serde::Deserialize)]
        struct R {
            #[allow(dead_code)]
            a: u32,
        }
        let err = read_csv_from::<R, _>(Path::new("x.csv"), "a\n1\n2\nzz\n".as_bytes(), &["a"]).unwrap_err();
        assert!(err.to_string().starts_with("x.csv:4: bad record"), "{err}");
    }
}
