//! `sample_data/` is what `corridor synth` makes from the parameters in its `synth.json`:
//! regenerate a few images and check they are byte-identical, and check the set's shape.

use corridor_synth::write::{encode, item};
use corridor_synth::{SynthParams, unreliable_indices};
use std::path::PathBuf;

mod common;

fn sample_data() -> PathBuf {
    common::checkout().join("sample_data")
}

#[test]
fn a_few_sample_images_regenerate_byte_identically() {
    let manifest = corridor_schema::truth::read_synth_manifest(&sample_data().join("synth.json")).unwrap();
    let p = SynthParams::from_manifest(&manifest);
    let unreliable = unreliable_indices(&p);
    let first_unreliable = *unreliable.iter().next().unwrap();
    for i in [0, 1, first_unreliable, p.count - 1] {
        let it = item(&p, i, !unreliable.contains(&i)).unwrap();
        let bytes = encode(&it.image, p.format, p.jpeg_quality).unwrap();
        let committed = std::fs::read(sample_data().join(&it.name)).unwrap();
        assert!(
            bytes == committed,
            "{} differs from what synth makes now: regenerate sample_data/ as its README says",
            it.name
        );
    }
}

#[test]
fn sample_data_is_a_complete_synth_run_within_the_size_budget() {
    let dir = sample_data();
    let journal = corridor_schema::read_journal(&dir.join("annotations.jsonl")).unwrap();
    assert!(journal.errors.is_empty(), "{:?}", journal.errors);
    let truth = corridor_schema::truth::read_truth(&dir.join("truth.csv")).unwrap();
    assert!(journal.records.len() >= 240);
    assert_eq!(truth.len(), journal.records.len());
    let unreliable = truth.iter().filter(|r| !r.reliable).count() as f64 / truth.len() as f64;
    assert!((0.08..=0.12).contains(&unreliable), "{unreliable}");
    let mut bytes = 0;
    for (_, r) in &journal.records {
        let path = dir.join(&r.image);
        assert_eq!(r.sha256, corridor_schema::image_io::sha256_file(&path).unwrap(), "{}", r.image);
        bytes += std::fs::metadata(&path).unwrap().len();
    }
    for f in ["annotations.jsonl", "truth.csv", "judgments.csv", "synth.json", "README.md"] {
        bytes += std::fs::metadata(dir.join(f)).unwrap().len();
    }
    assert!(bytes <= 15_000_000, "sample_data/ is {bytes} bytes, over the 15 MB budget");
    let judged = corridor_schema::judgment::read_judgments(&dir.join("judgments.csv")).unwrap();
    assert_eq!(judged.len(), 3 * truth.iter().filter(|r| !r.reliable).count());
}
