//! Cross-validation views (paper §II-C, `corridor cv`): from a dataset built with K folds, the
//! dataset in which fold k plays the test split — a folder `corridor train` and `corridor eval`
//! read like any other (and `corridor check` passes), its images hard-linked to the built ones.
//!
//! Fold k of the view:
//! - **test**: every image of fold k — its clean images and every noisy copy (the cv build gives
//!   each source all four noises, so each noise has a full held-out set, as in the test split);
//! - **train / val**: the *pool* images of the other folds — the clean image and the one seeded
//!   noise of each source ([`corridor_augment::seed::choose_noise`], what a plain build trains
//!   on) — with val a share of them picked as the build picks it: by source, ω-stratified
//!   ([`crate::split::assign`]) under the grouped protocol, image by image
//!   ([`crate::split::assign_images`]) under the paper's;
//! - left out: the other noisy copies of training sources, the unreliable split, and any row
//!   without a fold (a test split the build held out before the folds).
//!
//! Under the grouped protocol the folds partition the sources, so no held-out source is trained
//! on; under the paper's they partition the pool images, so a held-out image's twin usually is.

use crate::split::{SplitConfig, assign, assign_images};
use anyhow::{Context, Result, bail};
use corridor_augment::seed::choose_noise;
use corridor_schema::io::csv_bytes;
use corridor_schema::{DatasetManifest, MetadataRow, Noise, Split, SplitProtocol};
use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

/// Is `row` one of the images a plain build trains on (clean, or its source's seeded noise)?
pub fn is_pool(row: &MetadataRow, seed: u64) -> bool {
    row.noise == Noise::Clean || row.noise == choose_noise(seed, &row.source_id)
}

/// The number of folds of a built dataset (max `fold` + 1), or an error naming the file when it
/// has none.
pub fn fold_count(rows: &[MetadataRow], metadata: &Path) -> Result<u32> {
    match rows.iter().filter_map(|r| r.fold).max() {
        Some(k) => Ok(k + 1),
        None => bail!("{}: no `fold` column values (build with --folds K)", metadata.display()),
    }
}

/// The rows of fold `k`'s view, in the input's order. `val_share` of the training pool goes to
/// val (by source under the grouped protocol, by image under the paper's), seeded by `seed`.
pub fn fold_rows(rows: &[MetadataRow], k: u32, protocol: SplitProtocol, seed: u64, val_share: f64) -> Vec<MetadataRow> {
    let training = |r: &MetadataRow| r.fold.is_some_and(|f| f != k) && r.split != Split::Unreliable && is_pool(r, seed);
    let val_cfg = SplitConfig { seed, test_share: 0.0, val_share, folds: None, protocol };
    let val: BTreeMap<String, Split> = match protocol {
        SplitProtocol::Grouped => {
            let mut sources: BTreeMap<&str, f64> = BTreeMap::new();
            for r in rows.iter().filter(|r| training(r)) {
                sources.insert(&r.source_id, r.omega.unwrap_or(0.0));
            }
            let sources: Vec<(String, f64)> = sources.into_iter().map(|(s, w)| (s.to_string(), w)).collect();
            assign(&sources, &val_cfg).into_iter().map(|(id, a)| (id, a.split)).collect()
        }
        SplitProtocol::Paper => {
            let files: Vec<String> = rows.iter().filter(|r| training(r)).map(|r| r.file_name.clone()).collect();
            assign_images(&files, &val_cfg).into_iter().map(|(f, a)| (f, a.split)).collect()
        }
    };
    rows.iter()
        .filter_map(|r| {
            let split = if r.split == Split::Unreliable {
                return None;
            } else if r.fold == Some(k) {
                Split::Test
            } else if training(r) {
                let key = if protocol == SplitProtocol::Grouped { &r.source_id } else { &r.file_name };
                val.get(key).copied().unwrap_or(Split::Train)
            } else {
                return None;
            };
            Some(MetadataRow { split, ..r.clone() })
        })
        .collect()
}

/// Write fold `k`'s view of the dataset at `dataset` into `out` (created through a temporary
/// sibling and renamed, so `out` is complete or absent). Images are hard-linked (copied where
/// the file system refuses links); dataset.json lists exactly the view's files with the built
/// dataset's checksums. Returns the view's rows.
pub fn write_fold_view(dataset: &Path, out: &Path, k: u32, val_share: f64) -> Result<Vec<MetadataRow>> {
    let meta_path = dataset.join("metadata.csv");
    let manifest: DatasetManifest = corridor_schema::dataset::read_manifest(&dataset.join("dataset.json"))?;
    let rows = corridor_schema::dataset::read_metadata(&meta_path)?;
    let k_all = fold_count(&rows, &meta_path)?;
    if k >= k_all {
        bail!("{}: fold {k} asked for, the dataset has folds 0..{}", meta_path.display(), k_all - 1);
    }
    let view = fold_rows(&rows, k, manifest.split_protocol, manifest.seed, val_share);
    let tmp = crate::build::temp_dir_for(out);
    if tmp.exists() {
        fs::remove_dir_all(&tmp).with_context(|| format!("removing stale {}", tmp.display()))?;
    }
    fs::create_dir_all(tmp.join("images")).with_context(|| format!("creating {}", tmp.display()))?;
    let mut files = BTreeMap::new();
    let mut counts: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for r in &view {
        let (src, dst) = (dataset.join(&r.file_name), tmp.join(&r.file_name));
        if let Some(parent) = dst.parent() {
            fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        if fs::hard_link(&src, &dst).is_err() {
            fs::copy(&src, &dst).with_context(|| format!("copying {} to {}", src.display(), dst.display()))?;
        }
        let sha = manifest
            .files
            .get(&r.file_name)
            .with_context(|| format!("{}: `{}` is not listed in dataset.json", meta_path.display(), r.file_name))?;
        files.insert(r.file_name.clone(), sha.clone());
        *counts.entry(r.split.to_string()).or_default().entry(r.noise.to_string()).or_default() += 1;
    }
    let meta_bytes = csv_bytes(&view)?;
    corridor_schema::io::write_atomic(&tmp.join("metadata.csv"), &meta_bytes)?;
    files.insert("metadata.csv".into(), corridor_schema::image_io::sha256_hex(&meta_bytes));
    let m = DatasetManifest { counts, files, ..manifest };
    let mut json = serde_json::to_vec_pretty(&m)?;
    json.push(b'\n');
    corridor_schema::io::write_atomic(&tmp.join("dataset.json"), &json)?;
    if out.exists() {
        fs::remove_dir_all(out).with_context(|| format!("removing the old view {}", out.display()))?;
    }
    fs::rename(&tmp, out).with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
    Ok(view)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 30 sources, each with all five images, folds as a grouped cv build assigns them (by
    /// source); plus one unreliable image and one source with no fold (a held-out test split).
    fn grouped_rows() -> Vec<MetadataRow> {
        let mut rows = Vec::new();
        for i in 0..30u32 {
            for noise in Noise::ALL {
                rows.push(MetadataRow {
                    file_name: format!("images/s{i:02}__{noise}.png"),
                    omega: Some(f64::from(i) / 10.0 - 1.5),
                    source_id: format!("s{i:02}"),
                    noise,
                    noise_params: if noise == Noise::Clean { "{}".into() } else { r#"{"x":1}"#.into() },
                    split: Split::Train,
                    fold: Some(i % 3),
                });
            }
        }
        rows.push(MetadataRow {
            file_name: "images/u__clean.png".into(),
            omega: None,
            source_id: "u".into(),
            noise: Noise::Clean,
            noise_params: "{}".into(),
            split: Split::Unreliable,
            fold: None,
        });
        rows.push(MetadataRow { fold: None, split: Split::Test, ..rows[0].clone() });
        rows.last_mut().unwrap().file_name = "images/t__clean.png".into();
        rows.last_mut().unwrap().source_id = "t".into();
        rows
    }

    #[test]
    fn grouped_views_hold_each_source_out_once_and_train_on_the_pool() {
        let rows = grouped_rows();
        let seed = 5;
        let mut held_out: BTreeMap<String, u32> = BTreeMap::new();
        for k in 0..3 {
            let v = fold_rows(&rows, k, SplitProtocol::Grouped, seed, 0.2);
            let test: Vec<&MetadataRow> = v.iter().filter(|r| r.split == Split::Test).collect();
            // 10 sources × all five images.
            assert_eq!(test.len(), 50);
            for r in &test {
                assert_eq!(r.fold, Some(k));
                if r.noise == Noise::Clean {
                    *held_out.entry(r.source_id.clone()).or_default() += 1;
                }
            }
            // Training: the other 20 sources, clean + their one seeded noise each; val 20 % of
            // them (4 sources, 8 images), whole sources.
            let train: Vec<&MetadataRow> = v.iter().filter(|r| r.split != Split::Test).collect();
            assert_eq!(train.len(), 40);
            assert!(train.iter().all(|r| r.fold != Some(k) && is_pool(r, seed)));
            let val_sources: std::collections::BTreeSet<&str> =
                train.iter().filter(|r| r.split == Split::Val).map(|r| r.source_id.as_str()).collect();
            assert_eq!(val_sources.len(), 4);
            for r in &train {
                assert_eq!(r.split == Split::Val, val_sources.contains(r.source_id.as_str()), "{}", r.file_name);
            }
            // No source on both sides; the unreliable image and the fold-less source are left out.
            assert!(test.iter().all(|t| train.iter().all(|r| r.source_id != t.source_id)));
            assert!(v.iter().all(|r| r.source_id != "u" && r.source_id != "t"));
        }
        assert_eq!(held_out.len(), 30);
        assert!(held_out.values().all(|&n| n == 1));
    }

    /// Paper protocol: folds per pool image (clean and seeded noise drawn apart), the extra noisy
    /// copies following their clean image. Held out in one fold, the twin trains in another.
    #[test]
    fn paper_views_partition_the_pool_and_let_twins_train() {
        let seed = 9;
        let mut rows = grouped_rows();
        rows.retain(|r| r.fold.is_some());
        let pool: Vec<String> = rows.iter().filter(|r| is_pool(r, seed)).map(|r| r.file_name.clone()).collect();
        let a = assign_images(
            &pool,
            &SplitConfig { seed, test_share: 0.0, val_share: 0.0, folds: Some(3), protocol: SplitProtocol::Paper },
        );
        let clean_fold: BTreeMap<String, u32> = rows
            .iter()
            .filter(|r| r.noise == Noise::Clean)
            .map(|r| (r.source_id.clone(), a[&r.file_name].fold.unwrap()))
            .collect();
        for r in &mut rows {
            r.fold = Some(a.get(&r.file_name).map_or(clean_fold[&r.source_id], |x| x.fold.unwrap()));
        }
        let mut times_held_out: BTreeMap<String, u32> = BTreeMap::new();
        let mut twin_in_train = 0;
        for k in 0..3 {
            let v = fold_rows(&rows, k, SplitProtocol::Paper, seed, 0.1);
            for r in v.iter().filter(|r| r.split == Split::Test && is_pool(r, seed)) {
                *times_held_out.entry(r.file_name.clone()).or_default() += 1;
                twin_in_train += usize::from(v.iter().any(|t| t.split == Split::Train && t.source_id == r.source_id));
            }
            let n_train = v.iter().filter(|r| r.split != Split::Test).count();
            let n_val = v.iter().filter(|r| r.split == Split::Val).count();
            assert_eq!(n_val, (n_train as f64 * 0.1).round() as usize);
        }
        assert_eq!(times_held_out.len(), 60, "every pool image held out once");
        assert!(times_held_out.values().all(|&n| n == 1));
        // Independent folds: a held-out pool image's twin is in another fold 2/3 of the time.
        assert!(twin_in_train >= 25, "{twin_in_train} of 60 held-out images have a twin in train");
    }
}
