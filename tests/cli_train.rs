//! `corridor train` and `corridor predict` end to end, on a tiny synthetic dataset: a bright
//! column whose position encodes ω.

use std::path::Path;
use std::process::Command;

mod common;

fn corridor() -> Command {
    Command::new(env!("CARGO_BIN_EXE_corridor"))
}

/// `corridor train DATA --out RUN`, for the caller to add its options to.
fn train(data: impl AsRef<std::ffi::OsStr>, run: impl AsRef<std::ffi::OsStr>) -> Command {
    let mut c = corridor();
    c.arg("train").arg(data).arg("--out").arg(run);
    c
}

fn make_dataset(dir: &Path) {
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let mut csv = String::from("file_name,omega,source_id,noise,noise_params,split,fold\n");
    for i in 0..24u32 {
        let u = 2 + (i * 7) % 28;
        let img = image::RgbImage::from_fn(32, 32, |x, _| {
            let v = if x + 1 >= u && x <= u + 1 { 230 } else { 40 };
            image::Rgb([v, v, v])
        });
        img.save(dir.join(format!("images/i{i}.png"))).unwrap();
        let split = if i < 18 { "train" } else { "val" };
        csv.push_str(&format!("images/i{i}.png,{},i{i},clean,{{}},{split},\n", (f64::from(u) - 15.5) / 10.0));
    }
    std::fs::write(dir.join("metadata.csv"), csv).unwrap();
    write_manifest(dir, 18, 6);
}

/// A dataset.json that `corridor check` accepts: every file's sha256 and the counts.
fn write_manifest(dir: &Path, n_train: usize, n_val: usize) {
    use corridor_schema::image_io::sha256_file;
    let mut files = std::collections::BTreeMap::new();
    files.insert("metadata.csv".to_string(), sha256_file(&dir.join("metadata.csv")).unwrap());
    for e in std::fs::read_dir(dir.join("images")).unwrap() {
        let name = format!("images/{}", e.unwrap().file_name().to_string_lossy());
        files.insert(name.clone(), sha256_file(&dir.join(&name)).unwrap());
    }
    let counts = [("train", n_train), ("val", n_val)]
        .into_iter()
        .map(|(s, n)| (s.to_string(), std::collections::BTreeMap::from([("clean".to_string(), n)])))
        .collect();
    let m = corridor_schema::DatasetManifest {
        schema_version: corridor_schema::SCHEMA_VERSION,
        seed: 0,
        profile: "paper".into(),
        tool_version: "test".into(),
        split_protocol: Default::default(),
        counts,
        files,
    };
    std::fs::write(dir.join("dataset.json"), serde_json::to_vec_pretty(&m).unwrap()).unwrap();
}

#[test]
fn train_then_predict_and_refuse_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let run = dir.path().join("run");
    let out = train(&data, &run)
        .args(["--model", "small", "--epochs", "2", "--input-size", "32", "--quiet", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["epochs_run"], 2);
    assert_eq!(summary["train_images"], 18);
    assert!(String::from_utf8_lossy(&out.stderr).contains("starts from random initialisation"));
    for f in ["config.json", "log.csv", "loss.png", "best.bpk"] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    // (Moved from trainer/tests/train.rs: the loss curve is drawn by corridor-eval.)
    let png = image::open(run.join("loss.png")).unwrap();
    assert_eq!((png.width(), png.height()), (800, 500));

    let out = corridor()
        .arg("predict")
        .arg(&run)
        .arg(data.join("images/i0.png"))
        .arg(data.join("images/i1.png"))
        .args(["--batch", "1", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert!(v[0]["omega"].as_f64().unwrap().is_finite());

    // Bad input: exit 1 with the file named.
    let out = corridor().arg("predict").arg(&run).arg(dir.path().join("nope.png")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.png"));
    let out = train(&data, &run).args(["--model", "small"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a run"));
    let out = train(&data, &run).args(["--model", "big"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // The heatmap's stages 3–5 must tile: 48 px gives 6×6, 3×3 and 2×2 grids that do not.
    let fresh = dir.path().join("heat");
    let out = train(&data, &fresh).args(["--model", "heatmap", "--input-size", "48"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("multiple of 32"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!fresh.exists(), "nothing written for a refused configuration");
    // A small CNN has no heatmap to draw: --overlay is refused before anything is written.
    let looked = dir.path().join("looked");
    let out = corridor()
        .arg("predict")
        .arg(&run)
        .arg(data.join("images/i0.png"))
        .arg("--overlay")
        .arg(&looked)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("is a small run"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!looked.exists());
}

/// Two processes, same data and seed: the same best.bpk and checkpoint files, byte for byte.
/// burn draws parameter ids at random and its optimizer keeps per-parameter state in a hash map
/// whose seed changes from process to process; both reached the files before.
#[test]
fn two_runs_write_byte_identical_weight_and_optimizer_files() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let files = |name: &str| {
        let run = dir.path().join(name);
        let out = train(&data, &run)
            .args(["--model", "small", "--epochs", "2", "--input-size", "32", "--quiet"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        ["best.bpk", "checkpoint/epoch-002.model.bpk", "checkpoint/epoch-002.optim.bpk"]
            .map(|f| std::fs::read(run.join(f)).unwrap_or_else(|e| panic!("{name}/{f}: {e}")))
    };
    let (a, b) = (files("a"), files("b"));
    for (f, (x, y)) in ["best.bpk", "model checkpoint", "optimizer checkpoint"].iter().zip(a.iter().zip(&b)) {
        assert!(x == y, "{f}: the two runs wrote different bytes ({} vs {})", x.len(), y.len());
    }
}

#[test]
fn predict_answers_the_readable_images_and_names_each_bad_one_once() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let run = dir.path().join("run");
    let out = train(&data, &run)
        .args(["--model", "small", "--epochs", "1", "--input-size", "32", "--quiet"])
        .args(["--hflip", "--jitter", "0.2", "--saturation", "0.3", "--hue", "0.05", "--gamma", "0.3"])
        .args(["--grayscale", "0.1", "--noise", "0.02", "--blur", "1.0"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Every augmentation flag is in config.json.
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    let aug = &c["train"]["augment"];
    assert_eq!(aug["hflip"], true);
    for (k, v) in [("jitter", 0.2), ("saturation", 0.3), ("hue", 0.05), ("gamma", 0.3), ("grayscale", 0.1)] {
        assert!((aug[k].as_f64().unwrap() - v).abs() < 1e-6, "{k}: {aug}");
    }
    assert!((aug["noise"].as_f64().unwrap() - 0.02).abs() < 1e-6 && aug["blur"] == 1.0, "{aug}");

    let broken = dir.path().join("broken.png");
    std::fs::write(&broken, b"not a png").unwrap();
    let missing = dir.path().join("missing.png");
    let out = corridor()
        .arg("predict")
        .arg(&run)
        .arg(data.join("images/i0.png"))
        .arg(&broken)
        .arg(data.join("images/i1.png"))
        .arg(&missing)
        .arg(data.join("images/i2.png"))
        .args(["--batch", "2", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v.as_array().unwrap().iter().map(|r| r["image"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 3, "{v}");
    for (name, i) in names.iter().zip(["i0.png", "i1.png", "i2.png"]) {
        assert!(name.ends_with(i), "{names:?}");
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("broken.png").count(), 1, "{err}");
    assert_eq!(err.matches("missing.png").count(), 1, "{err}");
    assert!(err.contains("2 of 5 images could not be read"), "{err}");

    // A folder stands for its images, sorted by path (here read back with read_dir and sorted):
    // the same answers as listing them; tvs takes folders the same way.
    let mut listed: Vec<std::path::PathBuf> =
        std::fs::read_dir(data.join("images")).unwrap().map(|e| e.unwrap().path()).collect();
    listed.sort();
    let by_folder = corridor().arg("predict").arg(&run).arg(data.join("images")).arg("--json").output().unwrap();
    assert!(by_folder.status.success(), "{}", String::from_utf8_lossy(&by_folder.stderr));
    let by_files = corridor().arg("predict").arg(&run).args(&listed).arg("--json").output().unwrap();
    assert_eq!(String::from_utf8_lossy(&by_folder.stdout), String::from_utf8_lossy(&by_files.stdout));
    let tvs = corridor().arg("tvs").arg(data.join("images")).arg("--json").output().unwrap();
    let tvs_images: Vec<String> = String::from_utf8_lossy(&tvs.stdout)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["image"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(tvs_images, listed.iter().map(|p| p.display().to_string()).collect::<Vec<_>>());
    // A folder of nothing but iPhone photos: exit 1, the folder named, and why.
    let heic = dir.path().join("iphone");
    std::fs::create_dir_all(&heic).unwrap();
    std::fs::write(heic.join("IMG_0001.HEIC"), b"\0\0\0\x18ftypheic").unwrap();
    let out = corridor().arg("predict").arg(&run).arg(&heic).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("iphone: no images in this folder") && err.contains("IMG_0001.HEIC): HEIC/HEIF"), "{err}");

    // --batch larger than the training set (18 images) names both numbers, exit 1.
    let out = train(&data, dir.path().join("big"))
        .args(["--model", "small", "--input-size", "32", "--batch", "64", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--batch 64") && err.contains("18 train images"), "{err}");
    assert!(!dir.path().join("big").exists());
}

/// models/synth (issue 14.3) is a run folder `predict` and `train --init` accept: it steers the
/// right way on sample_data's clearly turned frames (|yaw| > 0.2 rad, VP in view; truth.csv's ω
/// sign, worked out from the geometry), answers a mirrored photo with exactly the opposite ω
/// (mirror averaging), and fine-tunes from its weights.
#[test]
fn the_bundled_model_steers_mirrors_and_fine_tunes() {
    let root = &common::checkout();
    let model = root.join("models/synth");
    let rows = corridor_schema::truth::read_truth(&root.join("sample_data/truth.csv")).unwrap();
    let turned: Vec<(String, f64)> = rows
        .iter()
        .filter(|r| r.reliable && r.yaw_rad.abs() > 0.2)
        .take(8)
        .map(|r| (r.image.clone(), r.omega))
        .collect();
    assert_eq!(turned.len(), 8);
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<std::path::PathBuf> = Vec::new();
    for (i, (image, _)) in turned.iter().enumerate() {
        let src = root.join("sample_data").join(image);
        let flipped = dir.path().join(format!("mirror{i}.png"));
        image::imageops::flip_horizontal(&image::open(&src).unwrap().to_rgb8()).save(&flipped).unwrap();
        args.push(src);
        args.push(flipped);
    }
    let out = corridor().arg("predict").arg(&model).args(&args).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The same bytes on one worker and on three. (Not across --batch: the GEMMs' blocking
    // depends on how many images share a pass, which can move the last bit.)
    for extra in [["--threads", "1"], ["--threads", "3"]] {
        let again = corridor().arg("predict").arg(&model).args(&args).arg("--json").args(extra).output().unwrap();
        assert_eq!(String::from_utf8_lossy(&again.stdout), String::from_utf8_lossy(&out.stdout), "{extra:?}");
    }
    // It answers at its config.json's predict_input_size (the mean at 160, 192, 224 and 256 px),
    // not at its training 160 px alone: `--input-size 160,192,224,256` is the same answer, the
    // mean of the four single sizes' answers to rounding, `--input-size 160` another, 100 px a
    // refusal.
    let at = |size: &str| {
        corridor().arg("predict").arg(&model).args(&args).args(["--json", "--input-size", size]).output().unwrap()
    };
    assert_eq!(at("160,192,224,256").stdout, out.stdout);
    assert_ne!(at("160").stdout, out.stdout);
    let omegas = |o: &std::process::Output| -> Vec<f64> {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v.as_array().unwrap().iter().map(|r| r["omega"].as_f64().unwrap()).collect()
    };
    let (ours, each) = (omegas(&out), ["160", "192", "224", "256"].map(|s| omegas(&at(s))));
    for (i, w) in ours.iter().enumerate() {
        let mean = each.iter().map(|e| e[i]).sum::<f64>() / 4.0;
        // (The JSON prints each ω to 17 digits, so the mean of the printed ones is within 1e-15.)
        assert!((w - mean).abs() < 1e-12, "image {i}: {w} vs the mean {mean}");
    }
    let refused = at("100");
    assert_eq!(refused.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("multiple of 32"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let w: Vec<f64> = v.as_array().unwrap().iter().map(|r| r["omega"].as_f64().unwrap()).collect();
    for (i, (image, truth)) in turned.iter().enumerate() {
        let (a, m) = (w[2 * i], w[2 * i + 1]);
        assert_eq!(a.signum(), truth.signum(), "{image}: ω {a} but truth {truth}");
        // The JPEG decoded vs its lossless mirror: the same pixels mirrored, so −ω to rounding —
        // each resize rounds to bytes, and resizing the mirror differs from mirroring
        // the resize by one grey level on ~0.3 % of the pixels (image's Triangle filter).
        assert!((a + m).abs() < 5e-3, "{image}: {a} vs mirrored {m}");
    }
    // It equalizes each photo's lightness before resizing (config.json's predict_clahe): its
    // answer is the raw network's (`--no-clahe`) on the equalized image, saved losslessly.
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("config.json")).unwrap()).unwrap();
    let clahe: corridor_trainer::contrast::Clahe = serde_json::from_value(cfg["predict_clahe"].clone()).unwrap();
    let equalized = dir.path().join("equalized.png");
    clahe.apply(&image::open(&args[0]).unwrap().to_rgb8()).save(&equalized).unwrap();
    let one = |img: &std::path::Path, extra: &[&str]| {
        let o = corridor().arg("predict").arg(&model).arg(img).arg("--json").args(extra).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        omegas(&o)[0]
    };
    // (One image per call each time: the batch's size can move the last bit, see above.)
    let by_default = one(&args[0], &[]);
    assert_eq!(one(&equalized, &["--no-clahe"]), by_default);
    assert_ne!(one(&args[0], &["--no-clahe"]), by_default);

    let data = dir.path().join("data");
    make_dataset(&data);
    let run = dir.path().join("tuned");
    let out = train(&data, &run)
        .args(["--init"])
        .arg(&model)
        .args(["--model", "heatmap-context", "--input-size", "128", "--epochs", "1", "--quiet"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert!(cfg["init_sha256"].as_str().is_some_and(|s| s.len() == 64), "{cfg}");
    let out = train(&data, dir.path().join("bad"))
        .arg("--init")
        .arg(&model)
        .args(["--model", "small", "--input-size", "32", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "a small CNN cannot start from the heatmap one");
}

/// Where models/synth looked (`predict --json`'s "attention", `--overlay`): on sample_data's
/// reliable renders the point its answer was read from lies near the true vanishing point
/// (truth.csv's vp_u, vp_v, projected from the scene), though it was trained on ω alone —
/// nearer than the image centre on every one; on renders whose VP is out of view its heat is
/// spread wider ("attention_spread"); each overlay is the photo's size, marked at that point;
/// a mirrored photo's point is mirrored; one thread writes the same bytes as two.
#[test]
fn the_bundled_model_looks_at_the_vanishing_point() {
    let root = &common::checkout();
    let rows = corridor_schema::truth::read_truth(&root.join("sample_data/truth.csv")).unwrap();
    let reliable: Vec<_> = rows.iter().filter(|r| r.reliable).take(12).collect();
    let unreliable: Vec<_> = rows.iter().filter(|r| !r.reliable).take(12).collect();
    let dir = tempfile::tempdir().unwrap();
    let looked = dir.path().join("looked");
    let first = root.join("sample_data").join(&reliable[0].image);
    let mirror = dir.path().join("mirror.png");
    image::imageops::flip_horizontal(&image::open(&first).unwrap().to_rgb8()).save(&mirror).unwrap();
    // The first image again under its own name in another folder: its overlay takes the next
    // free name, whatever the thread count.
    let twin = dir.path().join("twin").join(first.file_name().unwrap());
    std::fs::create_dir_all(twin.parent().unwrap()).unwrap();
    std::fs::copy(&first, &twin).unwrap();
    let images: Vec<_> = reliable.iter().map(|r| root.join("sample_data").join(&r.image)).collect();
    let predict = |looked: &std::path::Path, threads: &str| {
        corridor()
            .arg("predict")
            .arg(root.join("models/synth"))
            .args(&images)
            .arg(&mirror)
            .args(unreliable.iter().map(|r| root.join("sample_data").join(&r.image)))
            .arg(&twin)
            .arg("--json")
            .arg("--overlay")
            .arg(looked)
            .args(["--threads", threads])
            .output()
            .unwrap()
    };
    let out = predict(&looked, "2");
    // Decoding and drawing run in parallel: one thread writes the same answers and files.
    let alone = dir.path().join("alone");
    let one = predict(&alone, "1");
    assert_eq!(out.stdout, one.stdout, "--threads 1 changed the answers");
    let files = |d: &std::path::Path| {
        let mut f: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        f.sort();
        f
    };
    assert_eq!(files(&looked), files(&alone));
    assert_eq!(files(&looked).len(), images.len() + unreliable.len() + 2);
    for f in files(&looked) {
        assert!(std::fs::read(looked.join(&f)).unwrap() == std::fs::read(alone.join(&f)).unwrap(), "{f:?}");
    }
    let stem = first.file_stem().unwrap().to_string_lossy().into_owned();
    assert_eq!(
        std::fs::read(looked.join(format!("{stem}.predict.png"))).unwrap(),
        std::fs::read(looked.join(format!("{stem}-1.predict.png"))).unwrap(),
        "the twin's overlay is the first image's"
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let vp = |i: usize| [v[i]["attention"][0].as_f64().unwrap(), v[i]["attention"][1].as_f64().unwrap()];
    let mut off = Vec::new();
    for (i, r) in reliable.iter().enumerate() {
        let [u, w] = vp(i);
        let (att, centre) = (
            (u - r.vp_u).hypot(w - r.vp_v),
            (f64::from(r.width) / 2.0 - r.vp_u).hypot(f64::from(r.height) / 2.0 - r.vp_v),
        );
        assert!(att < centre, "{}: {att:.1} px from the VP, the centre {centre:.1}", r.image);
        off.push(att / f64::from(r.width));
    }
    off.sort_by(f64::total_cmp);
    // Measured: median 0.078 of the width on these 12 (0.063 on all 216 reliable frames, the
    // image centre 0.227; models/synth/README.md).
    assert!(off[off.len() / 2] < 0.12, "distances / width: {off:?}");
    // Measured medians: 0.387 on the 12 reliable frames, 0.758 on the 12 unreliable ones
    // (all 240: 0.388 and 0.681, AUC 0.997).
    let median_spread = |range: std::ops::Range<usize>| {
        let mut s: Vec<f64> = range.map(|i| v[i]["attention_spread"].as_f64().unwrap()).collect();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let n = reliable.len();
    let (sure, unsure) = (median_spread(0..n), median_spread(n + 1..n + 1 + unreliable.len()));
    assert!(unsure > sure + 0.2, "median spread: reliable {sure}, unreliable {unsure}");
    // The mirror: u → W − u, v kept, to the resize's rounding.
    let (a, m) = (vp(0), vp(reliable.len()));
    let width = f64::from(reliable[0].width);
    assert!((a[0] - (width - m[0])).abs() < 0.5 && (a[1] - m[1]).abs() < 0.5, "{a:?} vs mirrored {m:?}");
    for (i, r) in reliable.iter().enumerate() {
        let stem = std::path::Path::new(&r.image).file_stem().unwrap().to_string_lossy().into_owned();
        let png = image::open(looked.join(format!("{stem}.predict.png"))).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (r.width, r.height), "{stem}");
        let [u, w] = vp(i);
        let (u, w) = (u.clamp(0.0, f64::from(r.width) - 1.0) as u32, w.clamp(0.0, f64::from(r.height) - 1.0) as u32);
        assert_eq!(
            *png.get_pixel(u, w),
            corridor_eval::report::attention::MARK_RGB,
            "{stem}: the cyan mark at the reported point"
        );
    }
    assert!(looked.join("mirror.predict.png").is_file());
}

/// The GPU path without a GPU: a build with `--features wgpu` trains on `--device wgpu` (CI runs
/// it on Mesa's software Vulkan, lavapipe: `.ci/wgpu`) the same network the CPU backend trains —
/// same initial weights, batches and augmentation draws, so every epoch's losses and the
/// predictions of the two runs agree within float tolerance (the backends sum in other orders).
#[cfg(feature = "wgpu")]
#[test]
fn wgpu_trains_what_the_cpu_backend_trains() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let cpu = train_on(dir.path(), &data, "cpu", "2").expect("the cpu backend trains");
    let gpu = train_on(dir.path(), &data, "wgpu", "2").expect("this build has wgpu");
    assert_close(&cpu, &gpu, "wgpu");
}

/// Every epoch's (train, val) loss, the run's ω for the 24 images of `make_dataset` and its
/// best.bpk, of a small run on `device` with `--threads`, in `parent/<device>-<threads>`
/// (replaced); `None`
/// when the run failed saying its device is unavailable here (oneDNN not installed).
type Trained = (Vec<(f64, f64)>, Vec<f64>, Vec<u8>);
fn train_on(parent: &Path, data: &Path, device: &str, threads: &str) -> Option<Trained> {
    let run = parent.join(format!("{device}-{threads}"));
    let _ = std::fs::remove_dir_all(&run);
    let out = train(data, &run)
        .args(["--model", "small", "--epochs", "2", "--batch", "6", "--input-size", "32", "--hflip"])
        .args(["--seed", "5", "--quiet", "--device", device, "--threads", threads])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && stderr.contains("oneDNN is not installed") {
        eprintln!("skipped {device}: {stderr}");
        return None;
    }
    assert!(out.status.success(), "{device}: {stderr}");
    let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
    let losses: Vec<(f64, f64)> = log
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            (f[1], f[2])
        })
        .collect();
    let images: Vec<_> = (0..24).map(|i| data.join(format!("images/i{i}.png"))).collect();
    let out = corridor().arg("predict").arg(&run).args(&images).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let omegas: Vec<f64> = v.as_array().unwrap().iter().map(|r| r["omega"].as_f64().unwrap()).collect();
    Some((losses, omegas, std::fs::read(run.join("best.bpk")).unwrap()))
}

/// Two runs of the same network, batches and augmentation draws on two backends (which sum in
/// other orders): every epoch's losses and every prediction within float tolerance.
fn assert_close(cpu: &Trained, other: &Trained, name: &str) {
    let ((cpu_loss, cpu_omega, _), (loss, omega, _)) = (cpu, other);
    assert_eq!(cpu_loss.len(), 2);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-3 * (1.0 + a.abs());
    for ((ct, cv), (t, v)) in cpu_loss.iter().zip(loss) {
        assert!(close(*ct, *t) && close(*cv, *v), "losses cpu {cpu_loss:?} vs {name} {loss:?}");
    }
    // Training moved the weights (the comparison is not of two untouched initialisations).
    assert!(cpu_loss[0].0 != cpu_loss[1].0);
    for (c, g) in cpu_omega.iter().zip(omega) {
        assert!(close(*c, *g), "ω cpu {cpu_omega:?} vs {name} {omega:?}");
    }
}

/// `--device onednn` (issue 18) trains what the default CPU path trains, within float
/// tolerance, and gives the same bytes twice at the same thread count. Skipped where
/// libdnnl.so.2 is missing, unless CORRIDOR_REQUIRE_ONEDNN is set (.ci/run sets it once it has
/// installed libdnnl2).
#[test]
fn onednn_trains_what_the_cpu_backend_trains() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let Some(onednn) = train_on(dir.path(), &data, "onednn", "2") else {
        assert!(std::env::var_os("CORRIDOR_REQUIRE_ONEDNN").is_none(), "CORRIDOR_REQUIRE_ONEDNN set, no oneDNN");
        return;
    };
    let cpu = train_on(dir.path(), &data, "cpu", "2").unwrap();
    assert_close(&cpu, &onednn, "onednn");
    let again = train_on(dir.path(), &data, "onednn", "2").unwrap();
    assert!(again.2 == onednn.2, "two oneDNN runs at 2 threads gave different weights");
}

/// `train --threads N`: the default CPU path gives the same bytes at 1 and 3 threads as at 2
/// (the README's promise), and the flag is a usage error out of its range.
#[test]
fn train_threads_do_not_change_the_weights() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data);
    let two = train_on(dir.path(), &data, "cpu", "2").unwrap();
    for threads in ["1", "3"] {
        let other = train_on(dir.path(), &data, "cpu", threads).unwrap();
        assert!(other.2 == two.2, "--threads {threads} gave other weights than --threads 2");
        assert_eq!(other.0, two.0, "--threads {threads}: other losses");
    }
    let out = train(&data, dir.path().join("bad")).args(["--threads", "5000"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.path().join("bad").exists());
}
