//! The real binary in a real X window (Xvfb, eframe glow on llvmpipe), clicked with xdotool by
//! `annotator/scripts/screenshot.sh`: the journal must hold the VP + median pair the script
//! aimed at. Skips (with a note) where Xvfb, xdotool or ImageMagick are missing; `.ci/run`
//! installs them.

use corridor_schema::{AnnotationRecord, Status};
use std::process::Command;

fn have(tool: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {tool}")]).output().is_ok_and(|o| o.status.success())
}

#[test]
fn a_real_window_saves_the_clicks_xdotool_makes_and_a_screenshot_is_taken() {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "convert", "import"].into_iter().filter(|t| !have(t)).collect();
    if !missing.is_empty() {
        eprintln!("skipping the real-window test: {missing:?} not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let out = Command::new("bash")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/screenshot.sh"))
        .arg(&shot)
        .env("ANNOTATOR_BIN", env!("CARGO_BIN_EXE_corridor-annotator"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "screenshot.sh failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let rec: AnnotationRecord = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(rec.status, Status::Annotated);
    assert_eq!((rec.width, rec.height), (1280, 960));
    // The script aims at (760, 330) and (760, 900); the pointer moves in whole screen pixels of
    // about 1.4 image pixels at this window size.
    let (vp, med) = (rec.vp.unwrap(), rec.median.unwrap());
    assert!((vp[0] - 760.0).abs() < 1.5 && (vp[1] - 330.0).abs() < 1.5, "{vp:?}");
    assert!((med[0] - 760.0).abs() < 1.5 && (med[1] - 900.0).abs() < 1.5, "{med:?}");
    let png = image::open(&shot).unwrap();
    assert_eq!((png.width(), png.height()), (1280, 820));
}
