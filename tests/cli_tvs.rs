//! End-to-end tests of `corridor tvs` through the real binary, on drawn corridors with known VPs.

use corridor_core::Pixel;
use corridor_tvs::scene::Scene;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn corridor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_corridor")).args(args).output().expect("run corridor")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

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
    assert!(n["vp"].is_null() && n["omega"].is_null());

    for name in ["good.tvs.png", "unreliable.tvs.png"] {
        let img = image::open(overlays.join(name)).unwrap();
        assert_eq!((img.width(), img.height()), (320, 240));
    }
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
