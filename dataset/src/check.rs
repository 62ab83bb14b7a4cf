//! `check`: is a dataset folder exactly what its `dataset.json` says, and leak-free?
//!
//! Re-hashes every file, validates `metadata.csv` against the schema, and checks the split
//! invariants `build` guarantees: no source in two splits, every clean test image with all four
//! noises, unreliable rows clean and without ω, counts equal to the manifest's.
//!
//! A dataset built with the paper's protocol (`split_protocol: paper` in dataset.json) spans
//! sources across splits on purpose: there the cross-split sources are counted and reported as
//! expected, not as problems, and the test-set rule reads "a clean test image has all four noises
//! in the dataset, every noisy copy but its one pool copy in test". A grouped dataset (or one
//! whose manifest predates the field) that spans a source still fails.

use corridor_schema::dataset::{read_manifest, read_metadata};
use corridor_schema::image_io::sha256_file;
use corridor_schema::{Noise, Split, SplitProtocol};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// What `check` found. An empty `problems` means the dataset is intact.
#[derive(Debug, Default)]
pub struct CheckReport {
    pub problems: Vec<String>,
    pub files_hashed: usize,
    pub rows: usize,
    /// The protocol dataset.json records (grouped when it says nothing).
    pub protocol: SplitProtocol,
    /// Sources with images in more than one split (always 0 in an intact grouped dataset).
    pub cross_split_sources: usize,
    /// Test images whose source also has an image in train or val: the leak, counted.
    pub test_images_with_twin_in_training: usize,
    pub test_images: usize,
}

impl CheckReport {
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// What `check` says about the split beyond ok / problems: under the paper's protocol the
    /// leak is expected and stated with its size; `None` for a grouped dataset.
    pub fn protocol_note(&self) -> Option<String> {
        (self.protocol == SplitProtocol::Paper).then(|| {
            format!(
                "split protocol `paper` (dataset.json): {} sources span two splits and {} of {} test images have a \
                 twin of their source in train or val — expected: the paper's image-level random split leaks by \
                 design (build with --split grouped for a leak-free test set)",
                self.cross_split_sources, self.test_images_with_twin_in_training, self.test_images
            )
        })
    }
}

/// `images/NAME` with NAME a plain file name: what every build writes.
fn flat_in_images(file_name: &str) -> bool {
    file_name
        .strip_prefix("images/")
        .is_some_and(|name| !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\']))
}

/// Where `dir` has no dataset.json, what it is instead, as `DIR: …`: `train` and `eval` take a
/// dataset, and the folder a user hands them by mistake is most often the source folder it was
/// built from (or a run folder, with `eval`'s arguments swapped). `None` where it has one.
pub fn not_a_dataset(dir: &Path) -> Option<String> {
    if dir.join("dataset.json").is_file() {
        return None;
    }
    let what = if !dir.exists() {
        "no such dataset folder".to_string()
    } else if dir.is_file() {
        "a file, not a dataset folder (the folder `corridor build --out` writes)".to_string()
    } else if dir.join("annotations.jsonl").is_file() {
        format!(
            "a source folder (images and annotations.jsonl), not a dataset: `corridor build {} --out DATASET` \
             makes one of it",
            dir.display()
        )
    } else if dir.join("config.json").is_file() && dir.join("best.bpk").is_file() {
        "a run folder (`corridor train`'s output), not a dataset".to_string()
    } else {
        "no dataset.json in it: not a dataset (the folder `corridor build --out` writes)".to_string()
    };
    Some(format!("{}: {what}", dir.display()))
}

/// Check the dataset at `dir`. Runs on the current rayon pool (hashing is parallel).
pub fn check(dir: &Path) -> CheckReport {
    check_with(dir, true)
}

/// [`check`], optionally without hashing the images (`corridor train --no-verify` on huge sets):
/// metadata.csv and judgments.csv are still hashed, every image must exist and be non-empty, and
/// every split invariant is checked.
pub fn check_with(dir: &Path, hash_images: bool) -> CheckReport {
    use rayon::prelude::*;
    let mut report = CheckReport::default();
    let manifest_path = dir.join("dataset.json");
    if let Some(what) = not_a_dataset(dir) {
        report.problems.push(what);
        return report;
    }
    let manifest = match read_manifest(&manifest_path) {
        Ok(m) => m,
        Err(e) => {
            report.problems.push(e.to_string());
            return report;
        }
    };
    // Files: every listed file present with its hash, nothing unlisted.
    let listed: Vec<(&String, &String)> = manifest.files.iter().collect();
    let hashed: Vec<Option<String>> = listed
        .par_iter()
        .map(|(rel, want)| match sha256_file_unless(hash_images || !rel.starts_with("images/"), &dir.join(rel)) {
            Ok(None) => None,
            Ok(Some(got)) if &got == *want => None,
            Ok(Some(got)) => Some(format!("{rel}: sha256 {got} does not match dataset.json ({want})")),
            Err(e) => Some(format!("{rel}: listed in dataset.json but unreadable: {e}")),
        })
        .collect();
    report.files_hashed = listed.len();
    report.problems.extend(hashed.into_iter().flatten());
    let mut on_disk = Vec::new();
    walk(dir, dir, &mut on_disk);
    for rel in on_disk {
        if rel != "dataset.json" && !manifest.files.contains_key(&rel) {
            report.problems.push(format!("{rel}: not listed in dataset.json"));
        }
    }
    if !manifest.files.contains_key("metadata.csv") {
        report.problems.push("dataset.json: metadata.csv is not listed".into());
    }
    // Metadata: schema, one row per image file, split invariants.
    let meta_path = dir.join("metadata.csv");
    let rows = match read_metadata(&meta_path) {
        Ok(r) => r,
        Err(e) => {
            report.problems.push(e.to_string());
            return report;
        }
    };
    report.rows = rows.len();
    let at = |i: usize| format!("{}:{}", meta_path.display(), i + 2);
    let mut names = BTreeSet::new();
    let protocol = manifest.split_protocol;
    report.protocol = protocol;
    let mut split_of: BTreeMap<&str, (Split, usize)> = BTreeMap::new();
    // Per source: every (noise, split) it has, for the test-set and leak rules below.
    let mut copies: BTreeMap<&str, Vec<(Noise, Split)>> = BTreeMap::new();
    let mut counts: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for (i, r) in rows.iter().enumerate() {
        if !names.insert(r.file_name.as_str()) {
            report.problems.push(format!("{}: `{}` appears twice", at(i), r.file_name));
        }
        // A dataset is one self-contained folder (DESIGN §4: its images in images/): a row that
        // reaches outside it would read whatever lies there, hashes re-made or not.
        if !flat_in_images(&r.file_name) {
            report.problems.push(format!(
                "{}: `{}` is not a file directly in images/ (no `..`, no absolute path, no subfolder)",
                at(i),
                r.file_name
            ));
        }
        if !manifest.files.contains_key(&r.file_name) {
            report.problems.push(format!("{}: `{}` is not listed in dataset.json", at(i), r.file_name));
        }
        match split_of.get(r.source_id.as_str()) {
            // The paper's protocol spans sources over train / val / test by design, but an
            // unreliable source is never split (it has one clean image and no ω).
            Some(&(s, first))
                if s != r.split
                    && (protocol == SplitProtocol::Grouped
                        || s == Split::Unreliable
                        || r.split == Split::Unreliable) =>
            {
                report.problems.push(format!(
                    "{}: source `{}` is in split {} here and in split {s} at line {} (a leak{})",
                    at(i),
                    r.source_id,
                    r.split,
                    first + 2,
                    if protocol == SplitProtocol::Grouped { "; dataset.json says split_protocol grouped" } else { "" }
                ))
            }
            Some(_) => {}
            None => {
                split_of.insert(&r.source_id, (r.split, i));
            }
        }
        if (r.noise == Noise::Clean) != (r.noise_params == "{}") {
            report.problems.push(format!("{}: noise {} with noise_params {}", at(i), r.noise, r.noise_params));
        }
        if r.split == Split::Unreliable && (r.omega.is_some() || r.noise != Noise::Clean) {
            report.problems.push(format!("{}: unreliable rows are clean and have no omega", at(i)));
        }
        copies.entry(&r.source_id).or_default().push((r.noise, r.split));
        *counts.entry(r.split.to_string()).or_default().entry(r.noise.to_string()).or_default() += 1;
    }
    for (id, (_, first)) in &split_of {
        let have = &copies[id];
        let clean_in_test = have.contains(&(Noise::Clean, Split::Test));
        // Every clean test image has all four noises: in test under the grouped protocol (its
        // source sits in one split, checked above); under the paper's, all but the one pool copy
        // (drawn on its own, maybe into train) are in test.
        let missing: Vec<Noise> = Noise::NOISY.into_iter().filter(|n| !have.iter().any(|c| c.0 == *n)).collect();
        if clean_in_test {
            for n in missing {
                report.problems.push(format!("{}: test source `{id}` has no {n} copy", at(*first)));
            }
            let outside = have.iter().filter(|(n, s)| *n != Noise::Clean && *s != Split::Test).count();
            if protocol == SplitProtocol::Paper && outside > 1 {
                report.problems.push(format!(
                    "{}: test source `{id}` has {outside} noisy copies outside test (the paper protocol puts all \
                     but its one pool copy in test)",
                    at(*first)
                ));
            }
        }
        let splits: BTreeSet<Split> = have.iter().map(|c| c.1).collect();
        if splits.len() > 1 {
            report.cross_split_sources += 1;
        }
        let in_test = have.iter().filter(|c| c.1 == Split::Test).count();
        report.test_images += in_test;
        if splits.contains(&Split::Train) || splits.contains(&Split::Val) {
            report.test_images_with_twin_in_training += in_test;
        }
    }
    if counts != manifest.counts {
        report.problems.push(format!(
            "{}: counts {:?} differ from metadata.csv's {:?}",
            manifest_path.display(),
            manifest.counts,
            counts
        ));
    }
    report
}

/// Every file under `dir`, as `/`-separated paths relative to `root`.
/// The sha256 of `path` when `hash`, else only a check that it is a non-empty file.
fn sha256_file_unless(hash: bool, path: &Path) -> Result<Option<String>, String> {
    if hash {
        return sha256_file(path).map(Some).map_err(|e| e.to_string());
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() && m.len() > 0 => Ok(None),
        Ok(_) => Err(format!("{}: empty or not a file", path.display())),
        Err(e) => Err(format!("{}: {e}", path.display())),
    }
}

fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(root, &p, out);
        } else if let Ok(rel) = p.strip_prefix(root) {
            out.push(rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/"));
        }
    }
}
