//! The exported dataset (DESIGN §4): `metadata.csv` in Hugging Face `imagefolder` layout
//! (`file_name` first) and `dataset.json`; plus the row type of `corridor augment`'s CSV.

use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Which noise produced an image (DESIGN §7). `clean` is the untouched source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Noise {
    Clean,
    GaussianMild,
    GaussianStrong,
    Motion,
    Jpeg,
}

impl Noise {
    /// The four noises of the paper, in a fixed order (the order a seeded choice indexes).
    pub const NOISY: [Noise; 4] = [Noise::GaussianMild, Noise::GaussianStrong, Noise::Motion, Noise::Jpeg];
    pub const ALL: [Noise; 5] = [Noise::Clean, Noise::GaussianMild, Noise::GaussianStrong, Noise::Motion, Noise::Jpeg];

    pub fn as_str(self) -> &'static str {
        match self {
            Noise::Clean => "clean",
            Noise::GaussianMild => "gaussian_mild",
            Noise::GaussianStrong => "gaussian_strong",
            Noise::Motion => "motion",
            Noise::Jpeg => "jpeg",
        }
    }
}

impl fmt::Display for Noise {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Val,
    Test,
    /// VP outside the frame: no ω, scored against human LEFT/RIGHT judgments.
    Unreliable,
}

impl Split {
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
            Split::Unreliable => "unreliable",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One row of `metadata.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataRow {
    /// Path relative to the dataset folder, e.g. `images/test/img_0001__motion.png`.
    pub file_name: String,
    /// Clockwise-positive ω (rad/s); empty for the `unreliable` split.
    pub omega: Option<f64>,
    /// The clean source image this row derives from. Under the grouped protocol (the default) a
    /// source never spans two splits; under the paper's it may ([`SplitProtocol`]).
    pub source_id: String,
    pub noise: Noise,
    /// The noise's parameters as a JSON object (`{}` for clean).
    pub noise_params: String,
    pub split: Split,
    /// Optional K-fold index (0-based) of the source, empty when folds were not asked for.
    pub fold: Option<u32>,
}

pub const METADATA_COLUMNS: &[&str] = &["file_name", "omega", "source_id", "noise", "noise_params", "split", "fold"];

/// Read metadata.csv and check each row: ω present and finite unless the split is `unreliable`.
pub fn read_metadata(path: &Path) -> Result<Vec<MetadataRow>, SchemaError> {
    let rows: Vec<MetadataRow> = crate::io::read_csv(path, METADATA_COLUMNS)?;
    for (i, r) in rows.iter().enumerate() {
        let line = Some(i as u64 + 2);
        match (r.split, r.omega) {
            (Split::Unreliable, _) => {}
            (_, None) => return Err(SchemaError::at(path, line, format!("`{}` has no omega", r.file_name))),
            (_, Some(w)) if !w.is_finite() => {
                return Err(SchemaError::at(
                    path,
                    line,
                    format!("`{}` has non-finite value {w} in omega", r.file_name),
                ));
            }
            _ => {}
        }
        if serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&r.noise_params).is_err() {
            return Err(SchemaError::at(path, line, format!("noise_params of `{}` is not a JSON object", r.file_name)));
        }
    }
    Ok(rows)
}

/// One row of the CSV `corridor augment` writes next to its images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AugmentRow {
    pub file_name: String,
    pub source_id: String,
    pub noise: Noise,
    pub noise_params: String,
    pub omega: f64,
}

pub const AUGMENT_COLUMNS: &[&str] = &["file_name", "source_id", "noise", "noise_params", "omega"];

/// Read augment.csv: ω finite and noise_params a JSON object on every row.
pub fn read_augment(path: &Path) -> Result<Vec<AugmentRow>, SchemaError> {
    let rows: Vec<AugmentRow> = crate::io::read_csv(path, AUGMENT_COLUMNS)?;
    for (i, r) in rows.iter().enumerate() {
        let line = Some(i as u64 + 2);
        if !r.omega.is_finite() {
            return Err(SchemaError::at(path, line, format!("non-finite value {} in omega", r.omega)));
        }
        if serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&r.noise_params).is_err() {
            return Err(SchemaError::at(path, line, format!("noise_params of `{}` is not a JSON object", r.file_name)));
        }
    }
    Ok(rows)
}

/// How `corridor build` assigned images to train / val / test (DESIGN §3, §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SplitProtocol {
    /// By source image, stratified by ω: a noisy copy always sits with its clean source, so no
    /// twin of a test image is trained on (ours; the default).
    #[default]
    Grouped,
    /// The paper's (§II-B): every clean and noisy image drawn into train / val / test on its own,
    /// so a noisy twin of a test image may sit in train — a leak, kept to reproduce the paper.
    Paper,
}

impl SplitProtocol {
    pub fn as_str(self) -> &'static str {
        match self {
            SplitProtocol::Grouped => "grouped",
            SplitProtocol::Paper => "paper",
        }
    }
}

impl fmt::Display for SplitProtocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `dataset.json`: what was built, from what, and the checksum of every file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetManifest {
    pub schema_version: u32,
    pub seed: u64,
    pub profile: String,
    pub tool_version: String,
    /// How the images were split; `grouped` when absent (manifests written before the field).
    #[serde(default)]
    pub split_protocol: SplitProtocol,
    /// split → noise → number of images.
    pub counts: BTreeMap<String, BTreeMap<String, usize>>,
    /// path relative to the dataset folder → lowercase hex sha256.
    pub files: BTreeMap<String, String>,
}

/// Read dataset.json, rejecting other schema versions.
pub fn read_manifest(path: &Path) -> Result<DatasetManifest, SchemaError> {
    crate::io::read_versioned_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_round_trip_with_empty_omega_and_fold() {
        let rows = vec![
            MetadataRow {
                file_name: "images/a.png".into(),
                omega: Some(0.5),
                source_id: "a".into(),
                noise: Noise::Motion,
                noise_params: r#"{"length_px":9.5}"#.into(),
                split: Split::Train,
                fold: Some(2),
            },
            MetadataRow {
                file_name: "images/u.png".into(),
                omega: None,
                source_id: "u".into(),
                noise: Noise::Clean,
                noise_params: "{}".into(),
                split: Split::Unreliable,
                fold: None,
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("metadata.csv");
        crate::io::write_csv_atomic(&p, &rows).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("file_name,omega,source_id,noise,noise_params,split,fold\n"), "{text}");
        assert_eq!(read_metadata(&p).unwrap(), rows);
    }

    /// A manifest written before `split_protocol` existed reads as grouped; a paper one keeps its
    /// protocol through a round trip; an unknown protocol is an error naming the field's value.
    #[test]
    fn split_protocol_defaults_to_grouped_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("dataset.json");
        let old = r#"{"schema_version":1,"seed":3,"profile":"paper","tool_version":"0.1.0","counts":{},"files":{}}"#;
        std::fs::write(&p, old).unwrap();
        let m = read_manifest(&p).unwrap();
        assert_eq!((m.seed, m.split_protocol), (3, SplitProtocol::Grouped));
        let paper = DatasetManifest { split_protocol: SplitProtocol::Paper, ..m };
        let json = serde_json::to_string(&paper).unwrap();
        assert!(json.contains(r#""split_protocol":"paper""#), "{json}");
        std::fs::write(&p, &json).unwrap();
        assert_eq!(read_manifest(&p).unwrap(), paper);
        std::fs::write(&p, json.replace(r#""split_protocol":"paper""#, r#""split_protocol":"random""#)).unwrap();
        let err = read_manifest(&p).unwrap_err().to_string();
        assert!(err.contains("random"), "{err}");
    }

    #[test]
    fn metadata_without_omega_outside_unreliable_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("metadata.csv");
        std::fs::write(&p, "file_name,omega,source_id,noise,noise_params,split,fold\nimages/a.png,,a,clean,{},test,\n")
            .unwrap();
        let err = read_metadata(&p).unwrap_err().to_string();
        assert!(err.ends_with("metadata.csv:2: `images/a.png` has no omega"), "{err}");
    }
}
