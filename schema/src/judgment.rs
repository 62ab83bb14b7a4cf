//! `judgments.csv`: LEFT/RIGHT decisions of human judges on unreliable images (paper §IV-C).

use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which way the judge would turn. `left` means counter-clockwise, i.e. ω < 0 in our convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Choice {
    Left,
    Right,
    Unsure,
}

impl Choice {
    /// The sign of ω (clockwise-positive) this choice stands for; `None` for unsure.
    pub fn omega_sign(self) -> Option<f64> {
        match self {
            Choice::Left => Some(-1.0),
            Choice::Right => Some(1.0),
            Choice::Unsure => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JudgmentRow {
    pub image: String,
    pub annotator: String,
    /// 1, 2 or 3: each judge sees the unreliable set three times, freshly shuffled.
    pub pass: u8,
    pub choice: Choice,
    pub reaction_ms: u64,
    /// Seed of the pass's shuffle, so the order can be replayed.
    pub block_seed: u64,
    pub time: String,
}

pub const JUDGMENT_COLUMNS: &[&str] = &["image", "annotator", "pass", "choice", "reaction_ms", "block_seed", "time"];

/// Read judgments.csv, checking the header and that every pass is 1..=3.
pub fn read_judgments(path: &Path) -> Result<Vec<JudgmentRow>, SchemaError> {
    let rows: Vec<JudgmentRow> = crate::io::read_csv(path, JUDGMENT_COLUMNS)?;
    for (i, r) in rows.iter().enumerate() {
        if !(1..=3).contains(&r.pass) {
            return Err(SchemaError::at(path, Some(i as u64 + 2), format!("pass {} is not in 1..3", r.pass)));
        }
    }
    Ok(rows)
}
