//! Property tests of every reader (issue 17): arbitrary bytes, and valid files with random byte
//! edits, never panic a reader and never make it accept a record that violates its schema.
//!
//! CI runs proptest's default budget (256 cases per property). The long run of the README:
//! `PROPTEST_CASES=1000000 cargo test --release -p corridor-schema --test readers_prop`.

use corridor_schema::dataset::{read_augment, read_manifest, read_metadata};
use corridor_schema::image_io::{MAX_PIXELS, decode_rgb};
use corridor_schema::judgment::read_judgments;
use corridor_schema::labels::read_labels;
use corridor_schema::{SCHEMA_VERSION, Split, Status};
use proptest::prelude::*;
use std::path::Path;

const JOURNAL: &str = concat!(
    r#"{"schema_version":1,"image":"images/a.png","sha256":"ab","width":640,"height":480,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"annotated","vp":[320.5,200.0],"median":[300.0,480.0]}"#,
    "\n",
    r#"{"schema_version":1,"image":"images/b.png","sha256":"","width":640,"height":480,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"annotated","segments":{"left":[[0,400,200,250]],"right":[[640,420,420,250]]},"intrinsics":{"fx":500,"fy":500,"cx":320,"cy":240}}"#,
    "\n",
    r#"{"schema_version":1,"image":"images/c.png","sha256":"","width":64,"height":48,"annotator":"bob","time":"2026-01-01T00:00:00Z","status":"unreliable"}"#,
    "\n"
);
const JUDGMENTS: &str = "image,annotator,pass,choice,reaction_ms,block_seed,time\n\
images/c.png,ann,1,left,500,7,2026-01-01T00:00:00Z\nimages/c.png,ann,3,unsure,900,8,2026-01-01T00:00:00Z\n";
const LABELS: &str = "image,x_v,y_v,theta_v,rho,omega,profile,form\n\
images/a.png,0.01,-0.002,0.3,0.004,0.8,paper,pinv\nimages/b.png,-0.02,0.001,-0.1,0.004,-0.5,paper,pinv\n";
const METADATA: &str = "file_name,omega,source_id,noise,noise_params,split,fold\n\
images/a__clean.png,0.8,a,clean,{},train,1\nimages/a__motion.png,0.8,a,motion,\"{\"\"length_px\"\":9.5}\",train,1\n\
images/c__clean.png,,c,clean,{},unreliable,\n";
const AUGMENT: &str = "file_name,source_id,noise,noise_params,omega\n\
a__jpeg.png,a,jpeg,\"{\"\"quality\"\":12}\",0.8\n";
const MANIFEST: &str = r#"{"schema_version":1,"seed":3,"profile":"paper","tool_version":"0.1.0","counts":{"train":{"clean":1}},"files":{"metadata.csv":"ab"}}"#;

/// A valid file with `edits` random byte edits (replace, insert, delete), positions and bytes
/// drawn from `seeds`.
fn mutate(base: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(pos, byte, kind) in edits {
        let i = if b.is_empty() { 0 } else { pos % (b.len() + 1) };
        match kind % 3 {
            0 if i < b.len() => b[i] = byte,
            1 => b.insert(i, byte),
            _ if i < b.len() => {
                b.remove(i);
            }
            _ => b.push(byte),
        }
    }
    b
}

/// Bytes that are either arbitrary or a mutated copy of `base` (the latter reach the
/// per-record checks far more often).
fn input(base: &'static str) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..400),
        prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..6)
            .prop_map(move |e| mutate(base.as_bytes(), &e)),
        // Printable edits: digits, signs, quotes and separators make plausible but wrong records.
        prop::collection::vec(
            (any::<usize>(), prop::sample::select(b"0123456789-+.eE,\"{}[]:naNinf \n".to_vec()), any::<u8>()),
            1..6
        )
        .prop_map(move |e| mutate(base.as_bytes(), &e)),
    ]
}

fn file(bytes: &[u8], name: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

proptest! {
    #[test]
    fn journal_records_accepted_are_valid(bytes in input(JOURNAL)) {
        let j = corridor_schema::annotation::parse_journal(Path::new("annotations.jsonl"), &bytes);
        for (line, r) in &j.records {
            prop_assert!(*line >= 1);
            prop_assert_eq!(r.schema_version, SCHEMA_VERSION);
            prop_assert!(r.width > 0 && r.height > 0 && !r.image.is_empty());
            let mut coords: Vec<f64> = r.vp.iter().chain(&r.median).flatten().copied().collect();
            if let Some(s) = &r.segments {
                coords.extend(s.left.iter().chain(&s.right).chain(&s.ceiling).flatten());
            }
            if let Some(k) = &r.intrinsics {
                coords.extend([k.fx, k.fy, k.cx, k.cy]);
            }
            prop_assert!(coords.iter().all(|c| c.is_finite()), "{:?}", r);
            if r.status == Status::Annotated {
                prop_assert!(r.marks().is_ok());
            }
        }
        // Every line is either a record or an error naming it.
        let lines = bytes.split(|&b| b == b'\n').filter(|l| std::str::from_utf8(l).map_or(true, |s| !s.trim().is_empty())).count();
        prop_assert_eq!(j.records.len() + j.errors.len(), lines);
    }

    #[test]
    fn judgment_rows_accepted_have_a_pass_in_1_to_3(bytes in input(JUDGMENTS)) {
        let (_d, path) = file(&bytes, "judgments.csv");
        if let Ok(rows) = read_judgments(&path) {
            prop_assert!(rows.iter().all(|r| (1..=3).contains(&r.pass)));
        }
    }

    #[test]
    fn label_rows_accepted_are_finite(bytes in input(LABELS)) {
        let (_d, path) = file(&bytes, "labels.csv");
        if let Ok(rows) = read_labels(&path) {
            prop_assert!(rows.iter().all(|r| [r.x_v, r.y_v, r.theta_v, r.rho, r.omega].iter().all(|v| v.is_finite())));
        }
    }

    #[test]
    fn metadata_rows_accepted_have_finite_omega_and_json_params(bytes in input(METADATA)) {
        let (_d, path) = file(&bytes, "metadata.csv");
        if let Ok(rows) = read_metadata(&path) {
            for r in rows {
                if r.split != Split::Unreliable {
                    prop_assert!(r.omega.is_some_and(f64::is_finite), "{:?}", r);
                }
                prop_assert!(serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&r.noise_params).is_ok());
            }
        }
    }

    #[test]
    fn augment_rows_accepted_are_valid(bytes in input(AUGMENT)) {
        let (_d, path) = file(&bytes, "augment.csv");
        if let Ok(rows) = read_augment(&path) {
            for r in rows {
                prop_assert!(r.omega.is_finite());
                prop_assert!(serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&r.noise_params).is_ok());
            }
        }
    }

    #[test]
    fn manifests_accepted_carry_this_schema_version(bytes in input(MANIFEST)) {
        let (_d, path) = file(&bytes, "dataset.json");
        if let Ok(m) = read_manifest(&path) {
            prop_assert_eq!(m.schema_version, SCHEMA_VERSION);
        }
    }

    #[test]
    fn image_headers_never_panic_and_never_pass_the_pixel_cap(bytes in image_input()) {
        if let Ok(img) = decode_rgb(Path::new("x.img"), &bytes) {
            prop_assert!(u64::from(img.width()) * u64::from(img.height()) <= MAX_PIXELS);
            prop_assert!(img.width() > 0 && img.height() > 0);
        }
    }
}

/// Arbitrary bytes, or a small valid PNG / JPEG with random edits (header fields included).
fn image_input() -> impl Strategy<Value = Vec<u8>> {
    let png = encoded(image::ImageFormat::Png);
    let jpg = encoded(image::ImageFormat::Jpeg);
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..300),
        prop::collection::vec((0usize..64, any::<u8>(), any::<u8>()), 1..4).prop_map(move |e| mutate(&png, &e)),
        prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..4).prop_map(move |e| mutate(&jpg, &e)),
    ]
}

fn encoded(format: image::ImageFormat) -> Vec<u8> {
    let img = image::RgbImage::from_fn(12, 9, |x, y| image::Rgb([(x * 20) as u8, (y * 25) as u8, 77]));
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), format).unwrap();
    bytes
}
