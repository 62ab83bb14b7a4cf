//! The real binary in a real X window (Xvfb, eframe glow on llvmpipe), clicked with xdotool by
//! `annotator/scripts/screenshot.sh`: the journal must hold the VP + median pair the script
//! aimed at. Skips (with a note) where Xvfb, xdotool or ImageMagick are missing; `.ci/run`
//! installs them.

use corridor_schema::{AnnotationRecord, Status};
use std::process::Command;

/// A script of `annotator/scripts/`. The folder comes from Cargo at run time: the compile-time
/// `env!("CARGO_MANIFEST_DIR")` is the checkout that built this test, and Cargo keeps a test
/// binary built from an identical checkout elsewhere when both share a `CARGO_TARGET_DIR` (a
/// clone in another folder then ran a script path that no longer existed).
fn script(name: &str) -> std::path::PathBuf {
    let dir = std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into());
    std::path::Path::new(&dir).join("scripts").join(name)
}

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
        .arg(script("screenshot.sh"))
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

/// Issue 16's acceptance in a real window: `corridor propose DIR`, the annotator on DIR, Enter
/// five times (`scripts/propose_accept.sh`) gives five records with origin "proposal", marks
/// equal to the proposals, and active time > 0. Needs the `corridor` binary next to this
/// package's (as `cargo test --workspace` builds it); skips with a note where it or the X tools
/// are missing.
#[test]
fn propose_then_enter_five_times_saves_the_proposals_unchanged() {
    use corridor_schema::{Origin, read_journal};
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import"].into_iter().filter(|t| !have(t)).collect();
    let corridor = std::path::Path::new(env!("CARGO_BIN_EXE_corridor-annotator"))
        .with_file_name(format!("corridor{}", std::env::consts::EXE_SUFFIX));
    if !missing.is_empty() || !corridor.exists() {
        eprintln!("skipping the propose + Enter test: {missing:?} not installed or {} not built", corridor.display());
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("src");
    let synth = Command::new(&corridor)
        .args(["synth", "--out", dir.to_str().unwrap(), "--count", "5", "--seed", "4", "--size", "640x480"])
        .args(["--unreliable-share", "0"])
        .output()
        .unwrap();
    assert!(synth.status.success(), "{}", String::from_utf8_lossy(&synth.stderr));
    // An unannotated folder: only the images.
    std::fs::remove_file(dir.join("annotations.jsonl")).unwrap();
    let out = Command::new("bash")
        .arg(script("propose_accept.sh"))
        .args([dir.to_str().unwrap(), "5"])
        .env("ANNOTATOR_BIN", env!("CARGO_BIN_EXE_corridor-annotator"))
        .env("CORRIDOR_BIN", &corridor)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "propose_accept.sh failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let read = |name: &str| -> Vec<AnnotationRecord> {
        let j = read_journal(&dir.join(name)).unwrap();
        assert!(j.errors.is_empty(), "{:?}", j.errors);
        j.records.into_iter().map(|(_, r)| r).collect()
    };
    let proposals = read("proposals.jsonl");
    let recs = read("annotations.jsonl");
    assert_eq!(proposals.len(), 5);
    assert!(proposals.iter().all(|p| p.status == Status::Annotated), "TVS answers every one of these corridors");
    assert_eq!(recs.len(), 5, "{recs:?}");
    for (r, p) in recs.iter().zip(&proposals) {
        assert_eq!(
            (r.image.as_str(), r.status, r.origin, r.annotator.as_str()),
            (p.image.as_str(), Status::Annotated, Some(Origin::Proposal), "demo")
        );
        let (a, b) = (r.vp.unwrap(), p.vp.unwrap());
        assert!((a[0] - b[0]).abs() <= 1e-6 && (a[1] - b[1]).abs() <= 1e-6, "{a:?} vs {b:?}");
        let (a, b) = (r.median.unwrap(), p.median.unwrap());
        assert!((a[0] - b[0]).abs() <= 1e-6 && (a[1] - b[1]).abs() <= 1e-6, "{a:?} vs {b:?}");
        assert!(r.elapsed_ms.unwrap() > 0, "{r:?}");
        assert_eq!((r.sha256.as_str(), r.width, r.height), (p.sha256.as_str(), p.width, p.height));
    }
}
