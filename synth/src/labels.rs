//! Labels no human can give (issue 14.4): a synthetic frame whose vanishing point has left the
//! frame is `unreliable` in annotations.jsonl (a person could only say left or right), yet its
//! ω is exact in truth.csv. [`unreliable_omegas`] hands those ω to `corridor build
//! --synthetic-unreliable-labels`, which then splits these frames into train/val/test like any
//! labeled image instead of setting them aside.
//!
//! The law's ω grows without bound as the VP leaves the frame (x_v + x_v³, paper eq. 9): at 60°
//! of yaw it is 5–12 rad/s against ±3.4 for frames with the VP in view, and under a squared loss
//! those few frames swamp the rest (measured: a small CNN's test R² fell from 0.65 to 0.43). So
//! each label keeps its exact sign and is saturated at the largest |ω| of the folder's reliable
//! frames — still "turn hard this way", which is all a controller whose ω is clipped (0.6 rad/s
//! in `corridor drive`) can use.
//!
//! Only a folder `corridor synth` wrote qualifies (synth.json + truth.csv, and the journal's
//! record of each frame by annotator `synth`): a human-annotated folder has no geometric ω.

use crate::write::ANNOTATOR;
use anyhow::{Context, Result, bail};
use corridor_schema::Status;
use std::collections::BTreeMap;
use std::path::Path;

/// Image (relative to `source`) → ω (rad/s, clockwise-positive) of every frame that the journal
/// marks unreliable and truth.csv knows: the exact ω saturated at the largest |ω| of the
/// reliable frames (see the module docs).
pub fn unreliable_omegas(source: &Path) -> Result<BTreeMap<String, f64>> {
    let manifest = source.join("synth.json");
    if !manifest.is_file() {
        bail!(
            "{}: no synth.json — --synthetic-unreliable-labels needs a folder written by `corridor synth` \
             (a human-annotated folder has no geometric ω)",
            manifest.display()
        );
    }
    crate::write::read_params(&manifest)?;
    let truth_path = source.join("truth.csv");
    let truth = corridor_schema::truth::read_truth(&truth_path).with_context(|| "reading the ground truth")?;
    let journal = corridor_schema::read_journal(&source.join("annotations.jsonl"))?;
    let latest = journal.latest();
    let cap = truth.iter().filter(|r| r.reliable).map(|r| r.omega.abs()).fold(0.0, f64::max);
    if cap == 0.0 {
        bail!("{}: no reliable frame to take the range of ω from", truth_path.display());
    }
    let mut out = BTreeMap::new();
    for (i, row) in truth.iter().enumerate() {
        if row.reliable {
            continue;
        }
        let synth_says_unreliable = latest
            .get(&(row.image.clone(), ANNOTATOR.to_string()))
            .is_some_and(|(_, r)| r.status == Status::Unreliable);
        if !synth_says_unreliable {
            bail!(
                "{}:{}: {} is unreliable in truth.csv but annotations.jsonl has no `synth` record marking it so",
                truth_path.display(),
                i + 2,
                row.image
            );
        }
        out.insert(row.image.clone(), row.omega.clamp(-cap, cap));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::write::{SynthParams, generate};
    use corridor_core::camera::ImageSize;
    use indicatif::ProgressBar;

    #[test]
    fn unreliable_frames_get_their_truth_omega_and_other_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = SynthParams { unreliable_share: 0.5, ..SynthParams::new(6, 5, ImageSize::new(32, 24)) };
        generate(&p, dir.path(), false, &ProgressBar::hidden()).unwrap();
        let got = unreliable_omegas(dir.path()).unwrap();
        let truth = corridor_schema::truth::read_truth(&dir.path().join("truth.csv")).unwrap();
        let cap = truth.iter().filter(|r| r.reliable).map(|r| r.omega.abs()).fold(0.0, f64::max);
        // Every unreliable frame's ω lies past the reliable range, so each label is ±cap with
        // the sign of the exact ω.
        let want: BTreeMap<String, f64> =
            truth.iter().filter(|r| !r.reliable).map(|r| (r.image.clone(), cap.copysign(r.omega))).collect();
        assert_eq!(got.len(), 3);
        assert_eq!(got, want);
        assert!(truth.iter().filter(|r| !r.reliable).all(|r| r.omega.abs() > cap));
        // The sign is the turn direction of judgments.csv.
        let judged = corridor_schema::judgment::read_judgments(&dir.path().join("judgments.csv")).unwrap();
        for j in judged {
            assert_eq!(got[&j.image] > 0.0, j.choice == corridor_schema::Choice::Right);
        }
        // A folder without synth.json (a human's) is refused with a reason.
        std::fs::remove_file(dir.path().join("synth.json")).unwrap();
        let e = unreliable_omegas(dir.path()).unwrap_err().to_string();
        assert!(e.contains("no synth.json"), "{e}");
    }
}
