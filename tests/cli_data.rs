//! End-to-end tests of `corridor augment`, `build` and `check` through the real binary, on a
//! tiny synthetic source drawn here (a handful of 48×36 images and a journal).

use corridor_schema::{AnnotationRecord, Status};
use image::{Rgb, RgbImage};
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{corridor, p, stderr};

const W: u32 = 48;
const H: u32 = 36;
const GOOD: usize = 20;

fn record(image: &str, status: Status, vp: Option<[f64; 2]>) -> String {
    let r = AnnotationRecord {
        schema_version: corridor_schema::SCHEMA_VERSION,
        image: image.into(),
        sha256: String::new(),
        width: W,
        height: H,
        annotator: "test".into(),
        time: "2026-12-13T00:00:00Z".into(),
        status,
        vp,
        median: vp.map(|[u, _]| [u - 6.0, f64::from(H)]),
        segments: None,
        intrinsics: None,
        origin: None,
        elapsed_ms: None,
        partial: None,
        op: Default::default(),
    };
    serde_json::to_string(&r).unwrap()
}

/// 20 good annotated images (VP sweeping left → right, so ω spans both signs), 3 unreliable ones
/// with judgments, and three broken files that are annotated too: a truncated JPEG, a zero-byte
/// PNG and a PNG header claiming 30000×30000.
fn make_source(dir: &Path) {
    let images = dir.join("images");
    fs::create_dir_all(&images).unwrap();
    let mut journal = String::new();
    for i in 0..GOOD + 3 {
        let img = RgbImage::from_fn(W, H, |x, y| {
            let v = (x * 5 + y * 3 + (i as u32) * 17 + (x * y) % 7) % 256;
            Rgb([v as u8, (255 - v) as u8, ((x * 11 + i as u32) % 256) as u8])
        });
        let name = format!("images/img_{i:02}.png");
        img.save(dir.join(&name)).unwrap();
        if i < GOOD {
            let u = 4.0 + 40.0 * i as f64 / (GOOD - 1) as f64;
            journal += &record(&name, Status::Annotated, Some([u, 14.0]));
        } else {
            journal += &record(&name, Status::Unreliable, None);
        }
        journal.push('\n');
    }
    // Broken files.
    let mut jpeg = Vec::new();
    RgbImage::from_pixel(W, H, Rgb([9, 9, 9]))
        .write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg)
        .unwrap();
    fs::write(images.join("corrupt.jpg"), &jpeg[..jpeg.len() / 3]).unwrap();
    fs::write(images.join("empty.png"), b"").unwrap();
    fs::write(images.join("huge.png"), huge_png_header()).unwrap();
    for name in ["corrupt.jpg", "empty.png", "huge.png"] {
        journal += &record(&format!("images/{name}"), Status::Annotated, Some([24.0, 14.0]));
        journal.push('\n');
    }
    fs::write(dir.join("annotations.jsonl"), journal).unwrap();
    let mut judgments = String::from("image,annotator,pass,choice,reaction_ms,block_seed,time\n");
    for i in GOOD..GOOD + 3 {
        judgments += &format!("images/img_{i:02}.png,judge,1,left,800,3,2026-12-13T00:00:00Z\n");
    }
    fs::write(dir.join("judgments.csv"), judgments).unwrap();
}

fn huge_png_header() -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(30000u32.to_be_bytes());
    ihdr.extend(30000u32.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    png.extend(13u32.to_be_bytes());
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
        png.extend(0u32.to_be_bytes());
        png.extend(chunk);
        png.extend(crc32(chunk).to_be_bytes());
    }
    png
}

/// Every file under `dir`: relative path → bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                out.insert(path.strip_prefix(root).unwrap().display().to_string(), fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn build(source: &Path, out: &Path, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec!["build", p(source), "--out", p(out), "--seed", "5", "--threads", threads];
    args.extend(extra);
    corridor(&args)
}

#[test]
fn build_is_leak_free_complete_deterministic_and_checkable() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let o = build(&source, &a, "1", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = stderr(&o);
    // The broken files are named with their reason; the rest was built.
    assert!(log.contains("skipped 3 images"), "{log}");
    assert!(log.contains("images/corrupt.jpg") && log.contains("cannot decode image"), "{log}");
    assert!(log.contains("images/empty.png") && log.contains("empty file (0 bytes)"), "{log}");
    assert!(log.contains("images/huge.png") && log.contains("30000x30000, over the 120000000-pixel limit"), "{log}");

    // Same seed at 2 threads: byte-identical, every file.
    let o = build(&source, &b, "2", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs between --threads 1 and 2");
    }
    assert!(!tmp.path().read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains(".tmp-")));

    // Splits: no source in two splits; test = clean + all four noises; train/val = clean + one.
    let rows = corridor_schema::dataset::read_metadata(&a.join("metadata.csv")).unwrap();
    let mut per_source: BTreeMap<&str, (BTreeSet<_>, Vec<_>)> = BTreeMap::new();
    for r in &rows {
        let e = per_source.entry(&r.source_id).or_default();
        e.0.insert(r.split);
        e.1.push(r.noise);
        assert!(a.join(&r.file_name).is_file(), "{}", r.file_name);
    }
    assert_eq!(per_source.len(), GOOD + 3, "20 good + 3 unreliable sources");
    let mut n_test = 0;
    for (id, (splits, noises)) in &per_source {
        assert_eq!(splits.len(), 1, "{id} spans {splits:?}");
        let split = *splits.iter().next().unwrap();
        let set: BTreeSet<_> = noises.iter().copied().collect();
        use corridor_schema::{Noise, Split};
        match split {
            Split::Test => {
                n_test += 1;
                assert_eq!(set, Noise::ALL.into_iter().collect(), "{id}");
            }
            Split::Train | Split::Val => {
                assert_eq!(noises.len(), 2, "{id}: {noises:?}");
                assert!(set.contains(&Noise::Clean));
            }
            Split::Unreliable => assert_eq!(noises, &vec![Noise::Clean]),
        }
    }
    assert_eq!(n_test, 2, "10 % of 20 sources");
    assert!(rows.iter().filter(|r| r.split == corridor_schema::Split::Unreliable).all(|r| r.omega.is_none()));
    assert!(a.join("judgments.csv").is_file());
    let manifest = corridor_schema::dataset::read_manifest(&a.join("dataset.json")).unwrap();
    assert_eq!(manifest.counts["test"]["motion"], 2);
    assert_eq!(manifest.files.len(), rows.len() + 2, "images + metadata.csv + judgments.csv");

    // check: passes, then fails naming the file after one flipped byte.
    let o = corridor(&["check", p(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let victim = &rows[3].file_name;
    let mut bytes = fs::read(a.join(victim)).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x01;
    fs::write(a.join(victim), bytes).unwrap();
    let o = corridor(&["check", p(&a)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{victim}: sha256")), "{}", stderr(&o));

    // A leak written into metadata.csv by hand: named with its line, next to the hash mismatch.
    let meta = fs::read_to_string(b.join("metadata.csv")).unwrap();
    let mut lines: Vec<String> = meta.lines().map(String::from).collect();
    let i = lines.iter().position(|l| l.contains("__clean.png") && l.contains(",train,")).unwrap();
    lines[i] = lines[i].replace(",train,", ",val,");
    let leaked = tmp.path().join("leaked");
    fs::create_dir_all(&leaked).unwrap();
    for (k, v) in &tb {
        fs::create_dir_all(leaked.join(k).parent().unwrap()).unwrap();
        fs::write(leaked.join(k), v).unwrap();
    }
    fs::write(leaked.join("metadata.csv"), lines.join("\n") + "\n").unwrap();
    let o = corridor(&["check", p(&leaked)]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("metadata.csv: sha256") && err.contains("(a leak;"), "{err}");

    // An existing dataset is only replaced with --force.
    let o = build(&source, &b, "2", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("already exists; pass --force"), "{}", stderr(&o));
    let o = build(&source, &b, "2", &["--force", "--folds", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = corridor_schema::dataset::read_metadata(&b.join("metadata.csv")).unwrap();
    assert!(
        rows.iter()
            .all(|r| (r.fold.is_some())
                == matches!(r.split, corridor_schema::Split::Train | corridor_schema::Split::Val))
    );
    assert!(corridor(&["check", p(&b)]).status.success());

    python_interop(&b);
}

/// The dataset loads in Python with no code of ours (plain csv + PIL, and Hugging Face
/// `datasets`' imagefolder), when Python with `datasets` is installed.
fn python_interop(dataset: &Path) {
    let has = Command::new("python3").args(["-c", "import datasets, PIL"]).output().is_ok_and(|o| o.status.success());
    if !has {
        eprintln!(
            "SKIP python interop: python3 with `datasets` and `pillow` not available (pip install datasets pillow)"
        );
        return;
    }
    let script = common::checkout().join("tests/interop/load_dataset.py");
    let cache = tempfile::tempdir().unwrap();
    let o = Command::new("python3")
        .arg(&script)
        .arg(dataset)
        .env("HF_DATASETS_CACHE", cache.path())
        .env("HF_HUB_OFFLINE", "1")
        .env("HF_DATASETS_OFFLINE", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "python interop failed:\n{}\n{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("\"rows\""), "{out}");
    eprintln!("python interop: {}", out.trim());
}

#[test]
fn augment_is_byte_identical_at_any_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    make_source(&source);
    let labels = tmp.path().join("labels.csv");
    let o = corridor(&["label", p(&source.join("annotations.jsonl")), "--out", p(&labels)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let images = source.join("images");
    let mut trees = Vec::new();
    for (threads, all) in [("1", true), ("2", true), ("2", false)] {
        let out = tmp.path().join(format!("aug_{threads}_{all}"));
        let mut args = vec!["augment", p(&images), "--labels", p(&labels), "--out", p(&out)];
        args.extend(["--seed", "11", "--threads", threads]);
        if all {
            args.push("--all-noises");
        }
        let o = corridor(&args);
        // The three broken files are labeled but cannot be read: named, exit 1, the rest written.
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("skipped images/empty.png"), "{}", stderr(&o));
        trees.push(tree(&out));
    }
    assert_eq!(trees[0], trees[1], "--threads 1 and 2 differ");
    assert_eq!(trees[0].len(), GOOD * 4 + 1, "four noises per good image + augment.csv");
    assert_eq!(trees[2].len(), GOOD + 1, "one noise per image");
    // The one-noise run's image is the same file as the all-noises run's copy of that noise.
    for (name, bytes) in &trees[2] {
        if name.ends_with(".png") {
            assert_eq!(Some(bytes), trees[0].get(name), "{name}");
        }
    }
    let csv = String::from_utf8(trees[0]["augment.csv"].clone()).unwrap();
    assert!(csv.starts_with("file_name,source_id,noise,noise_params,omega\n"), "{csv}");
    assert!(csv.contains("img_00__gaussian_mild.png,img_00,gaussian_mild,\"{\"\"sigma_px\"\":"), "{csv}");
}
