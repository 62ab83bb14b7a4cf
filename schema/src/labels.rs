//! `labels.csv`: the control law's output, one row per labelable image.

use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Features (in the profile's units) and the clockwise-positive ω of one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelRow {
    pub image: String,
    pub x_v: f64,
    pub y_v: f64,
    pub theta_v: f64,
    pub rho: f64,
    /// Angular velocity in rad/s, positive = clockwise (turn right), as the paper reports it.
    pub omega: f64,
    pub profile: String,
    /// `pinv` or `transpose`: which form of the control law produced `omega`.
    pub form: String,
}

pub const LABEL_COLUMNS: &[&str] = &["image", "x_v", "y_v", "theta_v", "rho", "omega", "profile", "form"];

/// Read labels.csv; a non-finite number is an error naming its line and column.
pub fn read_labels(path: &Path) -> Result<Vec<LabelRow>, SchemaError> {
    let rows: Vec<LabelRow> = crate::io::read_csv(path, LABEL_COLUMNS)?;
    for (i, r) in rows.iter().enumerate() {
        let values = [("x_v", r.x_v), ("y_v", r.y_v), ("theta_v", r.theta_v), ("rho", r.rho), ("omega", r.omega)];
        if let Some((column, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(SchemaError::at(path, Some(i as u64 + 2), format!("non-finite value {v} in {column}")));
        }
    }
    Ok(rows)
}
