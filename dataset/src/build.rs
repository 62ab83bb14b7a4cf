//! `build`: a source folder (images/ + annotations.jsonl [+ judgments.csv]) → a finished,
//! verifiable dataset (DESIGN §3, §4): label → split → augment → export.
//!
//! - Label: the journal through the control law ([`corridor_core::label::label_journal`]); images marked
//!   `unreliable` go to the `unreliable` split with no ω (their judgments travel along).
//! - Decode + augment: every source is decoded once and written as its clean copy plus the one
//!   noise seeded from (seed, source id) — the paper's protocol for train/val. An unreadable image
//!   is named in the summary and skipped.
//! - Split: the readable reliable sources, by source image, stratified by ω ([`crate::split`]);
//!   or, with the paper's protocol, every written image (clean + its seeded noise) on its own
//!   ([`crate::split::assign_images`]). Sources whose clean image is in test are decoded again
//!   for the other three noises, which follow the clean image's split, so the test split holds
//!   the clean image + all four noises of each test source (a full test set per noise).
//! - Export: flat `images/<source>__<noise>.png` (PNG, fast settings), `metadata.csv`
//!   (Hugging Face `imagefolder`: `file_name` first), `dataset.json` (counts + sha256 of every
//!   file). Everything is written into `DATASET.tmp-<pid>` and renamed at the end, so a crash or
//!   Ctrl-C never leaves a half dataset under the final name.
//!
//! Every output is a pure function of (source, seed, options): any `--threads` gives the same bytes.

use crate::split::{Assignment, SplitConfig, assign, assign_images};
use anyhow::{Context, Result, bail};
use corridor_augment::pipeline::{augment_noises, file_stem_of, output_name, source_id_of};
use corridor_augment::seed::choose_noise;
use corridor_augment::{NoiseConfig, NoiseParams, encode_png_fast};
use corridor_core::control::LabelProfile;
use corridor_core::label::label_journal;
use corridor_schema::image_io::{load_rgb, sha256_hex};
use corridor_schema::{DatasetManifest, Intrinsics, MetadataRow, Noise, SCHEMA_VERSION, Split, SplitProtocol, Status};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Everything `corridor build` can be told.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    pub profile: LabelProfile,
    pub intrinsics: Option<Intrinsics>,
    pub split: SplitConfig,
    pub noise: NoiseConfig,
    /// Replace an existing dataset at the output path.
    pub force: bool,
    /// Draw progress bars on stderr.
    pub progress: bool,
    /// Give every reliable source all four noises, not only the test sources (`corridor cv`:
    /// each fold is held out once, so each needs a full test set per noise).
    pub all_noises: bool,
}

/// What a build produced and what it left out.
#[derive(Debug, Default)]
pub struct BuildSummary {
    pub out: PathBuf,
    /// split → noise → images.
    pub counts: BTreeMap<Split, BTreeMap<Noise, usize>>,
    /// (image path relative to the source folder, reason), sorted by image.
    pub skipped: Vec<(String, String)>,
    /// Journal lines that could not be read or labeled, as `FILE:LINE: problem`.
    pub journal_errors: Vec<String>,
    pub judgments_copied: bool,
    pub files: usize,
    pub bytes: u64,
}

/// One source image and where it goes.
#[derive(Debug, Clone)]
struct Source {
    image: String,
    id: String,
    omega: Option<f64>,
    /// Size the journal recorded (the labels' pixel coordinates refer to it).
    size: (u32, u32),
    assignment: Assignment,
}

/// The files of one source, ready to be written.
struct Written {
    rows: Vec<(MetadataRow, String, u64)>,
}

fn bar(show: bool, len: u64, what: &str) -> ProgressBar {
    let b = if show { ProgressBar::new(len) } else { ProgressBar::hidden() };
    let tpl = format!("{what:<10} {{bar:40}} {{pos}}/{{len}} [{{elapsed_precise}} < {{eta}}]");
    b.set_style(ProgressStyle::with_template(&tpl).unwrap_or_else(|_| ProgressStyle::default_bar()));
    b
}

/// The temporary build folder next to `out`.
pub fn temp_dir_for(out: &Path) -> PathBuf {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "dataset".into());
    out.with_file_name(format!("{name}.tmp-{}", std::process::id()))
}

/// Build the dataset of `source` into `out`. Runs on the current rayon pool.
pub fn build(source: &Path, out: &Path, opts: &BuildOptions) -> Result<BuildSummary> {
    opts.split.validate().map_err(anyhow::Error::msg)?;
    opts.noise.validate().map_err(anyhow::Error::msg)?;
    if out.exists() && !opts.force {
        bail!("{} already exists; pass --force to replace it", out.display());
    }
    let journal_path = source.join("annotations.jsonl");
    if !journal_path.is_file() {
        bail!(
            "{}: no annotation journal (a source folder holds images/ and annotations.jsonl)",
            journal_path.display()
        );
    }
    let mut summary = BuildSummary { out: out.to_path_buf(), ..Default::default() };

    // 1. Label.
    let label_bar = bar(opts.progress, 1, "label");
    let outcome = label_journal(&journal_path, &opts.profile, opts.intrinsics)?;
    let journal = corridor_schema::read_journal(&journal_path)?;
    label_bar.finish_and_clear();
    summary.journal_errors = outcome.errors.iter().map(|e| e.to_string()).collect();
    let mut sizes: BTreeMap<&str, (u32, u32)> = BTreeMap::new();
    let mut unreliable: BTreeSet<&str> = BTreeSet::new();
    for (_, r) in journal.latest().into_values() {
        sizes.insert(&r.image, (r.width, r.height));
        if r.status == Status::Unreliable {
            unreliable.insert(&r.image);
        }
    }
    let mut sources: Vec<Source> = Vec::new();
    let mut by_id: BTreeMap<String, String> = BTreeMap::new();
    let unassigned = Assignment { split: Split::Train, fold: None };
    let labeled: BTreeSet<&str> = outcome.rows.iter().map(|r| r.image.as_str()).collect();
    let candidates = outcome
        .rows
        .iter()
        .map(|r| (r.image.as_str(), Some(r.omega)))
        .chain(unreliable.iter().filter(|i| !labeled.contains(*i)).map(|i| (*i, None)));
    for (image, omega) in candidates {
        let id = source_id_of(image);
        if let Some(prev) = by_id.insert(file_stem_of(&id), image.to_string()) {
            summary.skipped.push((image.to_string(), format!("same source id `{id}` as `{prev}`")));
            continue;
        }
        let split = if omega.is_some() { unassigned } else { Assignment { split: Split::Unreliable, fold: None } };
        // (Reliable sources are assigned after decoding, below.)
        let size = sizes.get(image).copied().unwrap_or((0, 0));
        sources.push(Source { image: image.to_string(), id, omega, size, assignment: split });
    }

    // 2. Decode every source once; write its clean copy and, for a reliable source, the one seeded
    //    noise it gets whatever its split (train/val keep just that; test adds the other three).
    let tmp = temp_dir_for(out);
    if tmp.exists() {
        fs::remove_dir_all(&tmp).with_context(|| format!("removing stale {}", tmp.display()))?;
    }
    fs::create_dir_all(tmp.join("images")).with_context(|| format!("creating {}", tmp.display()))?;
    let result = (|| -> Result<()> {
        let image_bar = bar(opts.progress, sources.len() as u64, "images");
        let results: Vec<Result<Written, String>> = sources
            .par_iter()
            .map(|s| {
                let noises = if s.omega.is_some() { vec![choose_noise(opts.split.seed, &s.id)] } else { Vec::new() };
                let r = write_copies(source, &tmp, s, &noises, true, opts);
                image_bar.inc(1);
                r
            })
            .collect();
        image_bar.finish_and_clear();
        let mut rows: Vec<(MetadataRow, String, u64)> = Vec::new();
        let mut ok: Vec<&Source> = Vec::new();
        for (s, r) in sources.iter().zip(results) {
            match r {
                Ok(w) => {
                    rows.extend(w.rows);
                    ok.push(s);
                }
                Err(why) => summary.skipped.push((s.image.clone(), why)),
            }
        }

        // 3. Split the readable reliable sources by ω (or, the paper's protocol, each written image
        //    on its own); an unreadable image never takes a test slot.
        let reliable: Vec<(String, f64)> = ok.iter().filter_map(|s| s.omega.map(|w| (s.id.clone(), w))).collect();
        let grouped = opts.split.protocol == SplitProtocol::Grouped;
        let assignment = if grouped {
            assign(&reliable, &opts.split)
        } else {
            let files: Vec<String> =
                rows.iter().filter(|r| r.0.split != Split::Unreliable).map(|r| r.0.file_name.clone()).collect();
            assign_images(&files, &opts.split)
        };
        // Where each source's clean image went: its other noises follow it.
        let mut clean_of: BTreeMap<String, Assignment> = BTreeMap::new();
        for (row, _, _) in &mut rows {
            if let Some(a) = assignment.get(if grouped { &row.source_id } else { &row.file_name }) {
                row.split = a.split;
                row.fold = a.fold;
                if row.noise == Noise::Clean {
                    clean_of.insert(row.source_id.clone(), *a);
                }
            }
        }

        // 4. Test sources (every source with `all_noises`): the other three noises, so each noise
        //    has a full test set.
        let full = |a: &Assignment| opts.all_noises || a.split == Split::Test;
        let test: Vec<&Source> = ok.iter().copied().filter(|s| clean_of.get(&s.id).is_some_and(full)).collect();
        let test_bar = bar(opts.progress, test.len() as u64, "test set");
        let results: Vec<Result<Written, String>> = test
            .par_iter()
            .map(|s| {
                let chosen = choose_noise(opts.split.seed, &s.id);
                let others: Vec<Noise> = Noise::NOISY.into_iter().filter(|n| *n != chosen).collect();
                let s = Source { assignment: clean_of[&s.id], ..(*s).clone() };
                let r = write_copies(source, &tmp, &s, &others, false, opts);
                test_bar.inc(1);
                r
            })
            .collect();
        test_bar.finish_and_clear();
        for r in results {
            // The image decoded a moment ago; failing now means the source changed under us.
            rows.extend(r.map_err(anyhow::Error::msg)?.rows);
        }
        rows.sort_by(|a, b| a.0.file_name.cmp(&b.0.file_name));
        let mut files: BTreeMap<String, String> = BTreeMap::new();
        let mut counts: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
        for (row, sha, len) in &rows {
            files.insert(row.file_name.clone(), sha.clone());
            *summary.counts.entry(row.split).or_default().entry(row.noise).or_default() += 1;
            *counts.entry(row.split.to_string()).or_default().entry(row.noise.to_string()).or_default() += 1;
            summary.bytes += len;
        }
        let metadata: Vec<MetadataRow> = rows.into_iter().map(|r| r.0).collect();
        let meta_bytes = corridor_schema::io::csv_bytes(&metadata)?;
        write_file(&tmp.join("metadata.csv"), &meta_bytes)?;
        files.insert("metadata.csv".into(), sha256_hex(&meta_bytes));
        let judgments = source.join("judgments.csv");
        if judgments.is_file() {
            corridor_schema::judgment::read_judgments(&judgments)?;
            let bytes = fs::read(&judgments).with_context(|| format!("reading {}", judgments.display()))?;
            write_file(&tmp.join("judgments.csv"), &bytes)?;
            files.insert("judgments.csv".into(), sha256_hex(&bytes));
            summary.judgments_copied = true;
        }
        summary.files = files.len();
        let manifest = DatasetManifest {
            schema_version: SCHEMA_VERSION,
            seed: opts.split.seed,
            profile: opts.profile.name.clone(),
            tool_version: corridor_core::TOOL_VERSION.to_string(),
            split_protocol: opts.split.protocol,
            counts,
            files,
        };
        let mut json = serde_json::to_vec_pretty(&manifest)?;
        json.push(b'\n');
        write_file(&tmp.join("dataset.json"), &json)?;
        sync_dir(&tmp.join("images"));
        sync_dir(&tmp);
        Ok(())
    })();
    if let Err(e) = result {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    // 5. Publish: the final name only ever points at a complete dataset.
    if out.exists() {
        let old = out.with_file_name(format!(
            "{}.old-{}",
            out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            std::process::id()
        ));
        fs::rename(out, &old).with_context(|| format!("moving the old {} aside", out.display()))?;
        fs::rename(&tmp, out).with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
        fs::remove_dir_all(&old).with_context(|| format!("removing the old dataset {}", old.display()))?;
    } else {
        fs::rename(&tmp, out).with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
    }
    if let Some(parent) = out.parent() {
        sync_dir(parent);
    }
    summary.skipped.sort();
    Ok(summary)
}

/// Decode one source and write the copies for `noises` (and the clean image when `clean`); the
/// metadata rows with sha256 and size.
fn write_copies(
    source_dir: &Path,
    tmp: &Path,
    s: &Source,
    noises: &[Noise],
    clean: bool,
    opts: &BuildOptions,
) -> Result<Written, String> {
    let img = load_rgb(&source_dir.join(&s.image)).map_err(|e| e.to_string())?;
    if s.size != (0, 0) && img.dimensions() != s.size {
        return Err(format!(
            "image is {}x{} but the journal says {}x{} (its marks would be misplaced)",
            img.width(),
            img.height(),
            s.size.0,
            s.size.1
        ));
    }
    let noisy = augment_noises(&img, &s.id, opts.split.seed, noises, &opts.noise)?;
    let mut copies = Vec::with_capacity(noisy.len() + 1);
    if clean {
        copies.push(corridor_augment::NoisyImage { params: NoiseParams::Clean, image: img });
    }
    copies.extend(noisy);
    let mut rows = Vec::with_capacity(copies.len());
    for c in copies {
        let file_name = format!("images/{}", output_name(&s.id, c.params.noise()));
        let bytes = encode_png_fast(&c.image).map_err(|e| format!("encoding {file_name}: {e}"))?;
        write_file(&tmp.join(&file_name), &bytes).map_err(|e| format!("{e:#}"))?;
        let row = MetadataRow {
            file_name,
            omega: s.omega,
            source_id: s.id.clone(),
            noise: c.params.noise(),
            noise_params: c.params.to_json(),
            split: s.assignment.split,
            fold: s.assignment.fold,
        };
        rows.push((row, sha256_hex(&bytes), bytes.len() as u64));
    }
    Ok(Written { rows })
}

/// Write a file of the temporary dataset and flush it to disk, so the final rename publishes
/// only data that is on disk.
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let mut f = fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    f.write_all(bytes).with_context(|| format!("writing {}", path.display()))?;
    f.sync_data().with_context(|| format!("syncing {}", path.display()))?;
    Ok(())
}

fn sync_dir(dir: &Path) {
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

impl BuildSummary {
    /// The closing summary: counts per split × noise, then what was skipped and why.
    pub fn render(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = write!(s, "{:<11}", "split");
        for n in Noise::ALL {
            let _ = write!(s, " {:>15}", n.as_str());
        }
        let _ = writeln!(s, " {:>7}", "total");
        let mut grand = 0;
        for (split, per) in &self.counts {
            let _ = write!(s, "{:<11}", split.as_str());
            for n in Noise::ALL {
                let _ = write!(s, " {:>15}", per.get(&n).copied().unwrap_or(0));
            }
            let total: usize = per.values().sum();
            grand += total;
            let _ = writeln!(s, " {total:>7}");
        }
        let _ = writeln!(
            s,
            "{grand} images, {} files, {:.1} MB in {}{}",
            self.files,
            self.bytes as f64 / 1e6,
            self.out.display(),
            if self.judgments_copied { " (judgments.csv copied)" } else { "" }
        );
        for e in &self.journal_errors {
            let _ = writeln!(s, "journal: {e}");
        }
        if !self.skipped.is_empty() {
            let _ = writeln!(s, "skipped {} images:", self.skipped.len());
            for (image, why) in &self.skipped {
                let _ = writeln!(s, "  {image}: {why}");
            }
        }
        s
    }
}
