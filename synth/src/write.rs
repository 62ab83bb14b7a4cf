//! `corridor synth`'s outputs: `images/`, `annotations.jsonl` (annotator `synth`), `truth.csv`,
//! `judgments.csv` (the true turn direction of every unreliable image, three passes) and
//! `synth.json` (the parameters, enough to regenerate any image).
//!
//! Image i is drawn from a ChaCha8 stream seeded by (seed, i) and which images are unreliable
//! from a stream seeded by (seed, count), so the outputs are byte-identical at any thread count.
//! Record times are the Unix epoch for the same reason: a synthetic record has no moment of
//! annotation, and a wall-clock time would make two runs differ.

use super::real::Domain;
use super::render::render_with;
use super::scene::{Pose, Scene, sample};
use super::texture::mix64;
use super::truth::{Truth, truth};
use anyhow::{Context, Result, bail};
use corridor_core::camera::ImageSize;
use corridor_schema::io::{write_atomic, write_csv_atomic};
use corridor_schema::judgment::JUDGMENT_COLUMNS;
use corridor_schema::{
    AnnotationRecord, Choice, JudgmentRow, Op, SCHEMA_VERSION, Segments, Status, SynthFormat, SynthManifest,
    SynthRanges, TruthRow,
};
use image::RgbImage;
use indicatif::ProgressBar;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;

/// The annotator name of every synthetic record and judgment.
pub const ANNOTATOR: &str = "synth";
/// The time written into synthetic records (see the module docs).
pub const SYNTH_TIME: &str = "1970-01-01T00:00:00Z";

/// Stream tags: each kind of random draw has its own stream.
const STREAM_ITEM: u64 = 1;
const STREAM_UNRELIABLE: u64 = 2;
const STREAM_JUDGE: u64 = 3;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthParams {
    pub count: u32,
    pub seed: u64,
    pub size: ImageSize,
    /// Share of images whose VP is outside the frame; exactly round(share · count) of them.
    pub unreliable_share: f64,
    pub format: SynthFormat,
    pub jpeg_quality: u8,
    pub supersampling: u32,
    /// Corridor and camera ranges each image is drawn from.
    pub ranges: SynthRanges,
    /// Classic box corridors or the realistic look (issue 14).
    pub look: LookKind,
    /// Chances and ranges of the realistic look's elements (unused by the classic look).
    pub domain: Domain,
}

/// Which renderer and sampler a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LookKind {
    /// The textured box corridor of issue 3 (what `sample_data/` was made with).
    #[default]
    Classic,
    /// Domain randomization towards real photos ([`crate::real`]).
    Realistic,
}

/// `synth.json` as synth writes it: the schema's [`SynthManifest`] plus the look and, for the
/// realistic look, its domain. A manifest without `look` (written before it existed) is
/// classic, so older runs regenerate byte-identically.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthDocument {
    #[serde(flatten)]
    pub manifest: SynthManifest,
    #[serde(default)]
    pub look: LookKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain: Option<Domain>,
}

/// Read `synth.json` with its look and domain (the schema's reader keeps only the common part).
pub fn read_params(path: &Path) -> Result<SynthParams> {
    let doc: SynthDocument = corridor_schema::io::read_versioned_json(path)?;
    let p = SynthParams::from_document(&doc);
    p.validate().with_context(|| format!("{}", path.display()))?;
    Ok(p)
}

impl SynthParams {
    pub fn new(count: u32, seed: u64, size: ImageSize) -> Self {
        SynthParams {
            count,
            seed,
            size,
            unreliable_share: 0.1,
            format: SynthFormat::Png,
            jpeg_quality: 92,
            supersampling: super::DEFAULT_SUPERSAMPLING,
            ranges: SynthRanges::default(),
            look: LookKind::Classic,
            domain: Domain::default(),
        }
    }

    /// The realistic look's default camera and corridor ranges: handheld photos (camera
    /// 0.45–1.8 m high, so a wheelchair-mounted camera at 0.5 m is covered too; pitch ±12°,
    /// roll ±4°, horizontal FOV 45–80°) in corridors and concourses 1.5–6 m wide.
    pub fn realistic_ranges() -> SynthRanges {
        SynthRanges {
            corridor_width_m: [1.5, 6.0],
            corridor_height_m: [2.4, 4.5],
            camera_height_m: [0.45, 1.8],
            pitch_deg: [-12.0, 12.0],
            roll_deg: [-4.0, 4.0],
            hfov_deg: [45.0, 80.0],
        }
    }

    pub fn from_document(d: &SynthDocument) -> Self {
        SynthParams { look: d.look, domain: d.domain.clone().unwrap_or_default(), ..Self::from_manifest(&d.manifest) }
    }

    pub fn document(&self) -> SynthDocument {
        SynthDocument {
            manifest: self.manifest(),
            look: self.look,
            domain: (self.look == LookKind::Realistic).then(|| self.domain.clone()),
        }
    }

    pub fn from_manifest(m: &SynthManifest) -> Self {
        SynthParams {
            count: m.count,
            seed: m.seed,
            size: ImageSize::new(m.width, m.height),
            unreliable_share: m.unreliable_share,
            format: m.format,
            jpeg_quality: m.jpeg_quality,
            supersampling: m.supersampling,
            ranges: m.ranges,
            look: LookKind::Classic,
            domain: Domain::default(),
        }
    }

    pub fn manifest(&self) -> SynthManifest {
        SynthManifest {
            schema_version: SCHEMA_VERSION,
            tool_version: corridor_core::TOOL_VERSION.into(),
            seed: self.seed,
            count: self.count,
            width: self.size.width,
            height: self.size.height,
            unreliable_share: self.unreliable_share,
            format: self.format,
            jpeg_quality: self.jpeg_quality,
            supersampling: self.supersampling,
            ranges: self.ranges,
        }
    }

    pub fn validate(&self) -> Result<()> {
        if self.count == 0 {
            bail!("--count must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.unreliable_share) {
            bail!("--unreliable-share must be in [0, 1], got {}", self.unreliable_share);
        }
        if self.size.width < 8
            || self.size.height < 8
            || u64::from(self.size.width) * u64::from(self.size.height) > 16_000_000
        {
            bail!(
                "--size must be at least 8x8 and at most 16 megapixels, got {}x{}",
                self.size.width,
                self.size.height
            );
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            bail!("--jpeg-quality must be in 1..=100, got {}", self.jpeg_quality);
        }
        if !(1..=8).contains(&self.supersampling) {
            bail!("--supersampling must be in 1..=8, got {}", self.supersampling);
        }
        self.ranges.validate().map_err(anyhow::Error::msg)?;
        self.domain.validate().map_err(anyhow::Error::msg)
    }

    /// Path of image i relative to the output folder.
    pub fn image_name(&self, index: u32) -> String {
        format!("images/synth_{index:06}.{}", self.format.extension())
    }
}

/// A ChaCha8 stream for (seed, stream tag, id): independent of every other (tag, id).
fn stream(seed: u64, tag: u64, id: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&tag.to_le_bytes());
    key[16..24].copy_from_slice(&id.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// Which images are unreliable: exactly round(share · count) indices, a seeded choice.
pub fn unreliable_indices(p: &SynthParams) -> BTreeSet<u32> {
    let n = (p.unreliable_share * f64::from(p.count)).round() as usize;
    let mut rng = stream(p.seed, STREAM_UNRELIABLE, u64::from(p.count));
    rand::seq::index::sample(&mut rng, p.count as usize, n.min(p.count as usize))
        .into_iter()
        .map(|i| i as u32)
        .collect()
}

/// One generated image with its scene and ground truth.
#[derive(Debug, Clone)]
pub struct Item {
    pub index: u32,
    pub name: String,
    pub scene: Scene,
    pub pose: Pose,
    pub truth: Truth,
    pub image: RgbImage,
}

/// Draw and render image `index` (whether it is unreliable comes from [`unreliable_indices`]).
pub fn item(p: &SynthParams, index: u32, reliable: bool) -> Result<Item> {
    let mut rng = stream(p.seed, STREAM_ITEM, u64::from(index));
    let (scene, pose) = match p.look {
        LookKind::Classic => sample(&mut rng, p.size, reliable, &p.ranges),
        LookKind::Realistic => crate::real::sample::sample(&mut rng, p.size, reliable, &p.ranges, &p.domain),
    };
    let truth = truth(&scene, &pose, p.size).with_context(|| format!("image {index}: ground truth"))?;
    let image = render_with(&scene, &pose, p.size, p.supersampling);
    Ok(Item { index, name: p.image_name(index), scene, pose, truth, image })
}

/// Encode an image as PNG or JPEG.
pub fn encode(img: &RgbImage, format: SynthFormat, jpeg_quality: u8) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    match format {
        SynthFormat::Png => {
            use image::codecs::png::{CompressionType, FilterType, PngEncoder};
            let enc = PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive);
            img.write_with_encoder(enc).context("encoding PNG")?;
        }
        SynthFormat::Jpg => {
            let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, jpeg_quality);
            enc.encode_image(img).context("encoding JPEG")?;
        }
    }
    Ok(bytes)
}

/// The annotation record of an item whose image file hashes to `sha256`.
pub fn annotation(it: &Item, sha256: String) -> AnnotationRecord {
    let t = &it.truth;
    let (status, vp, median, segments) = if t.reliable {
        let e = &t.edges;
        let segments = Segments {
            left: e.floor_left.into_iter().collect(),
            right: e.floor_right.into_iter().collect(),
            ceiling: e.ceiling_left.into_iter().chain(e.ceiling_right).collect(),
        };
        (Status::Annotated, Some([t.vp.u, t.vp.v]), Some([t.median.u, t.median.v]), Some(segments))
    } else {
        (Status::Unreliable, None, None, None)
    };
    AnnotationRecord {
        schema_version: SCHEMA_VERSION,
        image: it.name.clone(),
        sha256,
        width: t.size.width,
        height: t.size.height,
        annotator: ANNOTATOR.into(),
        time: SYNTH_TIME.into(),
        status,
        vp,
        median,
        segments,
        intrinsics: Some(t.intrinsics),
        origin: None,
        elapsed_ms: None,
        partial: None,
        op: Op::Set,
    }
}

/// The truth.csv row of an item.
pub fn truth_row(it: &Item) -> TruthRow {
    let (t, p, s) = (&it.truth, &it.pose, &it.scene);
    TruthRow {
        image: it.name.clone(),
        reliable: t.reliable,
        width: t.size.width,
        height: t.size.height,
        fx: t.intrinsics.fx,
        fy: t.intrinsics.fy,
        cx: t.intrinsics.cx,
        cy: t.intrinsics.cy,
        corridor_width_m: s.width_m,
        corridor_height_m: s.height_m,
        corridor_length_m: s.length_m,
        cam_x_m: p.x_m,
        cam_z_m: p.z_m,
        cam_height_m: p.height_m,
        yaw_rad: p.yaw_rad,
        pitch_rad: p.pitch_rad,
        roll_rad: p.roll_rad,
        hfov_rad: p.hfov_rad,
        vp_u: t.vp.u,
        vp_v: t.vp.v,
        median_u: t.median.u,
        median_v: t.median.v,
        x_v: t.features.x_v,
        y_v: t.features.y_v,
        theta_v: t.features.theta_v,
        rho: t.features.rho,
        omega: t.omega.0,
        occluders: s.occluders.len() as u32,
    }
}

/// Judgments for the unreliable images: three passes, each in its own seeded shuffle, choosing
/// the true turn direction (the sign of the ground-truth ω).
pub fn judgments(p: &SynthParams, rows: &[TruthRow]) -> Vec<JudgmentRow> {
    let unreliable: Vec<&TruthRow> = rows.iter().filter(|r| !r.reliable).collect();
    let mut out = Vec::with_capacity(unreliable.len() * 3);
    for pass in 1..=3u8 {
        let block_seed = mix64(p.seed ^ mix64(STREAM_JUDGE << 8 | u64::from(pass)));
        let mut order = unreliable.clone();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(block_seed));
        for r in order {
            out.push(JudgmentRow {
                image: r.image.clone(),
                annotator: ANNOTATOR.into(),
                pass,
                choice: if r.omega > 0.0 { Choice::Right } else { Choice::Left },
                reaction_ms: 0,
                block_seed,
                time: SYNTH_TIME.into(),
            });
        }
    }
    out
}

/// Counts of what [`generate`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SynthSummary {
    pub reliable: u32,
    pub unreliable: u32,
    pub image_bytes: u64,
}

/// The files synth writes at the top of its folder (beside `images/`), `synth.json` last: it is
/// what marks a folder as a synth output, so it is published after everything it describes.
const TABLES: [&str; 4] = ["annotations.jsonl", "truth.csv", "judgments.csv", "synth.json"];

/// `images/synth_<index>.<png|jpg>`: the name of an image synth writes ([`SynthParams::image_name`]).
/// Only such files are removed by `--overwrite`; anything else in `images/` is the user's.
fn is_synth_image(name: &str) -> bool {
    let Some(rest) = name.strip_prefix("synth_") else { return false };
    let Some((digits, ext)) = rest.rsplit_once('.') else { return false };
    digits.len() >= 6 && digits.bytes().all(|b| b.is_ascii_digit()) && (ext == "png" || ext == "jpg")
}

/// Refuse to write over another run or a human's journal unless asked to, and let `--overwrite`
/// replace only a synth output: a folder whose journal or tables exist but that has no readable
/// `synth.json` may hold hours of human annotation, which `--overwrite` must never swap for
/// synthetic records.
fn check_out_dir(out: &Path, overwrite: bool) -> Result<()> {
    if std::fs::symlink_metadata(out).is_ok() && !out.is_dir() {
        bail!("--out {} exists and is not a folder", out.display());
    }
    let images = out.join("images");
    let mut occupied = TABLES.iter().map(|n| out.join(n)).filter(|p| p.exists()).collect::<Vec<_>>();
    if images.is_dir() && std::fs::read_dir(&images).with_context(|| images.display().to_string())?.next().is_some() {
        occupied.push(images);
    }
    let Some(first) = occupied.first() else { return Ok(()) };
    if !overwrite {
        let what = if first.ends_with("images") { "is not empty" } else { "already exists" };
        bail!("{} {what}; choose an empty --out folder or pass --overwrite", first.display());
    }
    let manifest = out.join("synth.json");
    if !manifest.is_file() {
        bail!(
            "{} holds {} but no synth.json: it is not a corridor synth output, and --overwrite only \
replaces one; choose another --out",
            out.display(),
            first.display()
        );
    }
    corridor_schema::io::read_versioned_json::<SynthDocument>(&manifest)
        .with_context(|| format!("{} is not a corridor synth output: --overwrite only replaces one", out.display()))?;
    Ok(())
}

/// The folder a run renders into before its files are moved under `out`
/// (`<out>.synth-tmp-<pid>` beside it: the same file system, so every move is a rename). Removed
/// on drop, so a failed run leaves `out` as it was and no half-written run anywhere.
struct Staging {
    path: std::path::PathBuf,
}

impl Staging {
    fn create(out: &Path) -> Result<Staging> {
        // Absolute, so `--out .` or `--out dir/..` still has a name to put the staging folder beside.
        let abs = if out.exists() { out.canonicalize() } else { std::path::absolute(out) }
            .with_context(|| format!("resolving --out {}", out.display()))?;
        let (Some(parent), Some(name)) = (abs.parent(), abs.file_name()) else {
            bail!("--out {}: a synth run needs a folder with a name (not the file system root)", out.display());
        };
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        let prefix = format!("{}.synth-tmp-", name.to_string_lossy());
        remove_dead_staging(parent, &prefix);
        let path = parent.join(format!("{prefix}{}", std::process::id()));
        if path.exists() {
            std::fs::remove_dir_all(&path).with_context(|| format!("removing stale {}", path.display()))?;
        }
        let images = path.join("images");
        std::fs::create_dir_all(&images).with_context(|| format!("creating {}", images.display()))?;
        Ok(Staging { path })
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Staging folders of synth runs that were killed (SIGKILL, Ctrl-C, power loss): their process
/// is gone, so nothing will ever publish or remove them.
fn remove_dead_staging(parent: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix(prefix).and_then(|p| p.parse::<u32>().ok()) else { continue };
        let path = e.path();
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() && !path.is_symlink() {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// Move a finished run from `staging` under `out`: `out` itself when it does not exist (one
/// rename), else file by file — the new images (each rename atomically replaces the old file of
/// that name), then the old run's images this run did not write, then the tables with
/// `synth.json` last. Files synth does not write (anything else in `out` or `out/images/`) are
/// left alone. If the process dies half-way, `synth.json` still marks the folder as a synth
/// output, so rerunning with `--overwrite` completes the replacement.
fn publish(staging: &Staging, out: &Path, written: &BTreeSet<String>) -> Result<()> {
    let rename = |from: &Path, to: &Path| {
        std::fs::rename(from, to).with_context(|| format!("moving {} to {}", from.display(), to.display()))
    };
    if std::fs::symlink_metadata(out).is_err() {
        return rename(&staging.path, out);
    }
    let images = out.join("images");
    std::fs::create_dir_all(&images).with_context(|| format!("creating {}", images.display()))?;
    for name in written {
        rename(&staging.path.join("images").join(name), &images.join(name))?;
    }
    for e in std::fs::read_dir(&images).with_context(|| format!("listing {}", images.display()))? {
        let e = e.with_context(|| format!("listing {}", images.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if is_synth_image(&name) && !written.contains(&name) && e.file_type().is_ok_and(|t| t.is_file()) {
            let path = e.path();
            std::fs::remove_file(&path).with_context(|| format!("removing the old run's {}", path.display()))?;
        }
    }
    for name in TABLES {
        rename(&staging.path.join(name), &out.join(name))?;
    }
    Ok(())
}

/// Generate `p.count` images and their ground truth into `out` (in the current rayon pool).
///
/// Everything is rendered into a staging folder beside `out` and moved in at the end
/// ([`publish`]), so with `overwrite` the previous run is replaced as a whole — no image of a
/// larger earlier run survives beside a smaller journal — and a run that fails leaves it intact.
pub fn generate(p: &SynthParams, out: &Path, overwrite: bool, progress: &ProgressBar) -> Result<SynthSummary> {
    p.validate()?;
    check_out_dir(out, overwrite)?;
    let staging = Staging::create(out)?;
    let dir = staging.path.as_path();
    let unreliable = unreliable_indices(p);
    let results: Vec<(AnnotationRecord, TruthRow, u64)> = (0..p.count)
        .into_par_iter()
        .map(|i| {
            let it = item(p, i, !unreliable.contains(&i))?;
            let bytes = encode(&it.image, p.format, p.jpeg_quality)?;
            let path = dir.join(&it.name);
            write_atomic(&path, &bytes)?;
            let sha = corridor_schema::image_io::sha256_file(&path)?;
            progress.inc(1);
            Ok((annotation(&it, sha), truth_row(&it), bytes.len() as u64))
        })
        .collect::<Result<_>>()?;
    let mut journal = String::new();
    for (rec, ..) in &results {
        journal.push_str(&serde_json::to_string(rec)?);
        journal.push('\n');
    }
    let rows: Vec<TruthRow> = results.iter().map(|(_, r, _)| r.clone()).collect();
    let path = dir.join("annotations.jsonl");
    write_atomic(&path, journal.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join("truth.csv");
    write_csv_atomic(&path, &rows).with_context(|| format!("writing {}", path.display()))?;
    let judged = judgments(p, &rows);
    let path = dir.join("judgments.csv");
    if judged.is_empty() {
        write_atomic(&path, format!("{}\n", JUDGMENT_COLUMNS.join(",")).as_bytes())
    } else {
        write_csv_atomic(&path, &judged)
    }
    .with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join("synth.json");
    let mut manifest = serde_json::to_string_pretty(&p.document())?;
    manifest.push('\n');
    write_atomic(&path, manifest.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    let written: BTreeSet<String> =
        (0..p.count).map(|i| p.image_name(i).trim_start_matches("images/").to_string()).collect();
    publish(&staging, out, &written)?;
    let n_unreliable = unreliable.len() as u32;
    Ok(SynthSummary {
        reliable: p.count - n_unreliable,
        unreliable: n_unreliable,
        image_bytes: results.iter().map(|r| r.2).sum(),
    })
}

#[cfg(test)]
mod out_dir_tests {
    use super::*;

    fn run(out: &Path, count: u32, overwrite: bool) -> Result<SynthSummary> {
        generate(&SynthParams::new(count, 3, ImageSize::new(16, 12)), out, overwrite, &ProgressBar::hidden())
    }

    fn image_names(out: &Path) -> BTreeSet<String> {
        std::fs::read_dir(out.join("images"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn overwrite_replaces_the_run_and_keeps_other_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s");
        run(&out, 4, false).unwrap();
        std::fs::write(out.join("images/mine.png"), b"x").unwrap();
        std::fs::write(out.join("notes.txt"), b"x").unwrap();
        assert!(run(&out, 2, false).unwrap_err().to_string().contains("--overwrite"));
        run(&out, 2, true).unwrap();
        let want: BTreeSet<String> = ["mine.png", "synth_000000.png", "synth_000001.png"].map(String::from).into();
        assert_eq!(image_names(&out), want);
        assert!(out.join("notes.txt").is_file());
        let journal = std::fs::read_to_string(out.join("annotations.jsonl")).unwrap();
        assert_eq!(journal.lines().count(), 2);
        // No staging folder is left beside the output.
        let siblings: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(siblings, ["s"]);
    }

    #[test]
    fn overwrite_refuses_a_folder_that_is_not_a_synth_output() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("human");
        std::fs::create_dir_all(out.join("images")).unwrap();
        std::fs::write(out.join("annotations.jsonl"), b"{}\n").unwrap();
        std::fs::write(out.join("images/photo.jpg"), b"x").unwrap();
        let e = run(&out, 1, true).unwrap_err().to_string();
        assert!(e.contains("not a corridor synth output"), "{e}");
        assert_eq!(std::fs::read(out.join("annotations.jsonl")).unwrap(), b"{}\n");
        assert_eq!(image_names(&out), BTreeSet::from(["photo.jpg".to_string()]));
    }

    #[test]
    fn synth_image_names() {
        assert!(is_synth_image("synth_000012.png") && is_synth_image("synth_1234567.jpg"));
        assert!(!is_synth_image("synth_12.png") && !is_synth_image("synth_000012.png.bak"));
        assert!(!is_synth_image("photo.png") && !is_synth_image("synth_00001a.png"));
    }
}
