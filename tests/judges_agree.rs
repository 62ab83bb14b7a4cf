//! The annotator's end screen and `corridor eval`'s report compute judge consistency and Fleiss'
//! κ with one implementation (corridor-core's `judges`): on a judgments.csv where a judge stopped
//! in the middle of pass 2 both show the same figures, and those figures are the hand-worked ones.

use corridor_schema::{MetadataRow, Noise, Split};

#[test]
fn end_screen_and_report_agree_when_a_judge_stopped_mid_pass() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("judgments.csv");
    // x: all three passes, a = L L L, b = R R L. y: pass 1 a L, b L; pass 2 only a L (stopped).
    let rows = [
        ("a", "x", 1, "left"),
        ("b", "x", 1, "right"),
        ("a", "x", 2, "left"),
        ("b", "x", 2, "right"),
        ("a", "x", 3, "left"),
        ("b", "x", 3, "left"),
        ("a", "y", 1, "left"),
        ("b", "y", 1, "left"),
        ("a", "y", 2, "left"),
    ];
    let mut text = String::from("image,annotator,pass,choice,reaction_ms,block_seed,time\n");
    for (img, who, pass, choice) in rows {
        text += &format!("images/{img}.png,{who},{pass},{choice},400,7,2026-12-16T00:00:00Z\n");
    }
    std::fs::write(&csv, text).unwrap();
    let rows = corridor_schema::judgment::read_judgments(&csv).unwrap();

    // The annotator's end screen.
    let images: Vec<String> = ["images/a.png", "images/b.png"].iter().map(|s| s.to_string()).collect();
    let screen = corridor_annotator::judge::summarize(&rows, &images);

    // The report: the same rows matched to a dataset's unreliable split.
    let meta: Vec<MetadataRow> = ["a", "b"]
        .iter()
        .map(|s| MetadataRow {
            file_name: format!("images/{s}.png"),
            omega: None,
            source_id: s.to_string(),
            noise: Noise::Clean,
            noise_params: "{}".into(),
            split: Split::Unreliable,
            fold: None,
        })
        .collect();
    let judged = corridor_eval::judgments::match_judgments(&rows, &meta).judged;
    let report = corridor_eval::unreliable::consistency(&judged);
    let report_kappa = corridor_core::judges::inter_judge_kappa(&judged).kappa;

    // By hand. x: both images repeated, a identical, b not → 1/2. y: only a repeated (L, L) → 1/1.
    // Majorities x: a L, b R; y: a L, b L (one pass: L). Items a [2,0,0], b [1,1,0]:
    // P_a = 1, P_b = 0, P̄ = 1/2; p = (3/4, 1/4, 0), P_e = 10/16; κ = (1/2 − 5/8)/(3/8) = −1/3.
    assert_eq!(screen.judges.len(), 2);
    assert_eq!(report.len(), 2);
    for (s, r) in screen.judges.iter().zip(&report) {
        assert_eq!((s.annotator.as_str(), s.n_images), (r.annotator.as_str(), r.n_images));
        assert_eq!(s.consistency(), r.consistency);
    }
    assert_eq!((report[0].n_images, report[0].consistency), (2, Some(0.5)));
    assert_eq!((report[1].n_images, report[1].consistency), (1, Some(1.0)));
    assert_eq!(screen.kappa, report_kappa);
    assert!((report_kappa.unwrap() + 1.0 / 3.0).abs() < 1e-12, "{report_kappa:?}");
    assert_eq!(screen.kappa_items, 2);
}
