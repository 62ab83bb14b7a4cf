//! End-to-end: `corridor pipeline` (build → train → eval) and `corridor eval` through the real
//! binary, on a tiny hand-made source (20 small images, 1 epoch of the small CNN) so it stays
//! fast enough for CI.

use image::{Rgb, RgbImage};
use std::path::Path;

mod common;
use common::{corridor, text};

/// A corridor-like image: floor darker below a horizon, two floor–wall edges meeting at the VP.
fn corridor_image(w: u32, h: u32, vp_u: f64) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let (xf, yf) = (f64::from(x), f64::from(y));
        let horizon = f64::from(h) * 0.45;
        if yf < horizon {
            return Rgb([200, 200, 210]);
        }
        // Floor between the two edges from the VP to the bottom corners.
        let t = (yf - horizon) / (f64::from(h) - horizon);
        let left = vp_u + (0.0 - vp_u) * t;
        let right = vp_u + (f64::from(w) - vp_u) * t;
        if xf >= left && xf <= right { Rgb([90, 70, 50]) } else { Rgb([150, 150, 160]) }
    })
}

/// images/, annotations.jsonl (16 annotated + 4 unreliable) and judgments.csv of two judges.
fn make_source(dir: &Path) {
    let (w, h) = (48u32, 36u32);
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let mut journal = String::new();
    let mut judgments = String::from("image,annotator,pass,choice,reaction_ms,block_seed,time\n");
    for i in 0..20u32 {
        let unreliable = i >= 16;
        let vp_u = if unreliable { if i % 2 == 0 { -30.0 } else { 80.0 } } else { 8.0 + f64::from(i) * 2.0 };
        let name = format!("images/img_{i:02}.png");
        let path = dir.join(&name);
        corridor_image(w, h, vp_u).save(&path).unwrap();
        let sha = corridor_schema::image_io::sha256_file(&path).unwrap();
        let status = if unreliable { "unreliable" } else { "annotated" };
        let marks = if unreliable {
            String::new()
        } else {
            format!(",\"vp\":[{vp_u},{}],\"median\":[{vp_u},{h}]", f64::from(h) * 0.45)
        };
        journal.push_str(&format!(
            "{{\"schema_version\":1,\"image\":\"{name}\",\"sha256\":\"{sha}\",\"width\":{w},\"height\":{h},\
\"annotator\":\"t\",\"time\":\"2026-01-01T00:00:00Z\",\"status\":\"{status}\"{marks}}}\n"
        ));
        if unreliable {
            let choice = if vp_u < 0.0 { "left" } else { "right" };
            for (who, pass) in [("ann", 1), ("ann", 2), ("bob", 1)] {
                judgments.push_str(&format!("{name},{who},{pass},{choice},700,1,2026-01-01T00:00:00Z\n"));
            }
        }
    }
    std::fs::write(dir.join("annotations.jsonl"), journal).unwrap();
    std::fs::write(dir.join("judgments.csv"), judgments).unwrap();
}

#[test]
fn pipeline_then_eval_write_a_complete_report() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source);
    let out = tmp.path().join("out");
    let o = corridor(&[
        "pipeline",
        source.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--epochs",
        "1",
        "--input-size",
        "32",
        "--threads",
        "2",
    ]);
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    let report = out.join("report");
    assert!(log.contains(&format!("report: {}", report.join("report.html").display())), "{log}");
    assert!(log.contains("clean test set") && log.contains("unreliable images (n = 4)"), "{log}");
    let m = corridor_schema::metrics::read_metrics(&report.join("metrics.json")).unwrap();
    assert_eq!(m.test_sets[0].noise, corridor_schema::Noise::Clean);
    // The build puts every noise of each clean test image into the test split: five test sets.
    assert_eq!(m.test_sets.len(), 5, "{:?}", m.test_sets.iter().map(|t| t.noise).collect::<Vec<_>>());
    let n = m.test_sets[0].n_images;
    assert!(m.test_sets.iter().all(|t| t.n_images == n && t.cnn.n == n));
    // The pipeline hands the source journal to eval: x_v is compared with the annotated VP.
    assert_eq!(m.test_sets[0].x_v.ground_truth, "labels");
    let u = m.unreliable.as_ref().expect("unreliable images were judged");
    assert_eq!((u.n_images, u.n_judgments, u.n_unmatched), (4, 12, 0));
    assert_eq!(u.per_pass.len(), 3);
    // Every judge said the same thing in every pass.
    assert_eq!(u.consistency_mean, Some(1.0));
    assert_eq!(u.fleiss_kappa, Some(1.0));
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,") && !html.contains("src=\"http"));
    for f in ["r2_by_test_set.png", "scatter_clean.png", "residuals_clean.png", "unreliable.png", "arrows.png"] {
        assert!(report.join(f).is_file(), "{f} missing");
    }

    // `corridor eval` on the same run and dataset, judgments given explicitly, fewer resamples.
    let eval_into = |dir: &Path, threads: &str| {
        corridor(&[
            "eval",
            out.join("run").to_str().unwrap(),
            out.join("dataset").to_str().unwrap(),
            "--judgments",
            source.join("judgments.csv").to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--resamples",
            "100",
            "--quiet",
            "--threads",
            threads,
        ])
    };
    let again = tmp.path().join("again");
    let o = eval_into(&again, "0");
    assert!(o.status.success(), "{}", text(&o));
    let m2 = corridor_schema::metrics::read_metrics(&again.join("metrics.json")).unwrap();
    // Same model, same images: the same point estimates (only the intervals' resamples differ).
    assert_eq!(m2.test_sets[0].cnn.r2, m.test_sets[0].cnn.r2);
    assert_eq!(m2.unreliable.as_ref().unwrap().accuracy_mean, u.accuracy_mean);
    // Without --annotations, x_v is measured against the deep feature of the label.
    assert_eq!(m2.test_sets[0].x_v.ground_truth, "deep_feature");

    // Same inputs, one thread instead of one per core: byte-identical metrics.json and report.html.
    let single = tmp.path().join("single");
    let o = eval_into(&single, "1");
    assert!(o.status.success(), "{}", text(&o));
    for f in ["metrics.json", "report.html"] {
        assert!(std::fs::read(again.join(f)).unwrap() == std::fs::read(single.join(f)).unwrap(), "{f} differs");
    }

    // Bad input: exit code 1 and a message naming the missing file.
    let o = corridor(&[
        "eval",
        tmp.path().join("nope").to_str().unwrap(),
        out.join("dataset").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("error:") && text(&o).contains("nope"), "{}", text(&o));
}
