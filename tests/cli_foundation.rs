//! End-to-end tests of `corridor omega`, `deep-feature` and `label` through the real binary.

use std::path::Path;

mod common;
use common::{corridor, stderr, stdout};

/// DESIGN §2: VP, median point, size, ω(pinv), ω(transpose).
const EXAMPLES: [(&str, &str, &str, f64, f64); 4] = [
    ("150,100", "60,224", "224,224", 0.823595, 0.823674),
    ("70,110", "70,224", "224,224", -0.740048, -0.740129),
    ("220,105", "180,224", "224,224", 2.084474, 2.086050),
    ("450,200", "120,480", "640,480", 0.985231, 0.985364),
];

#[test]
fn omega_prints_the_worked_examples_for_both_forms() {
    for (vp, m, size, pinv, transpose) in EXAMPLES {
        for (form, want) in [("pinv", pinv), ("transpose", transpose)] {
            let o = corridor(&["omega", "--vp", vp, "--median", m, "--size", size, "--form", form]);
            assert!(o.status.success(), "{}", stderr(&o));
            let got: f64 = stdout(&o).trim().parse().unwrap();
            assert!((got - want).abs() <= 1e-6, "{vp} {m} {form}: {got} vs {want}");
        }
    }
    // The default form is pinv, printed to 6 decimals.
    let o = corridor(&["omega", "--vp", "150,100", "--median", "60,224", "--size", "224,224"]);
    assert_eq!(stdout(&o).trim(), "0.823595");
}

#[test]
fn omega_json_and_negative_coordinates() {
    let k = ["--profile", "normalized", "--fx", "300", "--fy", "300", "--cx", "160", "--cy", "120"];
    for median in [vec!["--median", "-40,300"], vec!["--median=-40,300"]] {
        let mut args = vec!["omega", "--vp", "-400,100", "--size", "320,240", "--json"];
        args.extend(&median);
        args.extend(k);
        let o = corridor(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        let x_v = v["x_v"].as_f64().unwrap();
        assert!((x_v - (-560.0 / 300.0)).abs() < 1e-12, "{v}");
        assert!(v["omega"].as_f64().unwrap() < 0.0, "VP far left must turn left: {v}");
    }
    // The paper profile refuses a VP outside the frame, with exit 1 and a reason.
    let o = corridor(&["omega", "--vp", "-400,100", "--median", "-40,300", "--size", "320,240"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("outside the 320x240 frame"), "{}", stderr(&o));
    // A usage error is exit 2.
    let o = corridor(&["omega", "--vp", "1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn deep_feature_inverts_the_simplified_law() {
    let o = corridor(&["deep-feature", "--omega", "-0.74"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let x: f64 = stdout(&o).trim().parse().unwrap();
    assert!((100.0 * (x + x * x * x) - (-0.74)).abs() < 1e-6, "{x}");
}

fn record(image: &str, rest: &str) -> String {
    format!(
        r#"{{"schema_version":1,"image":"{image}","sha256":"","width":224,"height":224,"annotator":"a","time":"2026-01-01T00:00:00Z",{rest}}}"#
    )
}

#[test]
fn label_writes_good_rows_and_reports_bad_lines_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("annotations.jsonl");
    let lines = [
        record("a.png", r#""status":"annotated","vp":[150,100],"median":[60,224]"#),
        "{this is not json".to_string(),
        record("b.png", r#""status":"annotated","vp":[70,110],"median":[70,224]"#)
            .replace(r#""schema_version":1"#, r#""schema_version":9"#),
        record("c.png", r#""status":"annotated","vp":[NaN,110],"median":[70,224]"#),
        record("d.png", r#""status":"unreliable""#),
        // Superseded by the next line (same image and annotator): the last record wins.
        record("e.png", r#""status":"annotated","vp":[10,10],"median":[10,224]"#),
        record("e.png", r#""status":"annotated","vp":[220,105],"median":[180,224]"#),
    ];
    std::fs::write(&journal, lines.join("\n") + "\n").unwrap();
    let out = dir.path().join("labels.csv");
    let o = corridor(&["label", journal.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    let j = journal.display().to_string();
    assert!(err.contains(&format!("{j}:2: malformed JSON")), "{err}");
    assert!(err.contains(&format!("{j}:3: unsupported schema_version 9")), "{err}");
    assert!(err.contains(&format!("{j}:4: malformed JSON")), "{err}");
    assert!(err.contains("3 bad records"), "{err}");
    let labels = corridor_schema::labels::read_labels(Path::new(&out)).unwrap();
    let images: Vec<&str> = labels.iter().map(|r| r.image.as_str()).collect();
    assert_eq!(images, ["a.png", "e.png"]);

    // A journal that lived through a crash: a record torn mid-write, sealed by the annotator's
    // next start and followed by more work. The fragment is a warning, not a bad record, so a
    // script's `corridor label … && corridor build …` goes on; the rows are the same.
    let (a, e) = (&lines[0], &lines[6]);
    std::fs::write(&journal, format!("{a}\n{}\n{e}\n{}", &e[..e.len() / 2], &a[..25])).unwrap();
    let o = corridor(&["label", journal.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains(&format!("warning: {j}:2: record cut short")), "{err}");
    assert!(err.contains(&format!("warning: {j}:4: record cut short")), "{err}");
    assert!(err.contains("0 bad records"), "{err}");
    assert_eq!(corridor_schema::labels::read_labels(Path::new(&out)).unwrap(), labels);
    assert!((labels[0].omega - 0.823595).abs() < 1e-6);
    assert!((labels[1].omega - 2.084474).abs() < 1e-6);
    assert_eq!(labels[0].profile, "paper");
    assert_eq!(labels[0].form, "pinv");
}

#[test]
fn label_of_a_clean_journal_exits_0_and_segments_work() {
    let dir = tempfile::tempdir().unwrap();
    let journal = dir.path().join("annotations.jsonl");
    // Segments through the VP (150, 100) whose midpoint locus passes through (60, 224).
    let (vu, vv) = (150.0, 100.0);
    let at = |du_per_dv: f64, dv: f64| [vu + du_per_dv * dv, vv + dv];
    let sl = -90.0 / 124.0 - 0.8;
    let sr = 2.0 * (-90.0 / 124.0) - sl;
    let (l1, l2, r1, r2) = (at(sl, 40.0), at(sl, 120.0), at(sr, 30.0), at(sr, 110.0));
    let seg = format!(
        r#""status":"annotated","segments":{{"left":[[{},{},{},{}]],"right":[[{},{},{},{}]]}}"#,
        l1[0], l1[1], l2[0], l2[1], r1[0], r1[1], r2[0], r2[1]
    );
    std::fs::write(&journal, record("s.png", &seg) + "\n").unwrap();
    let out = dir.path().join("labels.csv");
    let o = corridor(&["label", journal.to_str().unwrap(), "--out", out.to_str().unwrap(), "--form", "transpose"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let labels = corridor_schema::labels::read_labels(&out).unwrap();
    assert!((labels[0].omega - 0.823674).abs() < 1e-6, "{:?}", labels[0]);
}

/// `corridor … | head` ends as `cat … | head` does: killed by SIGPIPE, with nothing on stderr.
/// Before, `predict` panicked with a backtrace ("failed printing to stdout") and `tvs` said
/// "error: Broken pipe" with exit 1. The reader here closes its end at once, before the command
/// has read a single image, so its first write meets a closed pipe.
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_a_command_quietly_as_cat_does() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    let root = &common::checkout();
    let model = root.join("models/synth");
    let images: Vec<String> =
        (0..3).map(|i| root.join(format!("sample_data/images/synth_{i:06}.jpg")).display().to_string()).collect();
    let predict =
        [&["predict", model.to_str().unwrap(), "--json"][..], &images.iter().map(String::as_str).collect::<Vec<_>>()]
            .concat();
    let tvs = [&["tvs"][..], &images.iter().map(String::as_str).collect::<Vec<_>>()].concat();
    for args in [predict, tvs] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_corridor"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.signal(), Some(libc::SIGPIPE), "{}: {:?} {}", args[0], o.status, stderr(&o));
        assert!(stderr(&o).is_empty(), "{}: {}", args[0], stderr(&o));
    }
    // Its output is whole where the reader reads on.
    let o = corridor(&[&["tvs"][..], &images.iter().map(String::as_str).collect::<Vec<_>>()].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).lines().filter(|l| l.contains(": vp (")).count(), 3, "{}", stdout(&o));
}

/// `corridor annotate ARGS…` becomes corridor-annotator run with ARGS as they are (hyphens,
/// spaces, `--help` included): its pid, its exit code; a missing annotator is named.
#[cfg(unix)]
#[test]
fn annotate_hands_its_arguments_and_exit_code_to_the_annotator() {
    use std::os::unix::fs::PermissionsExt;
    use std::process::Command;
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("fake-annotator");
    std::fs::write(&fake, "#!/bin/sh\nprintf '%s\\n' \"$@\"\nexit 3\n").unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let run = |annotator: &Path, args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_corridor"))
            .arg("annotate")
            .args(args)
            .env("CORRIDOR_ANNOTATOR", annotator)
            .output()
            .unwrap()
    };
    let args = ["my photos", "--annotator", "alice", "--mode", "judge", "--help", "-x"];
    let o = run(&fake, &args);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(stdout(&o).lines().collect::<Vec<_>>(), args);
    // It takes corridor's place (exec): the pid a user would `kill` is the annotator's.
    let pid = dir.path().join("pid-annotator");
    std::fs::write(&pid, "#!/bin/sh\necho $$\n").unwrap();
    std::fs::set_permissions(&pid, std::fs::Permissions::from_mode(0o755)).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_corridor"))
        .arg("annotate")
        .env("CORRIDOR_ANNOTATOR", &pid)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let id = child.id();
    let o = child.wait_with_output().unwrap();
    assert_eq!(stdout(&o).trim(), id.to_string());
    let o = run(&dir.path().join("nope"), &["sample_data"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope") && stderr(&o).contains("starting"), "{}", stderr(&o));
    // Built beside corridor (as `cargo test --workspace` builds it), the real one answers.
    let beside = Path::new(env!("CARGO_BIN_EXE_corridor")).with_file_name("corridor-annotator");
    if beside.is_file() {
        let o = Command::new(env!("CARGO_BIN_EXE_corridor"))
            .args(["annotate", "--help"])
            .env_remove("CORRIDOR_ANNOTATOR")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stdout(&o).contains("Usage: corridor-annotator"), "{}", stdout(&o));
    }
}
