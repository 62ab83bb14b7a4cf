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
use corridor_core::label::label_read_journal;
use corridor_schema::annotation::{OUTSIDE_FOLDER, image_inside_folder};
use corridor_schema::image_io::{decode_rgb, read_capped, sha256_hex};
use corridor_schema::{DatasetManifest, Intrinsics, MetadataRow, Noise, SCHEMA_VERSION, Split, SplitProtocol, Status};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// ω for images the journal marks unreliable (image → ω): those images are then labeled and
    /// split into train/val/test like any other (`--synthetic-unreliable-labels` passes a synth
    /// folder's exact ω from truth.csv, issue 14.4). Empty: unreliable images stay in split
    /// `unreliable` with no ω.
    pub unreliable_labels: BTreeMap<String, f64>,
    /// Give every reliable source all four noises, not only the test sources (`corridor cv`:
    /// each fold is held out once, so each needs a full test set per noise).
    pub all_noises: bool,
    /// Build without the journal lines that are no record (malformed JSON, a newer schema, a
    /// record that fails validation) instead of refusing: `--skip-bad-lines`. A crash fragment
    /// (a torn write the annotator sealed) is always skipped, with a warning.
    pub skip_bad_lines: bool,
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
    /// The sha256 the journal recorded for the file (empty in hand-made journals: not checked).
    sha256: Option<String>,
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
    out.with_file_name(format!("{}.tmp-{}", base_name(out), std::process::id()))
}

fn base_name(out: &Path) -> String {
    out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "dataset".into())
}

/// Set by [`interrupt`] (the CLI's Ctrl-C handler); every stage and every image checks it, so an
/// interrupted build stops within one image and removes its staging folder.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Ask a running build to stop (safe to call from a signal handler's thread).
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

fn check_interrupted() -> Result<()> {
    if INTERRUPTED.load(Ordering::SeqCst) {
        bail!("interrupted (Ctrl-C): nothing was written under the dataset's name");
    }
    Ok(())
}

/// Build the dataset of `source` into `out`. Runs on the current rayon pool.
///
/// The stages, each a function below: 0 [`check_output`] (never destroy the source or a folder
/// that is not a dataset), 1 [`label_sources`], 2 [`decode_sources`] (clean copy + the seeded
/// noise), 3 [`split_sources`], 4 [`add_test_noises`], 5 [`export_manifest`], 6 [`Staging::publish`].
pub fn build(source: &Path, out: &Path, opts: &BuildOptions) -> Result<BuildSummary> {
    opts.split.validate().map_err(anyhow::Error::msg)?;
    opts.noise.validate().map_err(anyhow::Error::msg)?;
    check_output(source, out, opts.force)?;
    recover_stale(out)?;
    let mut summary = BuildSummary { out: out.to_path_buf(), ..Default::default() };
    let sources = label_sources(source, opts, &mut summary)?;
    // An empty dataset is no dataset (its own `check` rejects it), and with --force it would
    // replace a good one: an error before anything is written.
    if sources.is_empty() {
        let first = summary.journal_errors.first().map(|e| format!("; first bad line: {e}")).unwrap_or_default();
        bail!(
            "{}: no record to build from ({} journal lines unreadable{first}); nothing written",
            source.join("annotations.jsonl").display(),
            summary.journal_errors.len()
        );
    }
    let staging = Staging::create(out)?;
    let tmp = staging.path().to_path_buf();
    fs::create_dir_all(tmp.join("images")).with_context(|| format!("creating {}", tmp.display()))?;
    let (mut rows, ok) = decode_sources(source, &tmp, &sources, opts, &mut summary)?;
    if ok.is_empty() {
        let (image, why) = summary.skipped.first().cloned().unwrap_or_default();
        bail!(
            "none of the {} images of {} could be built (first: {image}: {why}); nothing written{}",
            sources.len(),
            source.display(),
            if out.exists() { format!(", {} left as it was", out.display()) } else { String::new() }
        );
    }
    let assignment = split_sources(&ok, &mut rows, opts)?;
    add_test_noises(source, &tmp, &ok, &assignment, &mut rows, opts)?;
    export_manifest(source, &tmp, rows, opts, &mut summary)?;
    check_interrupted()?;
    staging.publish(out)?;
    summary.skipped.sort();
    Ok(summary)
}

/// Stage 0: refuse an output that is the source folder, lies inside it or contains it (a
/// `--force` there would delete the journal and the photos), and let `--force` replace only a
/// folder that holds a corridor `dataset.json` — never an arbitrary folder.
pub fn check_output(source: &Path, out: &Path, force: bool) -> Result<()> {
    refuse_around(source, "the source folder", out)?;
    if out.exists() || out.is_symlink() {
        if !force {
            bail!("{} already exists; pass --force to replace it", out.display());
        }
        let manifest = out.join("dataset.json");
        if !out.is_dir() || out.is_symlink() || !manifest.is_file() {
            bail!(
                "{} is not a corridor dataset (no dataset.json in it): --force only replaces a dataset; \
choose another --out",
                out.display()
            );
        }
        corridor_schema::dataset::read_manifest(&manifest)
            .with_context(|| format!("{} is not a corridor dataset: --force only replaces a dataset", out.display()))?;
    }
    Ok(())
}

/// Refuse an `out` that is the folder `source` (called `what` in the message), lies inside it or
/// contains it — `..` and symlinks of its existing part resolved: writing there mixes outputs
/// with inputs, and replacing it deletes them.
pub fn refuse_around(source: &Path, what: &str, out: &Path) -> Result<()> {
    let src = source.canonicalize().with_context(|| format!("{what} {}", source.display()))?;
    let dst = absolute_normalized(out)?;
    if dst == src {
        bail!("--out {} is {what} itself; choose another folder", out.display());
    }
    if dst.starts_with(&src) {
        bail!("--out {} lies inside {what} {}; choose a folder outside it", out.display(), source.display());
    }
    if src.starts_with(&dst) {
        bail!("--out {} contains {what} {}; replacing it would delete it", out.display(), source.display());
    }
    Ok(())
}

/// `path` made absolute with `.` and `..` resolved and symlinks of its existing part followed, for
/// comparing with a canonical source folder.
pub fn absolute_normalized(path: &Path) -> Result<PathBuf> {
    let abs = std::path::absolute(path).with_context(|| format!("resolving {}", path.display()))?;
    // Canonicalize the longest existing ancestor (following symlinks), then append the rest.
    let mut existing = abs.as_path();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            _ => break,
        }
    }
    let mut p = existing.canonicalize().unwrap_or_else(|_| existing.to_path_buf());
    for name in rest.into_iter().rev() {
        if name == ".." {
            p.pop();
        } else if name != "." {
            p.push(name);
        }
    }
    Ok(p)
}

/// The pid in a `NAME.tmp-PID` / `NAME.old-PID` folder name of this build's `out`.
fn leftover_pid(name: &str, base: &str, kind: &str) -> Option<u32> {
    name.strip_prefix(base)?.strip_prefix(kind)?.parse().ok()
}

fn pid_alive(pid: u32) -> bool {
    pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists()
}

/// Leftovers of builds (and augment runs) that died (SIGKILL, power loss) next to `out`: staging
/// folders of dead runs are removed; a moved-aside previous output (`.old-PID`) is removed when
/// `out` holds a complete one, and moved back under `out`'s name when the run died between its
/// two renames.
pub fn recover_stale(out: &Path) -> Result<()> {
    // A finished output of either writer of [`Staging`]: a dataset, or an augment output.
    let complete = |dir: &Path| dir.join("dataset.json").is_file() || dir.join("augment.csv").is_file();
    let (Some(parent), base) = (out.parent(), base_name(out)) else { return Ok(()) };
    let parent = if parent.as_os_str().is_empty() { Path::new(".") } else { parent };
    let Ok(entries) = fs::read_dir(parent) else { return Ok(()) };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        if !path.is_dir() || path.is_symlink() {
            continue;
        }
        if leftover_pid(&name, &base, ".tmp-").is_some_and(|p| !pid_alive(p)) {
            fs::remove_dir_all(&path).with_context(|| format!("removing the dead build's {}", path.display()))?;
            eprintln!("removed {} (left by a build that was killed)", path.display());
        } else if leftover_pid(&name, &base, ".old-").is_some_and(|p| !pid_alive(p)) {
            if complete(out) {
                fs::remove_dir_all(&path).with_context(|| format!("removing {}", path.display()))?;
                eprintln!("removed {} (the previous output a killed run had moved aside)", path.display());
            } else if !out.exists() && complete(&path) {
                fs::rename(&path, out).with_context(|| format!("restoring {}", out.display()))?;
                eprintln!("restored {} from {} (a build was killed while replacing it)", out.display(), path.display());
            }
        }
    }
    Ok(())
}

/// The staging folder a build (or `corridor augment`) writes into, `OUT.tmp-<pid>` beside OUT;
/// removed on drop unless [`Staging::publish`]ed, so an error or Ctrl-C leaves nothing behind
/// and a killed run's folder is found by [`recover_stale`].
pub struct Staging {
    path: PathBuf,
    published: bool,
}

impl Staging {
    pub fn create(out: &Path) -> Result<Staging> {
        let path = temp_dir_for(out);
        if path.exists() {
            fs::remove_dir_all(&path).with_context(|| format!("removing stale {}", path.display()))?;
        }
        fs::create_dir_all(&path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Staging { path, published: false })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Stage 6: swap the finished folder in under `out`. An existing `out` is moved aside
    /// (`OUT.old-<pid>`), the new one renamed in, then the old one removed ([`recover_stale`]
    /// finishes the job after a crash between the two renames), so `out` always names one
    /// complete result; should the second rename fail, the old one goes back.
    pub fn publish(mut self, out: &Path) -> Result<()> {
        let tmp = self.path.clone();
        let rename = |from: &Path, to: &Path| {
            fs::rename(from, to).with_context(|| format!("renaming {} to {}", from.display(), to.display()))
        };
        if out.exists() {
            let old = out.with_file_name(format!("{}.old-{}", base_name(out), std::process::id()));
            fs::rename(out, &old).with_context(|| format!("moving the old {} aside", out.display()))?;
            if let Err(e) = rename(&tmp, out) {
                let _ = fs::rename(&old, out);
                return Err(e);
            }
            self.published = true;
            fs::remove_dir_all(&old).with_context(|| format!("removing the old {}", old.display()))?;
        } else {
            rename(&tmp, out)?;
            self.published = true;
        }
        if let Some(parent) = out.parent() {
            sync_dir(parent);
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.published {
            let _ = fs::remove_dir_all(&self.path);
        }
    }
}

/// Stage 1: the journal, read once, through the control law ([`label_read_journal`]); reliable
/// images get ω, `unreliable` ones none. Paths that leave the source folder and duplicate source
/// ids are named and skipped.
fn label_sources(source: &Path, opts: &BuildOptions, summary: &mut BuildSummary) -> Result<Vec<Source>> {
    let journal_path = source.join("annotations.jsonl");
    if !journal_path.is_file() {
        bail!(
            "{}: no annotation journal (a source folder holds images/ and annotations.jsonl)",
            journal_path.display()
        );
    }
    let journal = corridor_schema::read_journal(&journal_path)?;
    // A hand edit or a newer tool's record is a line the user meant as data: building without
    // it would drop that image silently into a smaller dataset (with --force, over a good one).
    if let Some(bad) = journal.bad_lines_message().filter(|_| !opts.skip_bad_lines) {
        bail!(
            "{bad}\nnothing written: fix or delete those lines, or leave them out with `corridor build --skip-bad-lines`"
        );
    }
    let label_bar = bar(opts.progress, 1, "label");
    let outcome = label_read_journal(&journal, &journal_path, &opts.profile, opts.intrinsics);
    label_bar.finish_and_clear();
    let mut unread: Vec<_> = outcome.errors.iter().chain(&outcome.fragments).collect();
    unread.sort_by_key(|e| e.line);
    summary.journal_errors = unread.iter().map(|e| e.to_string()).collect();
    let mut sizes: BTreeMap<&str, (u32, u32)> = BTreeMap::new();
    let mut hashes: BTreeMap<&str, String> = BTreeMap::new();
    let mut unreliable: BTreeSet<&str> = BTreeSet::new();
    for (_, r) in journal.latest().into_values() {
        sizes.insert(&r.image, (r.width, r.height));
        if !r.sha256.is_empty() {
            hashes.insert(&r.image, r.sha256.to_ascii_lowercase());
        }
        if r.status == Status::Unreliable {
            unreliable.insert(&r.image);
        }
    }
    let mut sources: Vec<Source> = Vec::new();
    let mut by_id: BTreeMap<String, String> = BTreeMap::new();
    let unassigned = Assignment { split: Split::Train, fold: None };
    let labeled: BTreeSet<&str> = outcome.rows.iter().map(|r| r.image.as_str()).collect();
    let candidates = outcome.rows.iter().map(|r| (r.image.as_str(), Some(r.omega))).chain(
        unreliable.iter().filter(|i| !labeled.contains(*i)).map(|i| (*i, opts.unreliable_labels.get(*i).copied())),
    );
    for (image, omega) in candidates {
        if !image_inside_folder(image) {
            summary.skipped.push((image.to_string(), OUTSIDE_FOLDER.into()));
            continue;
        }
        let id = source_id_of(image);
        if let Some(prev) = by_id.insert(file_stem_of(&id), image.to_string()) {
            summary.skipped.push((image.to_string(), format!("same source id `{id}` as `{prev}`")));
            continue;
        }
        let split = if omega.is_some() { unassigned } else { Assignment { split: Split::Unreliable, fold: None } };
        // (Reliable sources are assigned after decoding, in stage 3.)
        let size = sizes.get(image).copied().unwrap_or((0, 0));
        let sha256 = hashes.get(image).cloned();
        sources.push(Source { image: image.to_string(), id, omega, size, sha256, assignment: split });
    }
    check_interrupted()?;
    Ok(sources)
}

type Row = (MetadataRow, String, u64);

/// Stage 2: decode every source once (checking it is the file that was annotated) and write its
/// clean copy and, for a reliable source, the one seeded noise it gets whatever its split
/// (train/val keep just that; test adds the other three in stage 4). Unreadable or changed
/// images are named in the summary and skipped.
fn decode_sources<'a>(
    source: &Path,
    tmp: &Path,
    sources: &'a [Source],
    opts: &BuildOptions,
    summary: &mut BuildSummary,
) -> Result<(Vec<Row>, Vec<&'a Source>)> {
    let image_bar = bar(opts.progress, sources.len() as u64, "images");
    let results: Vec<Result<Written, String>> = sources
        .par_iter()
        .map(|s| {
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err("interrupted".into());
            }
            let noises = if s.omega.is_some() { vec![choose_noise(opts.split.seed, &s.id)] } else { Vec::new() };
            let r = write_copies(source, tmp, s, &noises, true, opts);
            image_bar.inc(1);
            r
        })
        .collect();
    image_bar.finish_and_clear();
    check_interrupted()?;
    let mut rows: Vec<Row> = Vec::new();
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
    Ok((rows, ok))
}

/// Stage 3: split the readable reliable sources by ω ([`assign`]), or, with the paper's protocol
/// (§II-B), every written image (clean + its seeded noise) on its own ([`assign_images`]); an
/// unreadable image never takes a test slot. Returns where each source's clean image went: its
/// other noises follow it.
fn split_sources(ok: &[&Source], rows: &mut [Row], opts: &BuildOptions) -> Result<BTreeMap<String, Assignment>> {
    let reliable: Vec<(String, f64)> = ok.iter().filter_map(|s| s.omega.map(|w| (s.id.clone(), w))).collect();
    if let Some(k) = opts.split.folds {
        let n_test = (reliable.len() as f64 * opts.split.test_share).round() as usize;
        let n_rest = reliable.len() - n_test.min(reliable.len());
        if k as usize > n_rest {
            bail!("--folds {k} is more than the {n_rest} readable train + val sources: every fold needs one");
        }
    }
    let grouped = opts.split.protocol == SplitProtocol::Grouped;
    let assignment = if grouped {
        assign(&reliable, &opts.split)
    } else {
        let files: Vec<String> =
            rows.iter().filter(|r| r.0.split != Split::Unreliable).map(|r| r.0.file_name.clone()).collect();
        assign_images(&files, &opts.split)
    };
    let mut clean_of: BTreeMap<String, Assignment> = BTreeMap::new();
    for (row, _, _) in rows.iter_mut() {
        if let Some(a) = assignment.get(if grouped { &row.source_id } else { &row.file_name }) {
            row.split = a.split;
            row.fold = a.fold;
            if row.noise == Noise::Clean {
                clean_of.insert(row.source_id.clone(), *a);
            }
        }
    }
    Ok(clean_of)
}

/// Stage 4: the test sources' (every source's with `all_noises`) other three noises, so each
/// noise has a full test set.
fn add_test_noises(
    source: &Path,
    tmp: &Path,
    ok: &[&Source],
    assignment: &BTreeMap<String, Assignment>,
    rows: &mut Vec<Row>,
    opts: &BuildOptions,
) -> Result<()> {
    let full = |a: &Assignment| opts.all_noises || a.split == Split::Test;
    let test: Vec<&Source> = ok.iter().copied().filter(|s| assignment.get(&s.id).is_some_and(full)).collect();
    let test_bar = bar(opts.progress, test.len() as u64, "test set");
    let results: Vec<Result<Written, String>> = test
        .par_iter()
        .map(|s| {
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err("interrupted".into());
            }
            let chosen = choose_noise(opts.split.seed, &s.id);
            let others: Vec<Noise> = Noise::NOISY.into_iter().filter(|n| *n != chosen).collect();
            let s = Source { assignment: assignment[&s.id], ..(*s).clone() };
            let r = write_copies(source, tmp, &s, &others, false, opts);
            test_bar.inc(1);
            r
        })
        .collect();
    test_bar.finish_and_clear();
    check_interrupted()?;
    for r in results {
        // The image decoded a moment ago; failing now means the source changed under us.
        rows.extend(r.map_err(anyhow::Error::msg)?.rows);
    }
    Ok(())
}

/// Stage 5: `metadata.csv` (sorted by file name), the source's `judgments.csv` (validated), and
/// `dataset.json` with the counts and the sha256 of every file; everything flushed to disk.
fn export_manifest(
    source: &Path,
    tmp: &Path,
    mut rows: Vec<Row>,
    opts: &BuildOptions,
    summary: &mut BuildSummary,
) -> Result<()> {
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
    sync_dir(tmp);
    Ok(())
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
    let path = source_dir.join(&s.image);
    let bytes = read_capped(&path).map_err(|e| e.to_string())?;
    if let Some(want) = &s.sha256 {
        let got = sha256_hex(&bytes);
        if &got != want {
            return Err(format!(
                "the file changed since it was annotated (sha256 {got} on disk, {want} in the journal); annotate it again"
            ));
        }
    }
    let img = decode_rgb(&path, &bytes).map_err(|e| e.to_string())?;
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
