//! End-to-end: the paper's split beside ours (`build --split paper`, `check`), K-fold
//! cross-validation (`corridor cv`: folds partition the sources, resumable, cv.json), and
//! `predictions.csv` recomputed with pandas + scikit-learn — through the real binary, on a tiny
//! drawn source (48×36 corridors, 1 epoch of the small CNN at 32 px) so it stays fast for CI.

use corridor_schema::dataset::{read_manifest, read_metadata};
use corridor_schema::{MetadataRow, Noise, Split};
use image::{Rgb, RgbImage};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

mod common;
use common::{corridor, p, text};

/// A corridor-like image: bright wall band above a horizon, a darker floor between two edges
/// that meet at the VP.
fn corridor_image(w: u32, h: u32, vp_u: f64) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let (xf, yf) = (f64::from(x), f64::from(y));
        let horizon = f64::from(h) * 0.45;
        if yf < horizon {
            return Rgb([200, 200, 210]);
        }
        let t = (yf - horizon) / (f64::from(h) - horizon);
        let left = vp_u * (1.0 - t);
        let right = vp_u + (f64::from(w) - vp_u) * t;
        if xf >= left && xf <= right { Rgb([90, 70, 50]) } else { Rgb([150, 150, 160]) }
    })
}

/// `n` annotated images (VP sweeping left → right) and 2 unreliable ones.
fn make_source(dir: &Path, n: u32) {
    let (w, h) = (48u32, 36u32);
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let mut journal = String::new();
    for i in 0..n + 2 {
        let unreliable = i >= n;
        let vp_u = if unreliable { -30.0 } else { 6.0 + 36.0 * f64::from(i) / f64::from(n - 1) };
        let name = format!("images/img_{i:02}.png");
        corridor_image(w, h, vp_u).save(dir.join(&name)).unwrap();
        let sha = corridor_schema::image_io::sha256_file(&dir.join(&name)).unwrap();
        let (status, marks) = if unreliable {
            ("unreliable", String::new())
        } else {
            ("annotated", format!(",\"vp\":[{vp_u},{}],\"median\":[{vp_u},{h}]", f64::from(h) * 0.45))
        };
        journal.push_str(&format!(
            "{{\"schema_version\":1,\"image\":\"{name}\",\"sha256\":\"{sha}\",\"width\":{w},\"height\":{h},\
\"annotator\":\"t\",\"time\":\"2026-01-01T00:00:00Z\",\"status\":\"{status}\"{marks}}}\n"
        ));
    }
    std::fs::write(dir.join("annotations.jsonl"), journal).unwrap();
}

/// source id → the set of splits its images are in.
fn splits_by_source(rows: &[MetadataRow]) -> BTreeMap<String, BTreeSet<Split>> {
    let mut m: BTreeMap<String, BTreeSet<Split>> = BTreeMap::new();
    for r in rows {
        m.entry(r.source_id.clone()).or_default().insert(r.split);
    }
    m
}

#[test]
fn paper_split_puts_noisy_twins_of_test_sources_in_train_and_grouped_never_does() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source, 60);

    // Grouped (the default): every source in exactly one split, check passes with no note.
    let grouped = tmp.path().join("grouped");
    let o = corridor(&["build", p(&source), "--out", p(&grouped), "--seed", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = read_metadata(&grouped.join("metadata.csv")).unwrap();
    assert!(splits_by_source(&rows).values().all(|s| s.len() == 1));
    assert_eq!(read_manifest(&grouped.join("dataset.json")).unwrap().split_protocol.as_str(), "grouped");
    let o = corridor(&["check", p(&grouped)]);
    assert!(o.status.success() && !text(&o).contains("split protocol"), "{}", text(&o));

    // Paper: each of the 120 pool images (clean + its one seeded noise) drawn on its own.
    let paper = tmp.path().join("paper");
    let o = corridor(&["build", p(&source), "--out", p(&paper), "--seed", "3", "--split", "paper"]);
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("leaks by design"), "{log}");
    let json = std::fs::read_to_string(paper.join("dataset.json")).unwrap();
    assert!(json.contains("\"split_protocol\": \"paper\""), "{json}");
    let rows = read_metadata(&paper.join("metadata.csv")).unwrap();
    let by_source = splits_by_source(&rows);
    // Pool = the clean image and the one seeded noise of each source (what a train image gets);
    // the other noises exist only for sources whose clean image drew test. 120 pool images:
    // 12 test, round(108 × 0.1) = 11 val, 97 train.
    let clean_split: BTreeMap<&str, Split> = rows
        .iter()
        .filter(|r| r.noise == Noise::Clean && r.omega.is_some())
        .map(|r| (r.source_id.as_str(), r.split))
        .collect();
    assert_eq!(clean_split.len(), 60);
    let pool: Vec<&MetadataRow> = rows
        .iter()
        .filter(|r| r.omega.is_some())
        .filter(|r| r.noise == Noise::Clean || corridor_augment::seed::choose_noise(3, &r.source_id) == r.noise)
        .collect();
    assert_eq!(pool.len(), 120);
    let count = |s: Split| pool.iter().filter(|r| r.split == s).count();
    assert_eq!((count(Split::Test), count(Split::Val), count(Split::Train)), (12, 11, 97));
    // The leak: test sources with an image in train. Expected ≈ 12 × 0.9; at least a few.
    let leaky: Vec<&String> = by_source
        .iter()
        .filter(|(_, s)| s.contains(&Split::Test) && s.contains(&Split::Train))
        .map(|(k, _)| k)
        .collect();
    assert!(leaky.len() >= 5, "{leaky:?}");
    // Every clean test image still has all four noises (the other three in test).
    for (id, s) in &clean_split {
        if *s == Split::Test {
            let noises: BTreeSet<Noise> = rows.iter().filter(|r| r.source_id == *id).map(|r| r.noise).collect();
            assert_eq!(noises.len(), 5, "{id}");
        }
    }
    let o = corridor(&["check", p(&paper)]);
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("split protocol `paper`") && log.contains("expected"), "{log}");
    assert!(log.contains(&format!("{} sources span two splits", by_source.values().filter(|s| s.len() > 1).count())));

    // The same leaky dataset with a manifest that says nothing of the protocol (an old one,
    // read as grouped) fails, naming the leak.
    let stripped = json.replace("  \"split_protocol\": \"paper\",\n", "");
    assert_ne!(stripped, json);
    std::fs::write(paper.join("dataset.json"), stripped).unwrap();
    let o = corridor(&["check", p(&paper)]);
    let log = text(&o);
    assert_eq!(o.status.code(), Some(1), "{log}");
    assert!(log.contains("(a leak; dataset.json says split_protocol grouped)"), "{log}");
    assert!(log.contains(&format!("source `{}` is in split", leaky[0])), "{log}");
}

/// Run predictions_check.py on a report folder, or say why it is skipped.
fn pandas_check(report: &Path) {
    let has = Command::new("python3").args(["-c", "import pandas, sklearn"]).output().is_ok_and(|o| o.status.success());
    if !has {
        eprintln!(
            "SKIP pandas check: python3 with pandas and scikit-learn not available (pip install pandas scikit-learn)"
        );
        return;
    }
    let script = common::checkout().join("tests/interop/predictions_check.py");
    let o = Command::new("python3").arg(&script).arg(report).output().unwrap();
    assert!(o.status.success(), "pandas check failed on {}:\n{}", report.display(), text(&o));
    eprintln!("pandas check: {}", String::from_utf8_lossy(&o.stdout).trim());
}

fn cv_args<'a>(source: &'a Path, out: &'a Path, split: &'a str, epochs: &'a str) -> Vec<&'a str> {
    vec![
        "cv",
        p(source),
        "--out",
        p(out),
        "--folds",
        "3",
        "--split",
        split,
        "--model",
        "small",
        "--epochs",
        epochs,
        "--input-size",
        "32",
        "--resamples",
        "50",
        "--seed",
        "2",
        "--quiet",
    ]
}

fn held_out(cv: &Path, k: u32) -> Vec<MetadataRow> {
    read_metadata(&cv.join(format!("folds/fold-{k}/dataset/metadata.csv"))).unwrap()
}

#[test]
fn cv_folds_partition_the_sources_resume_and_reproduce_with_pandas() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source, 24);
    let out = tmp.path().join("cv");
    let o = corridor(&cv_args(&source, &out, "grouped", "1"));
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("3 trained now, 0 already complete"), "{log}");
    let cv = corridor_schema::cv::read_cv(&out.join("cv.json")).unwrap();
    assert_eq!((cv.folds, cv.per_fold.len()), (3, 3));
    assert!(out.join("report.html").is_file() && out.join("cv_r2.png").is_file());

    // The folds partition the 24 reliable sources: each held out once, never trained on then.
    let mut seen: BTreeMap<String, u32> = BTreeMap::new();
    for k in 0..3 {
        let rows = held_out(&out, k);
        let test: BTreeSet<&str> =
            rows.iter().filter(|r| r.split == Split::Test).map(|r| r.source_id.as_str()).collect();
        assert!(rows.iter().filter(|r| r.split != Split::Test).all(|r| !test.contains(r.source_id.as_str())));
        // Held out with all five images each; trained on with clean + one noise.
        assert_eq!(rows.iter().filter(|r| r.split == Split::Test).count(), test.len() * 5);
        assert_eq!(rows.iter().filter(|r| r.split != Split::Test).count(), (24 - test.len()) * 2);
        for s in test {
            *seen.entry(s.to_string()).or_default() += 1;
        }
        // The fold's n in cv.json is its held-out clean images.
        let clean = cv.per_fold[k as usize].test_sets.iter().find(|t| t.noise == Noise::Clean).unwrap();
        assert_eq!(clean.n, rows.iter().filter(|r| r.split == Split::Test && r.noise == Noise::Clean).count());
        let o = corridor(&["check", p(&out.join(format!("folds/fold-{k}/dataset")))]);
        assert!(o.status.success(), "fold {k} view: {}", text(&o));
    }
    assert_eq!(seen.len(), 24);
    assert!(seen.values().all(|&n| n == 1));

    // Mean and sample sd of the per-fold clean R², worked out here from the per-fold values.
    let r2: Vec<f64> =
        cv.per_fold.iter().map(|f| f.test_sets.iter().find(|t| t.noise == Noise::Clean).unwrap().r2.unwrap()).collect();
    let m = r2.iter().sum::<f64>() / 3.0;
    let sd = (r2.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 2.0).sqrt();
    let s = &cv.summary[0];
    assert_eq!((s.noise, s.r2.n_folds), (Noise::Clean, 3));
    assert!((s.r2.mean.unwrap() - m).abs() < 1e-12 && (s.r2.std.unwrap() - sd).abs() < 1e-12);
    assert_eq!(s.pooled_n, 24);
    assert_eq!(cv.summary.len(), 5, "clean + four noises");

    // Every fold's predictions.csv reproduces its metrics.json with pandas + sklearn; so does
    // `corridor eval` run by hand on fold 0, whose per-image rows are the fold's exactly.
    for k in 0..3 {
        pandas_check(&out.join(format!("folds/fold-{k}/report")));
    }
    let again = tmp.path().join("eval0");
    let fold0 = out.join("folds/fold-0");
    let o = corridor(&[
        "eval",
        p(&fold0.join("run")),
        p(&fold0.join("dataset")),
        "--out",
        p(&again),
        "--annotations",
        p(&source.join("annotations.jsonl")),
        "--resamples",
        "20",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let a = std::fs::read(again.join("predictions.csv")).unwrap();
    assert!(a == std::fs::read(fold0.join("report/predictions.csv")).unwrap());
    pandas_check(&again);

    // Interrupted: fold 2 lost its result and report (as if killed while scoring). A rerun
    // continues it alone and ends with the same cv.json.
    let before = std::fs::read(out.join("cv.json")).unwrap();
    std::fs::remove_file(out.join("folds/fold-2/fold.json")).unwrap();
    std::fs::remove_dir_all(out.join("folds/fold-2/report")).unwrap();
    // On one worker this time (the first run had one per core): the same bytes, fold 2's training
    // included.
    let mut args = cv_args(&source, &out, "grouped", "1");
    args.extend(["--threads", "1"]);
    let o = corridor(&args);
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("1 trained now, 2 already complete"), "{log}");
    assert!(log.contains("[fold 3/3] continue"), "{log}");
    assert!(std::fs::read(out.join("cv.json")).unwrap() == before, "cv.json changed after resuming on one thread");

    // Other settings in the same folder: refused, naming what differs.
    let o = corridor(&cv_args(&source, &out, "grouped", "2"));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("other settings") && text(&o).contains("--force"), "{}", text(&o));

    // The same source spelled another way is the same cv; an edited journal is not (its dataset
    // would be reused with the old labels).
    let dotted = tmp.path().join(".").join("source");
    assert!(corridor(&cv_args(&dotted, &out, "grouped", "1")).status.success());
    let journal = source.join("annotations.jsonl");
    let text_before = std::fs::read_to_string(&journal).unwrap();
    std::fs::write(&journal, text_before.replacen("\n", "\n\n", 1)).unwrap();
    let o = corridor(&cv_args(&source, &out, "grouped", "1"));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("inputs_sha256"), "{}", text(&o));
    std::fs::write(&journal, text_before).unwrap();

    // A refused cv leaves no settings behind to block the corrected command.
    let fresh = tmp.path().join("cv_refused");
    let mut args = cv_args(&source, &fresh, "grouped", "1");
    args[5] = "300";
    let o = corridor(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(!fresh.join("cv-settings.json").exists());
    let mut args = cv_args(&source, &fresh, "grouped", "1");
    args.extend(["--lr", "nan"]);
    let o = corridor(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(!fresh.join("dataset").exists(), "built before checking --lr");
}

#[test]
fn paper_cv_deals_images_so_held_out_images_have_twins_in_training() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source, 24);
    let out = tmp.path().join("cv");
    let o = corridor(&cv_args(&source, &out, "paper", "1"));
    assert!(o.status.success(), "{}", text(&o));
    let cv = corridor_schema::cv::read_cv(&out.join("cv.json")).unwrap();
    assert_eq!((cv.split_protocol.as_str(), cv.per_fold.len()), ("paper", 3));
    // Every pool image (clean + seeded noise: 48) is held out exactly once.
    let mut held: BTreeMap<String, u32> = BTreeMap::new();
    let mut twins = 0;
    for k in 0..3 {
        let rows = held_out(&out, k);
        let train: BTreeSet<&str> =
            rows.iter().filter(|r| r.split != Split::Test).map(|r| r.source_id.as_str()).collect();
        for r in rows.iter().filter(|r| r.split == Split::Test) {
            if r.noise == Noise::Clean || corridor_augment::seed::choose_noise(2, &r.source_id) == r.noise {
                *held.entry(r.file_name.clone()).or_default() += 1;
                twins += usize::from(train.contains(r.source_id.as_str()));
            }
        }
    }
    assert_eq!(held.len(), 48);
    assert!(held.values().all(|&n| n == 1));
    // Folds dealt independently: about 2/3 of the held-out pool images have a twin in training.
    assert!(twins >= 20, "{twins} of 48");
}

/// TVS's partial answers and the bundled model's attention in predictions.csv: sample_data's
/// test split (built as the pipeline builds it), scored with models/synth — no training. Its
/// clean set holds partial answers (the README's pipeline summary: "2 of them partial"); each has
/// its ω and VP in the `_partial` columns and blanks in the main ones. Every row has the heat's
/// centroid and spread, the centroid inside the image. pandas and scikit-learn recompute every
/// `*_with_partial` figure, the attention's x_v errors, the spread's ROC AUC and its
/// risk–coverage table of metrics.json from them.
#[test]
fn predictions_csv_carries_the_partial_answers_and_attention_that_metrics_json_scores() {
    let root = &common::checkout();
    let tmp = tempfile::tempdir().unwrap();
    let dataset = tmp.path().join("dataset");
    let o = corridor(&["build", p(&root.join("sample_data")), "--out", p(&dataset), "--seed", "0"]);
    assert!(o.status.success(), "{}", text(&o));
    let report = tmp.path().join("report");
    let o = corridor(&[
        "eval",
        p(&root.join("models/synth")),
        p(&dataset),
        "--out",
        p(&report),
        "--resamples",
        "20",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = corridor_schema::predictions::read_predictions(&report.join("predictions.csv")).unwrap();
    let partial: Vec<_> = rows.iter().filter(|r| r.tvs_status == "partial").collect();
    assert!(!partial.is_empty(), "sample_data's test split has partial answers");
    for r in &partial {
        assert!(r.omega_tvs.is_none() && r.x_v_tvs_px.is_none(), "{r:?}");
        assert!(r.omega_tvs_partial.is_some() && r.x_v_tvs_partial_px.is_some(), "{r:?}");
    }
    assert!(rows.iter().filter(|r| r.tvs_status != "partial").all(|r| r.omega_tvs_partial.is_none()));
    let m = corridor_schema::metrics::read_metrics(&report.join("metrics.json")).unwrap();
    let n_partial: usize = m.test_sets.iter().map(|t| t.tvs.n_partial).sum();
    let test_partial = partial.iter().filter(|r| r.split == Split::Test).count();
    assert_eq!(test_partial, n_partial);
    // sample_data is 320×240.
    for r in &rows {
        let (u, v) = (r.attention_u_px.unwrap(), r.attention_v_px.unwrap());
        assert!((0.0..320.0).contains(&u) && (0.0..240.0).contains(&v), "{r:?}");
    }
    // The heat spreads on the frames whose VP is out of view (measured AUC 1.0 here, 0.86 on
    // 800 held-out renders: models/synth/README.md); its centroid lies near the x_v behind each
    // label (measured median 24 px of 320).
    let a = m.attention.expect("a heatmap run's metrics carry its attention");
    assert_eq!((a.n_reliable, a.n_unreliable), (m.test_sets[0].n_images, m.unreliable.map_or(0, |u| u.n_images)));
    assert!(a.spread_auc.unwrap() > 0.9, "{a:?}");
    assert!(a.spread_median_unreliable.unwrap() > a.spread_median_reliable.unwrap() + 0.15, "{a:?}");
    // Risk against coverage: ⌈1, 0.9, 0.75, 0.5 × 22⌉ clean test images, the threshold falling.
    let n = m.test_sets[0].n_images;
    let kept: Vec<usize> = a.coverage.iter().map(|c| c.n).collect();
    assert_eq!((n, kept), (22, vec![22, 20, 17, 11]));
    assert!(a.coverage.windows(2).all(|w| w[1].max_spread <= w[0].max_spread), "{:?}", a.coverage);
    assert!(m.test_sets[0].x_v.attention_median_px.unwrap() < 0.15 * 320.0, "{:?}", m.test_sets[0].x_v);
    pandas_check(&report);
}
