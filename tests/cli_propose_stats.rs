//! `corridor propose` and `corridor stats` through the real binary: proposals are TVS's answers
//! in the journal's format (checked against `corridor tvs --json`, the other way to the same
//! answers), the same whatever --threads, never read by label or build; stats on two annotators
//! with known marks give the figures worked out by hand from DESIGN §2's examples.

use corridor_schema::{AnnotationRecord, PROPOSALS_FILE, Status, read_journal};
use std::fs;
use std::path::Path;
use std::process::Output;

mod common;
use common::{corridor, p};

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout {}\nstderr {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn proposals(dir: &Path) -> Vec<AnnotationRecord> {
    let j = read_journal(&dir.join(PROPOSALS_FILE)).unwrap();
    assert!(j.errors.is_empty(), "{:?}", j.errors);
    j.records.into_iter().map(|(_, r)| r).collect()
}

#[test]
fn propose_writes_tvs_answers_as_journal_records_the_same_at_any_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    ok(&corridor(&[
        "synth",
        "--out",
        p(&src),
        "--count",
        "8",
        "--seed",
        "3",
        "--size",
        "320x240",
        "--unreliable-share",
        "0.25",
    ]));
    ok(&corridor(&["propose", p(&src), "--threads", "1"]));
    let one = proposals(&src);
    ok(&corridor(&["propose", p(&src), "--threads", "2"]));
    let two = proposals(&src);
    let strip = |r: &AnnotationRecord| AnnotationRecord { time: String::new(), ..r.clone() };
    assert_eq!(one.iter().map(strip).collect::<Vec<_>>(), two.iter().map(strip).collect::<Vec<_>>());
    // With intrinsics TVS runs its calibrated search, and every record carries them.
    ok(&corridor(&["propose", p(&src), "--intrinsics", "300,300,160,120"]));
    let cal = proposals(&src);
    assert!(cal.iter().all(|r| r.intrinsics.map(|k| (k.fx, k.cy)) == Some((300.0, 120.0))));

    // Each image as `corridor tvs --json` answers it (with the same intrinsics or none).
    let mut images: Vec<String> = fs::read_dir(src.join("images"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    images.sort();
    type Expected = (String, Status, Option<[f64; 2]>, Option<[f64; 2]>, Option<String>);
    let expected_with = |extra: &[&str]| -> Vec<Expected> {
        let mut expected = Vec::new();
        for name in &images {
            let path = src.join("images").join(name);
            let mut args = vec!["tvs", p(&path), "--json"];
            args.extend_from_slice(extra);
            let v: serde_json::Value = serde_json::from_str(ok(&corridor(&args)).trim()).unwrap();
            let rel = format!("images/{name}");
            let point = |k: &str| Some([v[k][0].as_f64().unwrap(), v[k][1].as_f64().unwrap()]);
            match (v["status"].as_str().unwrap(), v["reason"].as_str()) {
                ("ok", _) => expected.push((rel, Status::Annotated, point("vp"), point("median"), None)),
                ("partial", Some(why)) => {
                    expected.push((rel, Status::Annotated, point("vp"), point("median"), Some(why.to_string())))
                }
                ("nil", Some("vp_outside_frame")) => expected.push((rel, Status::Unreliable, None, None, None)),
                _ => {}
            }
        }
        expected
    };
    let got = |rs: &[AnnotationRecord]| -> Vec<Expected> {
        rs.iter().map(|r| (r.image.clone(), r.status, r.vp, r.median, r.partial.clone())).collect()
    };
    assert_eq!(got(&one), expected_with(&[]));
    assert_eq!(got(&cal), expected_with(&["--intrinsics", "300,300,160,120"]));
    for r in one.iter().chain(&cal).filter(|r| r.partial.is_some()) {
        let (vp, m) = (r.vp.unwrap(), r.median.unwrap());
        assert_eq!(vp[0], m[0], "a partial proposal's median point is straight below its VP: {r:?}");
    }
    assert!(one.iter().any(|r| r.status == Status::Annotated), "TVS answered some synthetic corridors");
    for r in &one {
        assert_eq!(r.annotator, "tvs");
        assert_eq!(r.sha256, corridor_schema::image_io::sha256_file(&src.join(&r.image)).unwrap());
        assert_eq!((r.width, r.height), (320, 240));
        assert_eq!((r.origin, r.elapsed_ms), (None, None));
        if r.status == Status::Annotated && r.partial.is_none() {
            let s = r.segments.as_ref().expect("the edges TVS used");
            assert!(!s.left.is_empty() || !s.right.is_empty());
        }
    }
}

#[test]
fn propose_names_an_unreadable_image_and_still_proposes_the_others() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    ok(&corridor(&["synth", "--out", p(&src), "--count", "3", "--seed", "5", "--size", "320x240"]));
    fs::write(src.join("images").join("zz_broken.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let o = corridor(&["propose", p(&src)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("zz_broken.png"), "{err}");
    assert!(proposals(&src).iter().all(|r| r.image != "images/zz_broken.png"));
    // An iPhone's HEIC photos beside the readable ones: proposed without them, and said.
    fs::write(src.join("images").join("IMG_0001.HEIC"), b"\0\0\0\x18ftypheic").unwrap();
    let o = corridor(&["propose", p(&src)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("1 photo left out (images/IMG_0001.HEIC): HEIC/HEIF"), "{err}");
    // A folder of nothing but HEIC photos is an error that says why, not "no images".
    let heic = tmp.path().join("iphone");
    fs::create_dir_all(&heic).unwrap();
    fs::write(heic.join("IMG_0002.heic"), b"\0\0\0\x18ftypheic").unwrap();
    let o = corridor(&["propose", p(&heic)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no images in this folder (read: jpg,") && err.contains("IMG_0002.heic): HEIC"), "{err}");
    let missing = corridor(&["propose", p(&tmp.path().join("nope"))]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope: not a folder"));
    assert!(corridor(&["propose", p(&src), "--intrinsics", "1,2,3"]).status.code() == Some(2));
    // Intrinsics that cannot be these 320×240 images' (a focal length in millimetres): exit 1,
    // an image named, and the proposals file left as it was.
    let before = std::fs::read(src.join("proposals.jsonl")).unwrap();
    let mm = corridor(&["propose", p(&src), "--intrinsics", "4.2,4.2,160,120"]);
    let err = String::from_utf8_lossy(&mm.stderr);
    assert_eq!(mm.status.code(), Some(1), "{err}");
    assert!(err.contains(".png") && err.contains("field of view") && err.contains("nothing written"), "{err}");
    assert_eq!(std::fs::read(src.join("proposals.jsonl")).unwrap(), before);
}

#[test]
fn label_and_build_ignore_proposals() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    ok(&corridor(&["synth", "--out", p(&src), "--count", "6", "--seed", "9", "--size", "160x120"]));
    let run = |tag: &str| {
        let labels = tmp.path().join(format!("labels-{tag}.csv"));
        ok(&corridor(&["label", p(&src.join("annotations.jsonl")), "--out", p(&labels)]));
        let ds = tmp.path().join(format!("ds-{tag}"));
        ok(&corridor(&["build", p(&src), "--out", p(&ds), "--seed", "1"]));
        (
            fs::read(labels).unwrap(),
            fs::read(ds.join("metadata.csv")).unwrap(),
            fs::read(ds.join("dataset.json")).unwrap(),
        )
    };
    let before = run("before");
    // Proposals that disagree with every annotation: none of it may reach a label.
    let mut text = String::new();
    for r in read_journal(&src.join("annotations.jsonl")).unwrap().records {
        let mut r = r.1;
        r.annotator = "tvs".into();
        r.status = Status::Annotated;
        r.vp = Some([1.0, 1.0]);
        r.median = Some([150.0, 119.0]);
        text.push_str(&serde_json::to_string(&r).unwrap());
        text.push('\n');
    }
    fs::write(src.join(PROPOSALS_FILE), text).unwrap();
    assert_eq!(run("after"), before);
}

/// A journal line with optional marks, origin and active time.
fn line(
    image: &str,
    who: &str,
    status: &str,
    marks: Option<([f64; 2], [f64; 2])>,
    origin: Option<&str>,
    ms: Option<u64>,
) -> String {
    let mut v = serde_json::json!({
        "schema_version": 1, "image": image, "sha256": "", "width": 224, "height": 224,
        "annotator": who, "time": "2026-01-01T00:00:00Z", "status": status,
    });
    if let Some((vp, median)) = marks {
        v["vp"] = serde_json::json!(vp);
        v["median"] = serde_json::json!(median);
    }
    if let Some(o) = origin {
        v["origin"] = serde_json::json!(o);
    }
    if let Some(ms) = ms {
        v["elapsed_ms"] = serde_json::json!(ms);
    }
    v.to_string() + "\n"
}

#[test]
fn stats_of_two_annotators_match_the_figures_worked_out_by_hand() {
    // DESIGN §2's worked examples (224×224, paper profile):
    //   E1 VP (150,100) median (60,224): θ 0.627837, ω  0.823595
    //   E2 VP (70,110)  median (70,224): θ 0,        ω −0.740048
    //   E3 VP (220,105) median (180,224): θ 0.324269, ω  2.084474
    let e1 = Some(([150.0, 100.0], [60.0, 224.0]));
    let e2 = Some(([70.0, 110.0], [70.0, 224.0]));
    let e3 = Some(([220.0, 105.0], [180.0, 224.0]));
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let journal = [
        // alice: a E1 accepted (after an earlier own mark: the last record wins), b E3 edited,
        // c unreliable accepted, d E2 own, e skipped.
        line("a.png", "alice", "annotated", Some(([10.0, 10.0], [10.0, 224.0])), None, Some(1000)),
        line("a.png", "bob", "annotated", e2, Some("human"), Some(8000)),
        line("a.png", "alice", "annotated", e1, Some("proposal"), Some(4000)),
        line("b.png", "alice", "annotated", e3, Some("proposal_edited"), Some(6000)),
        line("b.png", "bob", "annotated", e1, None, Some(2000)),
        line("c.png", "alice", "unreliable", None, Some("proposal"), Some(10000)),
        line("c.png", "bob", "unreliable", None, None, Some(3000)),
        line("d.png", "alice", "annotated", e2, None, Some(12000)),
        line("d.png", "bob", "unreliable", None, None, Some(5000)),
        line("e.png", "alice", "skipped", None, None, Some(2000)),
    ]
    .concat();
    fs::write(d.join("annotations.jsonl"), journal).unwrap();
    let props = [
        line("a.png", "tvs", "annotated", e1, None, None),
        line("b.png", "tvs", "annotated", e2, None, None),
        line("c.png", "tvs", "unreliable", None, None, None),
        line("f.png", "tvs", "annotated", e3, None, None),
    ]
    .concat();
    fs::write(d.join(PROPOSALS_FILE), props).unwrap();

    let v: serde_json::Value = serde_json::from_str(&ok(&corridor(&["stats", p(d), "--json"]))).unwrap();
    let close = |x: &serde_json::Value, want: f64, tol: f64| {
        let x = x.as_f64().unwrap_or_else(|| panic!("not a number: {x}"));
        assert!((x - want).abs() <= tol, "{x} vs {want}");
    };
    assert_eq!((v["images"].as_u64(), v["proposals"].as_u64()), (Some(5), Some(4)));
    let (alice, bob) = (&v["annotators"][0], &v["annotators"][1]);
    assert_eq!(alice["annotator"], "alice");
    for (a, done, ann, unr, skip) in [(alice, 4, 3, 1, 1), (bob, 4, 2, 2, 0)] {
        assert_eq!(
            [&a["done"], &a["annotated"], &a["unreliable"], &a["skipped"]].map(|x| x.as_u64().unwrap()),
            [done, ann, unr, skip]
        );
    }
    // alice: done images 4, 6, 10, 12 s → median 8 s; active 4+6+10+12+2 = 34 s → 4/(34/3600) per hour.
    close(&alice["median_active_s"], 8.0, 1e-12);
    close(&alice["images_per_hour"], 4.0 * 3600.0 / 34.0, 1e-9);
    // bob: 8, 2, 3, 5 s → median 4 s; 18 s → 800 per hour.
    close(&bob["median_active_s"], 4.0, 1e-12);
    close(&bob["images_per_hour"], 800.0, 1e-9);
    let uses = |a: &serde_json::Value| {
        let u = &a["proposals"];
        [&u["with_proposal"], &u["accepted"], &u["edited"], &u["replaced"]].map(|x| x.as_u64().unwrap())
    };
    assert_eq!(uses(alice), [3, 2, 1, 0]);
    assert_eq!(uses(bob), [3, 0, 0, 3]);

    // alice–bob: shared a b c d, same status a b c, both annotated a (E1 vs E2) and b (E3 vs E1).
    let ab = &v["pairs"][0];
    assert_eq!((ab["a"].as_str(), ab["b"].as_str()), (Some("alice"), Some("bob")));
    assert_eq!([&ab["shared"], &ab["same_status"], &ab["both_annotated"]].map(|x| x.as_u64().unwrap()), [4, 3, 2]);
    let (va, vb) = (80f64.hypot(10.0), 70f64.hypot(5.0));
    close(&ab["vp_px"]["mean"], (va + vb) / 2.0, 1e-9);
    close(&ab["vp_px"]["max"], va, 1e-9);
    close(&ab["d_theta_v"]["mean"], (0.627837 + (0.627837 - 0.324269)) / 2.0, 2e-6);
    close(&ab["d_omega"]["mean"], ((0.823595 + 0.740048) + (2.084474 - 0.823595)) / 2.0, 2e-6);
    close(&ab["d_omega"]["max"], 0.823595 + 0.740048, 2e-6);
    close(&ab["sign_agreement"], 0.5, 0.0);

    // With the proposals: alice a identical, b E3 vs E2; bob a E2 vs E1, b E1 vs E2.
    let (pa, pb) = (&v["vs_proposals"][0], &v["vs_proposals"][1]);
    assert_eq!(pa["b"], "proposals");
    assert_eq!([&pa["shared"], &pa["same_status"], &pa["both_annotated"]].map(|x| x.as_u64().unwrap()), [3, 3, 2]);
    close(&pa["vp_px"]["mean"], 150f64.hypot(5.0) / 2.0, 1e-9);
    close(&pa["vp_px"]["median"], 150f64.hypot(5.0) / 2.0, 1e-9);
    close(&pa["d_omega"]["max"], 2.084474 + 0.740048, 2e-6);
    close(&pa["sign_agreement"], 0.5, 0.0);
    close(&pb["vp_px"]["mean"], va, 1e-9);
    close(&pb["d_theta_v"]["mean"], 0.627837, 2e-6);
    close(&pb["sign_agreement"], 0.0, 0.0);

    // The tables say the same.
    let text = ok(&corridor(&["stats", p(d)]));
    assert!(text.contains("alice – bob") && text.contains("alice – proposals"), "{text}");
    // A bad line is named, and the rest still counts; exit 1.
    fs::write(d.join("annotations.jsonl"), fs::read_to_string(d.join("annotations.jsonl")).unwrap() + "{oops\n")
        .unwrap();
    let o = corridor(&["stats", p(d), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("annotations.jsonl:11: malformed JSON"));
    let v2: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v2["pairs"], v["pairs"]);
    // A record a crash cut short instead (sealed: the annotator went on) is a warning; exit 0.
    let journal =
        fs::read_to_string(d.join("annotations.jsonl")).unwrap().replace("{oops\n", "{\"schema_version\":1,\n");
    fs::write(d.join("annotations.jsonl"), journal).unwrap();
    let o = corridor(&["stats", p(d), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("warning: ")
            && String::from_utf8_lossy(&o.stderr).contains("annotations.jsonl:11: record cut short")
    );
    let v3: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v3["pairs"], v["pairs"]);
}
