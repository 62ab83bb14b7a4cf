//! End-to-end tests of `corridor synth` through the real binary.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

mod common;
use common::{corridor, stderr};

/// Every file under `dir`, by relative path.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn synth(out: &Path, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec!["synth", "--out", out.to_str().unwrap(), "--count", "10", "--seed", "42", "--size", "64x48"];
    args.extend(["--threads", threads, "--unreliable-share", "0.3"]);
    args.extend(extra);
    corridor(&args)
}

#[test]
fn same_seed_gives_byte_identical_outputs_at_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = synth(&a, "1", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = synth(&b, "2", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    assert_eq!(fa.len(), 10 + 4, "{:?}", fa.keys());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{k} differs between --threads 1 and 2");
    }
    // Another seed gives other images.
    let c = dir.path().join("c");
    let o = corridor(&["synth", "--out", c.to_str().unwrap(), "--count", "2", "--seed", "43", "--size", "64x48"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(files(&c)["images/synth_000000.png"], fa["images/synth_000000.png"]);
}

#[test]
fn outputs_agree_with_each_other_and_with_corridor_label() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = synth(&out, "2", &["--format", "jpg"]);
    assert!(o.status.success(), "{}", stderr(&o));

    let journal = corridor_schema::read_journal(&out.join("annotations.jsonl")).unwrap();
    assert!(journal.errors.is_empty(), "{:?}", journal.errors);
    let truth = corridor_schema::truth::read_truth(&out.join("truth.csv")).unwrap();
    assert_eq!(journal.records.len(), 10);
    assert_eq!(truth.len(), 10);
    // Exactly round(0.3 · 10) unreliable images, marked consistently everywhere.
    assert_eq!(truth.iter().filter(|r| !r.reliable).count(), 3);
    for ((_, rec), row) in journal.records.iter().zip(&truth) {
        assert_eq!(rec.image, row.image);
        assert!(rec.image.ends_with(".jpg"));
        assert_eq!(rec.annotator, "synth");
        let file = out.join(&rec.image);
        assert_eq!(rec.sha256, corridor_schema::image_io::sha256_file(&file).unwrap());
        let img = corridor_schema::image_io::load_rgb(&file).unwrap();
        assert_eq!((img.width(), img.height()), (64, 48));
        let inside = (0.0..=64.0).contains(&row.vp_u) && (0.0..=48.0).contains(&row.vp_v);
        assert_eq!(row.reliable, inside, "{}", row.image);
        if row.reliable {
            assert_eq!(rec.status, corridor_schema::Status::Annotated);
            assert_eq!(rec.vp, Some([row.vp_u, row.vp_v]));
            let s = rec.segments.as_ref().unwrap();
            assert_eq!(s.left.len() + s.right.len(), 2, "{}: both floor–wall edges in view", rec.image);
        } else {
            assert_eq!(rec.status, corridor_schema::Status::Unreliable);
            assert!(rec.vp.is_none() && rec.median.is_none());
        }
    }

    // Judgments: 3 passes over the unreliable images, each choosing the sign of the true ω.
    let judged = corridor_schema::judgment::read_judgments(&out.join("judgments.csv")).unwrap();
    assert_eq!(judged.len(), 9);
    for j in &judged {
        let row = truth.iter().find(|r| r.image == j.image).unwrap();
        assert!(!row.reliable);
        let want = if row.omega > 0.0 { corridor_schema::Choice::Right } else { corridor_schema::Choice::Left };
        assert_eq!(j.choice, want);
    }

    // `corridor label` on the journal reproduces the ground-truth ω of every reliable image.
    let labels = dir.path().join("labels.csv");
    let o = corridor(&["label", out.join("annotations.jsonl").to_str().unwrap(), "--out", labels.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = corridor_schema::labels::read_labels(&labels).unwrap();
    assert_eq!(rows.len(), 7);
    for r in rows {
        let t = truth.iter().find(|t| t.image == r.image).unwrap();
        assert!((r.omega - t.omega).abs() < 1e-9, "{}: {} vs {}", r.image, r.omega, t.omega);
    }
}

#[test]
fn refuses_to_overwrite_a_run_and_rejects_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let args = ["synth", "--out", out.to_str().unwrap(), "--count", "1", "--size", "32x24"];
    assert!(corridor(&args).status.success());
    let o = corridor(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("already exists"), "{}", stderr(&o));
    let mut again = args.to_vec();
    again.push("--overwrite");
    assert!(corridor(&again).status.success());

    let o = corridor(&["synth", "--out", out.to_str().unwrap(), "--count", "1", "--unreliable-share", "1.5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--unreliable-share must be in [0, 1]"), "{}", stderr(&o));
    let o = corridor(&["synth", "--out", out.to_str().unwrap(), "--count", "1", "--size", "64"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn camera_and_corridor_ranges_are_configurable_and_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let ranges = ["--hfov", "40,45", "--pitch", "-2,-1", "--camera-height", "1.0,1.1", "--corridor-width", "2,2.2"];
    let o = synth(&out, "2", &ranges);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = corridor_schema::truth::read_truth(&out.join("truth.csv")).unwrap();
    assert_eq!(rows.len(), 10);
    for r in &rows {
        let (hfov, pitch) = (r.hfov_rad.to_degrees(), r.pitch_rad.to_degrees());
        assert!((40.0..=45.0).contains(&hfov) && (-2.0..=-1.0).contains(&pitch), "{hfov} {pitch}");
        assert!((1.0..=1.1).contains(&r.cam_height_m) && (2.0..=2.2).contains(&r.corridor_width_m));
    }
    let m = corridor_schema::truth::read_synth_manifest(&out.join("synth.json")).unwrap();
    assert_eq!(m.ranges.hfov_deg, [40.0, 45.0]);
    // A reversed range is bad input (exit 1) that names the flag.
    let o = synth(&dir.path().join("bad"), "1", &["--roll", "3,-3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--roll 3,-3"), "{}", stderr(&o));
}

#[test]
fn the_realistic_look_is_deterministic_recorded_and_regenerable() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let extra = ["--look", "realistic", "--set", "people=1", "--set", "distortion_k=-0.05,-0.02", "--family", "b"];
    for (out, threads) in [(&a, "1"), (&b, "2")] {
        let o = synth(out, threads, &extra);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{k} differs between --threads 1 and 2");
    }
    // synth.json holds the look, the family and every element's chance and range; reading it
    // back regenerates the same image bytes.
    let p = corridor_synth::write::read_params(&a.join("synth.json")).unwrap();
    assert_eq!(p.look, corridor_synth::write::LookKind::Realistic);
    assert_eq!(p.domain.people, 1.0);
    assert_eq!(p.domain.distortion_k, [-0.05, -0.02]);
    assert_eq!(p.domain.family, corridor_synth::real::Family::B);
    assert_eq!(p.ranges.hfov_deg, [45.0, 80.0], "the realistic defaults are recorded");
    let unreliable = corridor_synth::unreliable_indices(&p);
    let it = corridor_synth::item(&p, 3, !unreliable.contains(&3)).unwrap();
    let bytes = corridor_synth::write::encode(&it.image, p.format, p.jpeg_quality).unwrap();
    assert!(bytes == fa["images/synth_000003.png"]);
    // The schema's reader still reads the common part.
    let m = corridor_schema::truth::read_synth_manifest(&a.join("synth.json")).unwrap();
    assert_eq!(m.count, 10);
    // Bad elements are bad input that names them; --set needs the realistic look.
    let o = synth(&dir.path().join("bad"), "1", &["--look", "realistic", "--set", "lockrs=1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("unknown element"), "{}", stderr(&o));
    let o = synth(&dir.path().join("bad2"), "1", &["--set", "lockers=1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--look realistic"), "{}", stderr(&o));
}

/// Issue 14.4: `--synthetic-unreliable-labels` puts a synth folder's unreliable frames into
/// train/val/test with their exact ω (saturated at the reliable range); without it they stay in split `unreliable`; a folder
/// without synth.json is refused.
#[test]
fn build_can_label_unreliable_synthetic_frames_with_their_exact_omega() {
    use corridor_schema::Split;
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let o = corridor(&[
        "synth",
        "--out",
        src.to_str().unwrap(),
        "--count",
        "20",
        "--seed",
        "4",
        "--size",
        "48x36",
        "--unreliable-share",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth = corridor_schema::truth::read_truth(&src.join("truth.csv")).unwrap();
    let build = |out: &str, flag: bool| {
        let out = dir.path().join(out);
        let mut args = vec!["build", src.to_str().unwrap(), "--out", out.to_str().unwrap(), "--seed", "1"];
        if flag {
            args.push("--synthetic-unreliable-labels");
        }
        let o = corridor(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        corridor_schema::dataset::read_metadata(&out.join("metadata.csv")).unwrap()
    };
    let plain = build("plain", false);
    let labeled = build("labeled", true);
    let stem = |image: &str| Path::new(image).file_stem().unwrap().to_string_lossy().into_owned();
    let unreliable: Vec<&corridor_schema::TruthRow> = truth.iter().filter(|r| !r.reliable).collect();
    assert_eq!(unreliable.len(), 10);
    let cap = truth.iter().filter(|r| r.reliable).map(|r| r.omega.abs()).fold(0.0, f64::max);
    assert!(cap > 0.5 && unreliable.iter().any(|r| r.omega.abs() > cap));
    for r in &unreliable {
        let rows_plain: Vec<_> = plain.iter().filter(|m| m.source_id.ends_with(&stem(&r.image))).collect();
        assert!(rows_plain.iter().all(|m| m.split == Split::Unreliable && m.omega.is_none()), "{}", r.image);
        let rows: Vec<_> = labeled.iter().filter(|m| m.source_id.ends_with(&stem(&r.image))).collect();
        assert!(!rows.is_empty(), "{}", r.image);
        for m in rows {
            assert_ne!(m.split, Split::Unreliable, "{}", m.file_name);
            // The exact ω, saturated at the reliable frames' largest |ω| (synth/src/labels.rs).
            assert_eq!(m.omega, Some(r.omega.clamp(-cap, cap)), "{}", m.file_name);
        }
    }
    assert!(labeled.iter().all(|m| m.split != Split::Unreliable));
    // A check of the labeled dataset passes.
    let o = corridor(&["check", dir.path().join("labeled").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A folder without synth.json (as a human's) is refused, naming why.
    std::fs::remove_file(src.join("synth.json")).unwrap();
    let out = dir.path().join("human");
    let o =
        corridor(&["build", src.to_str().unwrap(), "--out", out.to_str().unwrap(), "--synthetic-unreliable-labels"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no synth.json"), "{}", stderr(&o));
}
