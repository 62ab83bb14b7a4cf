//! End-to-end tests of `corridor tvs` through the real binary, on drawn corridors with known VPs.

use corridor_core::Pixel;
use corridor_tvs::scene::Scene;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

mod common;
use common::{corridor, stdout};

fn save(dir: &Path, name: &str, vp: Pixel, seed: u64) -> PathBuf {
    let s = Scene::random(320, 240, vp, 4, &mut ChaCha8Rng::seed_from_u64(seed));
    let p = dir.join(name);
    s.render().save(&p).unwrap();
    p
}

#[test]
fn json_reports_the_vp_of_a_corridor_and_nil_for_an_unreliable_image() {
    let dir = tempfile::tempdir().unwrap();
    let good = save(dir.path(), "good.png", Pixel::new(180.0, 115.0), 1);
    let out_of_frame = save(dir.path(), "unreliable.png", Pixel::new(-80.0, 120.0), 2);
    let overlays = dir.path().join("ov");
    let o = corridor(&[
        "tvs",
        good.to_str().unwrap(),
        out_of_frame.to_str().unwrap(),
        "--json",
        "--overlay",
        overlays.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);

    let g = &lines[0];
    assert_eq!(g["image"], good.to_str().unwrap());
    assert_eq!(g["status"], "ok");
    assert!(g["reason"].is_null());
    let (u, v) = (g["vp"][0].as_f64().unwrap(), g["vp"][1].as_f64().unwrap());
    assert!((u - 180.0).abs() < 2.0 && (v - 115.0).abs() < 2.0, "vp ({u}, {v})");
    // VP right of centre: the corridor heads right, ω > 0 (clockwise-positive), ≈ 100·x_v.
    let x_v = (u * 224.0 / 320.0 - 112.0) / 5675.0;
    let w = g["omega"].as_f64().unwrap();
    assert!(w > 0.0 && (w - 100.0 * x_v).abs() < 0.5, "ω {w}, 100·x_v {}", 100.0 * x_v);
    assert!(g["theta_v"].is_f64());
    assert!(!g["segments"]["left"].as_array().unwrap().is_empty());
    assert!(!g["segments"]["right"].as_array().unwrap().is_empty());
    assert_eq!(g["segments"]["left"][0].as_array().unwrap().len(), 4);

    let n = &lines[1];
    assert_eq!(n["status"], "nil");
    let reason = n["reason"].as_str().unwrap();
    assert!(["vp_outside_frame", "no_consistent_vp"].contains(&reason), "{reason}");
    assert!(n["omega"].is_null() && n["theta_v"].is_null());
    // A VP outside the frame is still reported (no ω: the image is unreliable), left of it here.
    if reason == "vp_outside_frame" {
        assert!(n["vp"][0].as_f64().unwrap() < 0.0, "{n}");
    } else {
        assert!(n["vp"].is_null());
    }

    for name in ["good.tvs.png", "unreliable.tvs.png"] {
        let img = image::open(overlays.join(name)).unwrap();
        assert_eq!((img.width(), img.height()), (320, 240));
    }
}

/// `--intrinsics` turns on the calibrated search (`vp_source`), malformed ones exit 1 naming the
/// option; a drawn corridor whose floor is painted like its walls (no floor–wall edge) is a
/// partial answer: the VP, θ_v = 0, ω from x_v; `--no-partial` makes it NIL again.
#[test]
fn intrinsics_partial_answers_and_their_json() {
    let dir = tempfile::tempdir().unwrap();
    let good = save(dir.path(), "good.png", Pixel::new(170.0, 110.0), 1);
    let o = corridor(&["tvs", good.to_str().unwrap(), "--json", "--intrinsics", "250,250,160,120"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let g: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(g["status"], "ok");
    assert!(["calibrated", "pixel"].contains(&g["vp_source"].as_str().unwrap()), "{g}");
    let (u, v) = (g["vp"][0].as_f64().unwrap(), g["vp"][1].as_f64().unwrap());
    assert!((u - 170.0).abs() < 2.0 && (v - 110.0).abs() < 2.0, "vp ({u}, {v})");
    for bad in ["250,250,160", "0,250,160,120", "a,b,c,d"] {
        let o = corridor(&["tvs", good.to_str().unwrap(), "--intrinsics", bad]);
        assert_eq!(o.status.code(), Some(1), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--intrinsics"), "{bad}");
    }
    // Well-formed but not this 320×240 image's: a focal length in millimetres (2·atan(160 / 4.2)
    // = 177.0°), and 1920×1080 intrinsics. Exit 1, the image named, nothing printed for it.
    for (bad, why) in [("4.2,4.2,160,120", "177.0° horizontal field of view"), ("1500,1500,960,540", "principal point")]
    {
        let o = corridor(&["tvs", good.to_str().unwrap(), "--json", "--intrinsics", bad]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{bad}: {err}");
        assert!(err.contains("good.png") && err.contains(why) && err.contains("--intrinsics"), "{bad}: {err}");
        assert!(stdout(&o).trim().is_empty(), "{bad}");
    }

    // VP near the right side; the right wall and the ceiling painted like the floor: the right
    // wall has no edge at all, so no floor–wall pair is seen or can be inferred.
    let mut s = Scene::random(320, 240, Pixel::new(290.0, 115.0), 0, &mut ChaCha8Rng::seed_from_u64(9));
    s.doors.retain(|d| d.left_wall);
    s.end_wall = [20.0, 8.0, 30.0, 12.0];
    s.greys[3] = s.greys[0];
    s.greys[1] = s.greys[0];
    let p = dir.path().join("floorless.png");
    s.render().save(&p).unwrap();
    let o = corridor(&["tvs", p.to_str().unwrap(), "--json"]);
    let r: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(r["status"], "partial", "{r}");
    assert_eq!(r["reason"], "no_floor_wall_pair");
    assert_eq!(r["theta_v"].as_f64(), Some(0.0));
    let u = r["vp"][0].as_f64().unwrap();
    assert!((u - 290.0).abs() < 2.0 && (r["vp"][1].as_f64().unwrap() - 115.0).abs() < 2.0, "{r}");
    let x_v = (u * 224.0 / 320.0 - 112.0) / 5675.0;
    assert!((r["omega"].as_f64().unwrap() - 100.0 * x_v / (1.0 + x_v * x_v)).abs() < 1e-9, "{r}");
    let o = corridor(&["tvs", p.to_str().unwrap(), "--json", "--no-partial"]);
    let r: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!((r["status"].as_str(), r["reason"].as_str()), (Some("nil"), Some("no_floor_wall_pair")));
}

#[test]
fn text_mode_prints_vp_and_segments_or_nil() {
    let dir = tempfile::tempdir().unwrap();
    let good = save(dir.path(), "c.png", Pixel::new(150.0, 120.0), 3);
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(64, 48, image::Rgb([90, 90, 90])).save(&blank).unwrap();
    let o = corridor(&["tvs", good.to_str().unwrap(), blank.to_str().unwrap()]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(text.contains("c.png: vp ("), "{text}");
    assert!(text.contains("\n  left  ["), "{text}");
    assert!(text.contains("blank.png: NIL (too few segments)"), "{text}");
}

#[test]
fn an_unreadable_image_is_named_and_exits_1_after_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let good = save(dir.path(), "ok.png", Pixel::new(160.0, 120.0), 4);
    let bad = dir.path().join("broken.png");
    std::fs::write(&bad, b"not a png").unwrap();
    let o = corridor(&["tvs", bad.to_str().unwrap(), good.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("broken.png"), "{err}");
    // The readable image was still analysed.
    assert_eq!(stdout(&o).lines().count(), 1);
    // No image at all is a usage error.
    assert_eq!(corridor(&["tvs"]).status.code(), Some(2));
}

/// `path` re-encoded as a JPEG carrying EXIF `FocalLengthIn35mmFilm = f35_mm`: APP1 "Exif" with a
/// little-endian TIFF block whose IFD0 points to an Exif IFD of that one SHORT entry.
fn jpeg_with_35mm_focal(path: &Path, out: &Path, f35_mm: u16) {
    let mut jpg = Vec::new();
    image::open(path).unwrap().write_to(&mut std::io::Cursor::new(&mut jpg), image::ImageFormat::Jpeg).unwrap();
    let le16 = |x: u16| x.to_le_bytes();
    let le32 = |x: u32| x.to_le_bytes();
    let mut app1 = b"Exif\0\0II*\0".to_vec();
    app1.extend(le32(8));
    app1.extend([&le16(1)[..], &le16(0x8769), &le16(4), &le32(1), &le32(26), &le32(0)].concat());
    app1.extend([&le16(1)[..], &le16(0xA405), &le16(3), &le32(1), &le16(f35_mm), &le16(0), &le32(0)].concat());
    let mut bytes = vec![0xFF, 0xD8, 0xFF, 0xE1];
    bytes.extend(((app1.len() + 2) as u16).to_be_bytes());
    bytes.extend(app1);
    bytes.extend(&jpg[2..]);
    std::fs::write(out, bytes).unwrap();
}

/// A photo whose EXIF gives its focal length gets the calibrated search with exactly the answer
/// `--intrinsics` gives for that focal length and the image centre (CIPA's diagonal rule:
/// 30 mm on a 320 × 240 image is 30 · 400 / 43.2666 px); `--no-exif` and `--intrinsics` win.
#[test]
fn a_focal_length_in_exif_turns_on_the_calibrated_search() {
    let dir = tempfile::tempdir().unwrap();
    let png = save(dir.path(), "c.png", Pixel::new(175.0, 112.0), 5);
    let jpg = dir.path().join("c.jpg");
    jpeg_with_35mm_focal(&png, &jpg, 30);
    let f = 30.0 * 400.0 / 43.266_615_305_567_87;
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["tvs", jpg.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        let o = corridor(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_str(stdout(&o).trim()).unwrap()
    };
    let exif = run(&[]);
    assert_eq!(exif["intrinsics_source"], "exif", "{exif}");
    assert_eq!(exif["vp_source"], "calibrated", "{exif}");
    let flag = run(&["--intrinsics", &format!("{f},{f},160,120")]);
    assert_eq!(flag["intrinsics_source"], "flag");
    for key in ["status", "vp", "median", "theta_v", "omega", "vp_source"] {
        assert_eq!(exif[key], flag[key], "{key}: {exif} vs {flag}");
    }
    let (u, v) = (exif["vp"][0].as_f64().unwrap(), exif["vp"][1].as_f64().unwrap());
    assert!((u - 175.0).abs() < 2.0 && (v - 112.0).abs() < 2.0, "vp ({u}, {v})");
    let plain = run(&["--no-exif"]);
    assert_eq!(plain["intrinsics_source"], serde_json::Value::Null);
    assert_ne!(plain["vp_source"], "calibrated", "{plain}");
}

/// A journal record's intrinsics turn on the calibrated search for its image; a torn line (a
/// crash during an append), last or sealed mid-file, is warned about and skipped, and impossible intrinsics in a
/// record are an error naming the file and line, as `--intrinsics` with the same numbers is.
#[test]
fn journal_intrinsics_a_torn_tail_and_a_negative_focal_length() {
    let dir = tempfile::tempdir().unwrap();
    let good = save(dir.path(), "good.png", Pixel::new(170.0, 110.0), 1);
    let record = |fx: f64| {
        format!(
            r#"{{"schema_version":1,"image":"good.png","sha256":"00","width":320,"height":240,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"unreliable","intrinsics":{{"fx":{fx},"fy":250,"cx":160,"cy":120}}}}"#
        )
    };
    let journal = dir.path().join("annotations.jsonl");
    let run = |text: &str| {
        std::fs::write(&journal, text).unwrap();
        corridor(&["tvs", good.to_str().unwrap(), "--json", "--journal", journal.to_str().unwrap()])
    };
    let torn = format!("{}\n{{\"schema_version\":1,\"image\":\"goo", record(250.0));
    let o = run(&torn);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("warning:") && err.contains("annotations.jsonl:2") && err.contains("torn"), "{err}");
    let r: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(r["intrinsics_source"], "journal", "{r}");
    assert_eq!(r["status"], "ok", "{r}");

    // The same fragment after the annotator's next start, which seals it with a newline and
    // appends on: mid-file now, and still only a warning (it was an error, for good, before).
    let o = run(&format!("{torn}\n{}\n", record(250.0)));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("annotations.jsonl:2: record cut short"));

    // A bad line that is no crash fragment is still an error.
    let o = run(&format!("not json\n{}\n", record(250.0)));
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("annotations.jsonl:1"));

    let o = run(&format!("{}\n", record(-250.0)));
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("annotations.jsonl:1") && err.contains("must be positive"), "{err}");
    assert!(stdout(&o).is_empty());
    // The flag says the same of the same numbers (a leading minus is a value, not an option).
    let o = corridor(&["tvs", good.to_str().unwrap(), "--intrinsics", "-250,250,160,120"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("must be positive"));
}

/// `corridor tvs dir/* --overlay dir`, run twice: the second run's inputs include the first
/// run's `a.tvs.png`, which `a.png`'s new overlay must not replace (nor be read after it was).
#[test]
fn overlays_never_replace_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let a = save(dir.path(), "a.png", Pixel::new(180.0, 115.0), 1);
    let other = save(dir.path(), "other.png", Pixel::new(120.0, 125.0), 3);
    let posing = dir.path().join("a.tvs.png");
    std::fs::copy(&other, &posing).unwrap();
    let before = std::fs::read(&posing).unwrap();
    let o = corridor(&[
        "tvs",
        a.to_str().unwrap(),
        posing.to_str().unwrap(),
        "--json",
        "--overlay",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&posing).unwrap(), before, "an input was overwritten");
    let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    // The second image is other.png's corridor, analysed as it was on disk.
    let u = lines[1]["vp"][0].as_f64().unwrap();
    assert!((u - 120.0).abs() < 2.0, "{}", lines[1]);
    assert!(dir.path().join("a-1.tvs.png").is_file());
    assert!(dir.path().join("a.tvs.tvs.png").is_file());
}

/// `--threads` analyses several images at once; the answers, the errors and the overlays come
/// out in the order given and byte-identical at any thread count (each image's analysis runs on
/// one worker, in one fixed order).
#[test]
fn threads_change_nothing_in_the_output_nor_its_order() {
    let dir = tempfile::tempdir().unwrap();
    let mut images: Vec<PathBuf> = (0..7)
        .map(|i| save(dir.path(), &format!("c{i}.png"), Pixel::new(120.0 + 15.0 * i as f64, 110.0 + 2.0 * i as f64), i))
        .collect();
    let bad = dir.path().join("broken.png");
    std::fs::write(&bad, b"not a png").unwrap();
    images.insert(3, bad);
    let run = |threads: &str| {
        let ov = dir.path().join(format!("ov{threads}"));
        let mut args = vec!["tvs", "--json", "--threads", threads, "--overlay", ov.to_str().unwrap()];
        args.extend(images.iter().map(|p| p.to_str().unwrap()));
        let o = corridor(&args);
        assert_eq!(o.status.code(), Some(1), "one image is unreadable");
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&ov)
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
            .collect();
        files.sort();
        (o.stdout, o.stderr, files)
    };
    let one = run("1");
    let lines: Vec<serde_json::Value> =
        String::from_utf8_lossy(&one.0).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let named: Vec<&str> = lines.iter().map(|l| l["image"].as_str().unwrap()).collect();
    let readable: Vec<&str> =
        images.iter().filter(|p| !p.ends_with("broken.png")).map(|p| p.to_str().unwrap()).collect();
    assert_eq!(named, readable, "answers in the order given, the unreadable one left out");
    // Each drawn corridor's VP where it was drawn (so the answers are the images', not shuffled).
    for (i, l) in lines.iter().enumerate() {
        let u = l["vp"][0].as_f64().unwrap();
        assert!((u - (120.0 + 15.0 * i as f64)).abs() < 2.0, "{l}");
    }
    assert_eq!(one.2.len(), 7, "an overlay per readable image");
    assert!(String::from_utf8_lossy(&one.1).contains("broken.png"));
    for threads in ["2", "3"] {
        assert_eq!(run(threads), one, "--threads {threads} against --threads 1");
    }
    assert_eq!(corridor(&["tvs", "--threads", "2000", readable[0]]).status.code(), Some(2));
}
