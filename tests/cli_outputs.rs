//! End-to-end tests, through the real binary, of what `augment`, `synth`, `deep-feature` and
//! `eval --annotations` write or print: an output folder is never mixed with an earlier run's
//! files nor placed inside its own source, `--force` / `--overwrite` replace only their own kind
//! of folder and as a whole, the deep feature is finite and precise at every scale, and a bad
//! annotation journal is an error rather than a silent fallback.
//!
//! Inputs are tiny `corridor synth` folders in a temporary directory.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;
use std::process::Output;

mod common;
use common::{corridor, p, stderr};

/// The file names directly in `dir`.
fn names(dir: &Path) -> BTreeSet<String> {
    fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
}

fn pngs(dir: &Path) -> usize {
    names(dir).iter().filter(|n| n.ends_with(".png")).count()
}

/// `corridor synth` of `count` 32×24 images into `out`, plus its labels.csv at `labels`.
fn source(out: &Path, count: &str, labels: &Path) {
    let o = corridor(&["synth", "--out", p(out), "--count", count, "--seed", "5", "--size", "32x24"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = corridor(&["label", p(&out.join("annotations.jsonl")), "--out", p(labels)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn augment(images: &Path, labels: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["augment", p(images), "--labels", p(labels), "--out", p(out)];
    args.extend(extra);
    corridor(&args)
}

/// Rows of augment.csv (header excluded).
fn csv_rows(path: &Path) -> usize {
    fs::read_to_string(path).unwrap().lines().count() - 1
}

#[test]
fn augment_refuses_a_non_empty_out_and_force_replaces_it_as_a_whole() {
    let dir = tempfile::tempdir().unwrap();
    let (src, labels, out) = (dir.path().join("src"), dir.path().join("labels.csv"), dir.path().join("noisy"));
    source(&src, "10", &labels);
    let images = src.join("images");
    let o = augment(&images, &labels, &out, &["--seed", "1", "--all-noises"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = pngs(&out);
    assert_eq!(first, csv_rows(&out.join("augment.csv")));
    let before: Vec<(String, Vec<u8>)> =
        names(&out).into_iter().map(|n| (n.clone(), fs::read(out.join(n)).unwrap())).collect();

    // Into the same folder again: refused, the folder untouched.
    let o = augment(&images, &labels, &out, &["--seed", "2"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    let after: Vec<(String, Vec<u8>)> =
        names(&out).into_iter().map(|n| (n.clone(), fs::read(out.join(n)).unwrap())).collect();
    assert!(before == after, "a refused run changed {}", out.display());

    // With --force the old run is replaced as a whole: one noise per image, no leftovers.
    let o = augment(&images, &labels, &out, &["--seed", "2", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&out.join("augment.csv"));
    assert_eq!(pngs(&out), rows);
    assert!(rows < first, "{rows} rows after --force, {first} before");
    assert_eq!(names(dir.path()), ["labels.csv", "noisy", "src"].map(String::from).into(), "staging left behind");

    // A --force run that fails (no label resolves to an image) leaves the old run intact.
    let text = fs::read_to_string(&labels).unwrap();
    let bad = dir.path().join("bad.csv");
    fs::write(&bad, text.replace("images/", "gone/")).unwrap();
    let o = augment(&images, &bad, &out, &["--force"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(csv_rows(&out.join("augment.csv")), rows);
    assert_eq!(pngs(&out), rows);

    // --force never deletes a folder that is not an augment output.
    let mine = dir.path().join("mine");
    fs::create_dir(&mine).unwrap();
    fs::write(mine.join("thesis.tex"), b"x").unwrap();
    let o = augment(&images, &labels, &mine, &["--force"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not a corridor augment output"), "{}", stderr(&o));
    assert_eq!(names(&mine), BTreeSet::from(["thesis.tex".to_string()]));

    // An existing empty folder is fine without --force.
    let empty = dir.path().join("empty");
    fs::create_dir(&empty).unwrap();
    let o = augment(&images, &labels, &empty, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(pngs(&empty), csv_rows(&empty.join("augment.csv")));
}

#[test]
fn augment_never_writes_into_its_source_and_a_missing_source_is_one_error() {
    let dir = tempfile::tempdir().unwrap();
    let (src, labels) = (dir.path().join("src"), dir.path().join("labels.csv"));
    source(&src, "6", &labels);
    let images = src.join("images");
    let clean = names(&images);
    let dotdot = images.join("..").join("images").join("x");
    for (out, why) in [
        (images.clone(), "is IMAGES_DIR itself"),
        (images.join("noisy"), "lies inside"),
        (dotdot, "lies inside"),
        (src.clone(), "contains IMAGES_DIR"),
    ] {
        for force in [false, true] {
            let o = augment(&images, &labels, &out, if force { &["--force"] } else { &[] });
            assert_eq!(o.status.code(), Some(1), "{}: {}", out.display(), stderr(&o));
            assert!(stderr(&o).contains(why), "{}: {}", out.display(), stderr(&o));
        }
    }
    assert_eq!(names(&images), clean, "the source folder changed");
    assert!(src.join("annotations.jsonl").is_file());

    let out = dir.path().join("out");
    let o = augment(&dir.path().join("nope"), &labels, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("IMAGES_DIR") && err.contains("nope") && err.contains("not found"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!out.exists(), "a failed run wrote {}", out.display());
}

fn synth(out: &Path, count: &str, seed: &str, extra: &[&str]) -> Output {
    let mut args = vec!["synth", "--out", p(out), "--count", count, "--seed", seed, "--size", "32x24"];
    args.extend(extra);
    corridor(&args)
}

#[test]
fn synth_overwrite_replaces_the_run_as_a_whole_and_only_a_synth_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    assert!(synth(&out, "12", "0", &[]).status.success());
    fs::write(out.join("images").join("my_photo.png"), b"not synth's").unwrap();
    let o = synth(&out, "5", "9", &["--overwrite", "--format", "jpg"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let journal = fs::read_to_string(out.join("annotations.jsonl")).unwrap();
    assert_eq!(journal.lines().count(), 5);
    let mut want: BTreeSet<String> = (0..5).map(|i| format!("synth_{i:06}.jpg")).collect();
    want.insert("my_photo.png".into());
    assert_eq!(names(&out.join("images")), want, "old images survived --overwrite (or another file was removed)");
    let truth = corridor_schema::truth::read_truth(&out.join("truth.csv")).unwrap();
    assert_eq!(truth.len(), 5);
    assert_eq!(corridor_schema::truth::read_synth_manifest(&out.join("synth.json")).unwrap().count, 5);
    assert_eq!(names(dir.path()), BTreeSet::from(["s".to_string()]), "staging left behind");

    // A folder with a journal but no synth.json (a human's work) is never overwritten.
    let human = dir.path().join("human");
    fs::create_dir_all(human.join("images")).unwrap();
    fs::write(human.join("annotations.jsonl"), b"{\"mine\":1}\n").unwrap();
    fs::write(human.join("images").join("synth_000000.png"), b"a photo with an unlucky name").unwrap();
    let o = synth(&human, "2", "1", &["--overwrite"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not a corridor synth output"), "{}", stderr(&o));
    assert_eq!(fs::read(human.join("annotations.jsonl")).unwrap(), b"{\"mine\":1}\n");
    assert_eq!(fs::read(human.join("images").join("synth_000000.png")).unwrap(), b"a photo with an unlucky name");
}

fn deep_feature(args: &[&str]) -> f64 {
    let mut all = vec!["deep-feature"];
    all.extend(args);
    let o = corridor(&all);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).trim().to_string();
    text.parse().unwrap_or_else(|_| panic!("{args:?}: `{text}` is not a number"))
}

#[test]
fn deep_feature_is_finite_and_precise_at_every_scale() {
    // Huge ω: the law ω = λ(x + x³) tends to x = (ω/λ)^(1/3); 10 significant digits printed.
    let x = deep_feature(&["--omega", "1e157"]);
    assert!((x / 1e155f64.cbrt() - 1.0).abs() < 1e-9, "{x}");
    // (4.641588833612779e51 from a 60-digit decimal Newton iteration.)
    assert!((x / 4.641588833612779e51 - 1.0).abs() < 1e-9, "{x}");
    let x = deep_feature(&["--omega", "1", "--lambda", "1e-300"]);
    assert!((x / 1e100 - 1.0).abs() < 1e-9, "{x}");
    // ω/λ itself overflows f64 here; x = 1e200 does not.
    let x = deep_feature(&["--omega", "1e300", "--lambda", "1e-300"]);
    assert!((x / 1e200 - 1.0).abs() < 1e-9, "{x}");
    // Tiny ω: x ≈ ω/λ, no longer printed as 0.000000000.
    let x = deep_feature(&["--omega", "1e-8"]);
    assert!((x / 1e-10 - 1.0).abs() < 1e-9, "{x}");
    let x = deep_feature(&["--omega", "-3e-200", "--lambda", "3"]);
    assert!((x / -1e-200 - 1.0).abs() < 1e-9, "{x}");
    // Ordinary values: the printed x satisfies the law to the printed precision.
    for (w, lambda) in [(-0.74, 100.0), (5.0, 1.0), (250.0, 2.2)] {
        let x = deep_feature(&["--omega", &w.to_string(), "--lambda", &lambda.to_string()]);
        let back = lambda * (x + x * x * x);
        assert!((back - w).abs() < 1e-8 * w.abs(), "ω={w} λ={lambda}: x={x} gives {back}");
    }
}

/// A tiny synth source, its dataset and a 1-epoch run of the small CNN at 32 px.
fn tiny_run(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    let (src, ds, run) = (dir.join("src"), dir.join("ds"), dir.join("run"));
    let o = corridor(&["synth", "--out", p(&src), "--count", "30", "--seed", "3", "--size", "48x36"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = corridor(&["build", p(&src), "--out", p(&ds), "--seed", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = corridor(&["train", p(&ds), "--out", p(&run), "--model", "small", "--input-size", "32", "--epochs", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    (src, ds, run)
}

#[test]
fn eval_names_every_bad_annotations_line_and_refuses_a_file_without_a_vp() {
    let dir = tempfile::tempdir().unwrap();
    let (src, ds, run) = tiny_run(dir.path());
    let journal = fs::read_to_string(src.join("annotations.jsonl")).unwrap();
    let eval = |notes: &Path, out: &str| {
        corridor(&[
            "eval",
            p(&run),
            p(&ds),
            "--annotations",
            p(notes),
            "--out",
            p(&dir.path().join(out)),
            "--resamples",
            "20",
            "--quiet",
        ])
    };
    let lines: Vec<&str> = journal.lines().collect();
    let one_corrupt = format!("{}\n{{\"schema_version\":1,\"image\n{}\n", lines[0], lines[1..].join("\n"));
    let unreliable_only: String =
        lines.iter().filter(|l| l.contains("\"unreliable\"")).map(|l| format!("{l}\n")).collect();
    // A hand edit mid-file (a record that lost its fields) is no crash fragment: refused by line.
    let hand_edit = format!("{}\n{{\"schema_version\":1,\"image\":\"x.png\"}}\n{}\n", lines[0], lines[1..].join("\n"));
    for (name, text, want) in [
        ("not_json.jsonl", "not json\n".to_string(), "not_json.jsonl:1: malformed JSON"),
        ("hand_edit.jsonl", hand_edit, "hand_edit.jsonl:2: bad record: missing field"),
        ("empty.jsonl", String::new(), "no annotated record"),
        ("truncated.jsonl", lines[0][..40].to_string(), "no annotated record"),
        ("unreliable.jsonl", unreliable_only, "no annotated record"),
    ] {
        let notes = dir.path().join(name);
        fs::write(&notes, text).unwrap();
        let out = format!("ev_{name}");
        let o = eval(&notes, &out);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{name}: {}", stderr(&o));
        assert!(!dir.path().join(out).exists(), "{name}: a refused eval wrote a report");
    }

    // A torn last line (a crash while appending) and a sealed fragment mid-file (what the
    // annotator leaves after reopening a crashed journal) are each named and skipped; the
    // annotated VPs of the other lines are the ground truth.
    for (name, text, line) in
        [("torn.jsonl", format!("{journal}{}", &lines[0][..30]), lines.len() + 1), ("corrupt.jsonl", one_corrupt, 2)]
    {
        let notes = dir.path().join(name);
        fs::write(&notes, text).unwrap();
        let out = format!("ev_{name}");
        let o = eval(&notes, &out);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("warning: --annotations: {}:{line}: record cut short", p(&notes))),
            "{}",
            stderr(&o)
        );
        let m = corridor_schema::metrics::read_metrics(&dir.path().join(out).join("metrics.json")).unwrap();
        assert_eq!(m.test_sets[0].x_v.ground_truth, "labels");
    }
}

/// `eval` says when the run was trained on another dataset (here: the same source split with
/// another seed, so its test images were partly trained on), and not when it is its own.
#[test]
fn eval_writes_outside_its_inputs_and_notes_a_run_trained_on_another_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let (src, ds, run) = tiny_run(dir.path());
    let other = dir.path().join("ds_seed2");
    let o = corridor(&["build", p(&src), "--out", p(&other), "--seed", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let eval = |data: &Path, out: &str| {
        corridor(&["eval", p(&run), p(data), "--out", p(&dir.path().join(out)), "--resamples", "20", "--quiet"])
    };
    for inside in [ds.clone(), ds.join("report"), run.clone()] {
        let o = corridor(&["eval", p(&run), p(&ds), "--out", p(&inside), "--resamples", "20", "--quiet"]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("or lies inside it"), "{}", stderr(&o));
    }
    assert!(corridor(&["check", p(&ds)]).status.success(), "a refused eval changed the dataset");
    let o = eval(&ds, "own");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("trained on another dataset"), "{}", stderr(&o));
    let o = eval(&other, "other");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("was trained on another dataset"), "{}", stderr(&o));
}

/// An augment killed between its two renames leaves the previous output as `OUT.old-PID`
/// and no OUT: the next run puts it back first (as a build does with a dataset), then replaces
/// it with `--force`, leaving nothing beside OUT.
#[test]
fn an_augment_killed_while_replacing_its_output_is_recovered() {
    let dir = tempfile::tempdir().unwrap();
    let (src, labels) = (dir.path().join("src"), dir.path().join("labels.csv"));
    source(&src, "6", &labels);
    let out = dir.path().join("n");
    assert!(augment(&src.join("images"), &labels, &out, &[]).status.success());
    // A pid no process has (pid_max is at most 2^22).
    let aside = dir.path().join("n.old-4194999");
    fs::rename(&out, &aside).unwrap();
    let o = augment(&src.join("images"), &labels, &out, &["--force", "--seed", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("restored"), "{}", stderr(&o));
    assert!(out.join("augment.csv").is_file());
    let left: Vec<String> =
        names(dir.path()).into_iter().filter(|n| n.contains(".old-") || n.contains(".tmp-")).collect();
    assert!(left.is_empty(), "{left:?}");
}
