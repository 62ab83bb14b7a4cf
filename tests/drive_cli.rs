//! End-to-end test of `corridor drive` through the real binary.

use std::process::Command;

mod common;
use common::corridor;

#[test]
fn drive_gt_writes_metrics_plots_and_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let o = corridor(&[
        "drive",
        "--controller",
        "gt",
        "--runs",
        "3",
        "--seed",
        "2",
        "--frames",
        "20",
        "--size",
        "64x48",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("gt: 3/3 runs reached the end"));
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 4, "{runs}");
    assert!(runs.lines().next().unwrap().starts_with("run,controller,outcome,reached_end,collided,time_s"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["runs"], 3);
    assert_eq!(summary["success_rate"], 1.0);
    let plot = corridor_schema::image_io::load_rgb(&out.join("trajectories.png")).unwrap();
    assert_eq!(plot.width(), 840);
    let frames = corridor_schema::image_io::load_rgb(&out.join("frames.png")).unwrap();
    assert_eq!(frames.height(), 48);
    assert!(frames.width() > 64, "several frames side by side");

    // The same folder again without --frames: no camera strip of the earlier run left beside it.
    let o = corridor(&[
        "drive",
        "--controller",
        "gt",
        "--runs",
        "1",
        "--seed",
        "7",
        "--size",
        "64x48",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("frames.png").exists(), "the earlier drive's frames.png is still there");
    assert_eq!(std::fs::read_to_string(out.join("runs.csv")).unwrap().lines().count(), 2);

    let o = corridor(&["drive", "--controller", "nope", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown --controller `nope`"));
    let o = corridor(&["drive", "--rate", "0", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--rate = 0 is out of range: it must be finite and in (0, 100] Hz")
    );
}

/// The issues score drive with `corridor drive --controller … --runs 20 --seed 31` and no folder:
/// the summary line alone, nothing written; the same runs as with `--out` (runs.csv agrees).
#[test]
fn drive_without_out_prints_the_summary_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["drive", "--controller", "gt", "--runs", "2", "--seed", "5", "--size", "64x48"];
    let o = Command::new(env!("CARGO_BIN_EXE_corridor")).args(args).current_dir(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(line.starts_with("gt: "), "{line}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "wrote files without --out");

    let out = dir.path().join("with_out");
    let mut with_out: Vec<&str> = args.to_vec();
    with_out.extend(["--out", out.to_str().unwrap()]);
    let o2 = corridor(&with_out);
    assert!(o2.status.success(), "{}", String::from_utf8_lossy(&o2.stderr));
    assert_eq!(String::from_utf8_lossy(&o2.stdout), line, "same runs, same summary");
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let reached = runs.lines().skip(1).filter(|l| l.split(',').nth(3) == Some("true")).count();
    assert!(line.contains(&format!("{reached}/2 runs reached the end")), "{line} vs\n{runs}");

    let o = corridor(&["drive", "--runs", "1", "--frames", "3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give --out DIR"));
}
