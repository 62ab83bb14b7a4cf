//! `truth.csv` and `synth.json`: what `corridor synth` knows exactly about every image it renders.
//!
//! The ground truth comes from the geometry, not from the pixels: the camera pose inside the box
//! corridor, the exact vanishing point and median-line point, and the features and ω of the
//! paper profile. `synth.json` records the parameters of the run, so any image can be regenerated.

use crate::error::SchemaError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One rendered image: the scene, the camera, and the exact features.
///
/// Pose convention (world: X right, Y up, Z along the corridor; floor at y = 0, the corridor's
/// centre line at x = 0): `yaw_rad` > 0 turns the camera **left** of the corridor axis (so the VP
/// moves right and ω > 0), `pitch_rad` > 0 tilts it **down**, `roll_rad` > 0 turns it clockwise
/// about its optical axis as seen from behind (the scene then appears rotated counter-clockwise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthRow {
    /// Image path relative to the output folder (`images/…`).
    pub image: String,
    /// True when the VP lies inside the frame (the image is `annotated`), false for `unreliable`.
    pub reliable: bool,
    pub width: u32,
    pub height: u32,
    /// Pinhole intrinsics in pixels (square pixels, principal point at the frame centre).
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub corridor_width_m: f64,
    pub corridor_height_m: f64,
    pub corridor_length_m: f64,
    /// Lateral offset of the camera from the centre line, m, positive = right.
    pub cam_x_m: f64,
    /// Distance of the camera from the corridor's start wall, m.
    pub cam_z_m: f64,
    pub cam_height_m: f64,
    pub yaw_rad: f64,
    pub pitch_rad: f64,
    pub roll_rad: f64,
    /// Horizontal field of view, rad.
    pub hfov_rad: f64,
    /// Vanishing point of the corridor direction, raw sub-pixel pixels (may lie outside).
    pub vp_u: f64,
    pub vp_v: f64,
    /// A second point of the median line (the image of the floor's centre line), below the VP.
    pub median_u: f64,
    pub median_v: f64,
    /// Features and ω of the paper profile (pinv), computed even where the VP is outside the
    /// frame: the sign of `omega` is then the true turn direction.
    pub x_v: f64,
    pub y_v: f64,
    pub theta_v: f64,
    pub rho: f64,
    /// rad/s, clockwise-positive (turn right > 0).
    pub omega: f64,
    /// Number of person-sized occluders standing in the corridor.
    pub occluders: u32,
}

pub const TRUTH_COLUMNS: &[&str] = &[
    "image",
    "reliable",
    "width",
    "height",
    "fx",
    "fy",
    "cx",
    "cy",
    "corridor_width_m",
    "corridor_height_m",
    "corridor_length_m",
    "cam_x_m",
    "cam_z_m",
    "cam_height_m",
    "yaw_rad",
    "pitch_rad",
    "roll_rad",
    "hfov_rad",
    "vp_u",
    "vp_v",
    "median_u",
    "median_v",
    "x_v",
    "y_v",
    "theta_v",
    "rho",
    "omega",
    "occluders",
];

/// Read truth.csv; a non-finite number is an error naming its line and column.
pub fn read_truth(path: &Path) -> Result<Vec<TruthRow>, SchemaError> {
    let rows: Vec<TruthRow> = crate::io::read_csv(path, TRUTH_COLUMNS)?;
    for (i, r) in rows.iter().enumerate() {
        let values = [
            ("fx", r.fx),
            ("fy", r.fy),
            ("cx", r.cx),
            ("cy", r.cy),
            ("corridor_width_m", r.corridor_width_m),
            ("corridor_height_m", r.corridor_height_m),
            ("corridor_length_m", r.corridor_length_m),
            ("cam_x_m", r.cam_x_m),
            ("cam_z_m", r.cam_z_m),
            ("cam_height_m", r.cam_height_m),
            ("yaw_rad", r.yaw_rad),
            ("pitch_rad", r.pitch_rad),
            ("roll_rad", r.roll_rad),
            ("hfov_rad", r.hfov_rad),
            ("vp_u", r.vp_u),
            ("vp_v", r.vp_v),
            ("median_u", r.median_u),
            ("median_v", r.median_v),
            ("x_v", r.x_v),
            ("y_v", r.y_v),
            ("theta_v", r.theta_v),
            ("rho", r.rho),
            ("omega", r.omega),
        ];
        if let Some((column, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(SchemaError::at(path, Some(i as u64 + 2), format!("non-finite value {v} in {column}")));
        }
    }
    Ok(rows)
}

/// Image encoding of a synth run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SynthFormat {
    Png,
    Jpg,
}

impl SynthFormat {
    pub fn extension(self) -> &'static str {
        match self {
            SynthFormat::Png => "png",
            SynthFormat::Jpg => "jpg",
        }
    }
}

/// `synth.json`: the parameters of a `corridor synth` run. The same parameters and tool version
/// give byte-identical outputs, so this file is enough to regenerate any image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthManifest {
    pub schema_version: u32,
    pub tool_version: String,
    pub seed: u64,
    pub count: u32,
    pub width: u32,
    pub height: u32,
    pub unreliable_share: f64,
    pub format: SynthFormat,
    /// JPEG quality 1..=100 (only used with `format: jpg`).
    pub jpeg_quality: u8,
    /// Supersampling: each pixel averages `supersampling²` rays.
    pub supersampling: u32,
    /// The ranges corridors and camera poses were drawn from (absent in files written before
    /// they became configurable: those used the defaults).
    #[serde(default)]
    pub ranges: SynthRanges,
}

/// Uniform ranges `[low, high]` that synth draws each image's corridor and camera from.
/// The defaults are the documented ones of `sample_data/README.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SynthRanges {
    /// Corridor width, m.
    pub corridor_width_m: [f64; 2],
    /// Corridor height, m.
    pub corridor_height_m: [f64; 2],
    /// Camera height above the floor, m (kept 0.3 m under the ceiling).
    pub camera_height_m: [f64; 2],
    /// Camera pitch, degrees, positive = down.
    pub pitch_deg: [f64; 2],
    /// Camera roll, degrees.
    pub roll_deg: [f64; 2],
    /// Horizontal field of view, degrees.
    pub hfov_deg: [f64; 2],
}

impl Default for SynthRanges {
    fn default() -> Self {
        SynthRanges {
            corridor_width_m: [1.6, 3.2],
            corridor_height_m: [2.4, 3.2],
            camera_height_m: [0.6, 1.4],
            pitch_deg: [-3.0, 10.0],
            roll_deg: [-3.0, 3.0],
            hfov_deg: [55.0, 75.0],
        }
    }
}

impl SynthRanges {
    /// Check every range is finite, ordered and physically possible; the error names the range.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            ("corridor-width", self.corridor_width_m, 0.8, 20.0),
            ("corridor-height", self.corridor_height_m, 1.0, 20.0),
            ("camera-height", self.camera_height_m, 0.05, 19.0),
            ("pitch", self.pitch_deg, -45.0, 45.0),
            ("roll", self.roll_deg, -45.0, 45.0),
            ("hfov", self.hfov_deg, 10.0, 150.0),
        ];
        for (name, [lo, hi], min, max) in all {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                return Err(format!("--{name} {lo},{hi}: need {min} <= LOW <= HIGH <= {max}"));
            }
        }
        if self.camera_height_m[0] + 0.3 > self.corridor_height_m[1] {
            return Err("--camera-height: the camera must fit 0.3 m under the ceiling".into());
        }
        Ok(())
    }
}

/// Read synth.json, rejecting other schema versions.
pub fn read_synth_manifest(path: &Path) -> Result<SynthManifest, SchemaError> {
    crate::io::read_versioned_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_of_a_serialized_row_is_the_column_table() {
        let row = TruthRow {
            image: "images/a.png".into(),
            reliable: true,
            width: 4,
            height: 3,
            fx: 1.0,
            fy: 1.0,
            cx: 2.0,
            cy: 1.5,
            corridor_width_m: 2.0,
            corridor_height_m: 2.5,
            corridor_length_m: 40.0,
            cam_x_m: 0.1,
            cam_z_m: 3.0,
            cam_height_m: 1.0,
            yaw_rad: 0.1,
            pitch_rad: 0.05,
            roll_rad: 0.0,
            hfov_rad: 1.1,
            vp_u: 2.5,
            vp_v: 1.0,
            median_u: 2.0,
            median_v: 3.0,
            x_v: 0.01,
            y_v: 0.0,
            theta_v: 0.2,
            rho: 0.001,
            omega: 1.0,
            occluders: 0,
        };
        let bytes = crate::io::csv_bytes(std::slice::from_ref(&row)).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert_eq!(text.lines().next().unwrap(), TRUTH_COLUMNS.join(","));
        let back: Vec<TruthRow> = crate::io::read_csv_from(Path::new("t.csv"), &bytes[..], TRUTH_COLUMNS).unwrap();
        assert_eq!(back, vec![row]);
        let bad = text.replace(",0.01,", ",NaN,");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("truth.csv");
        std::fs::write(&p, bad).unwrap();
        assert!(read_truth(&p).unwrap_err().to_string().contains("truth.csv:2: non-finite"));
    }

    #[test]
    fn ranges_validation_names_the_bad_range() {
        assert!(SynthRanges::default().validate().is_ok());
        let r = SynthRanges { pitch_deg: [5.0, -5.0], ..SynthRanges::default() };
        assert!(r.validate().unwrap_err().starts_with("--pitch 5,-5"));
        let r = SynthRanges { hfov_deg: [f64::NAN, 60.0], ..SynthRanges::default() };
        assert!(r.validate().unwrap_err().starts_with("--hfov"));
        let r = SynthRanges { camera_height_m: [3.0, 3.0], ..SynthRanges::default() };
        assert!(r.validate().unwrap_err().contains("under the ceiling"));
    }

    #[test]
    fn manifest_rejects_other_versions() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("synth.json");
        let m = SynthManifest {
            schema_version: crate::SCHEMA_VERSION,
            tool_version: "0.1.0".into(),
            seed: 7,
            count: 3,
            width: 32,
            height: 24,
            unreliable_share: 0.1,
            format: SynthFormat::Jpg,
            jpeg_quality: 90,
            supersampling: 2,
            ranges: SynthRanges { hfov_deg: [40.0, 50.0], ..SynthRanges::default() },
        };
        std::fs::write(&p, serde_json::to_vec(&m).unwrap()).unwrap();
        assert_eq!(read_synth_manifest(&p).unwrap(), m);
        // A manifest written before the ranges existed reads with the default ranges.
        let mut old = serde_json::to_value(&m).unwrap();
        old.as_object_mut().unwrap().remove("ranges");
        std::fs::write(&p, old.to_string()).unwrap();
        assert_eq!(read_synth_manifest(&p).unwrap().ranges, SynthRanges::default());
        let text = serde_json::to_string(&m).unwrap().replace("\"schema_version\":1", "\"schema_version\":9");
        std::fs::write(&p, text).unwrap();
        assert!(read_synth_manifest(&p).unwrap_err().to_string().contains("unsupported schema_version"));
    }
}
