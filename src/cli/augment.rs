//! `corridor augment`: clean images + labels.csv → noisy images with the same ω + augment.csv.

use anyhow::{Context, Result, bail};
use corridor_augment::NoiseConfig;
use corridor_augment::pipeline::{DirOptions, augment_dir};
use corridor_dataset::build::Staging;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Each labeled image gets one noise drawn uniformly from the four (mild \
Gaussian blur, strong Gaussian blur, motion blur, JPEG) — or all four with --all-noises — with \
parameters relative to the image width (DESIGN §7), recorded in the noise_params column. The \
random stream of every output is seeded from (seed, source id, noise), so any --threads gives the \
same bytes. Label paths are resolved against IMAGES_DIR (a leading `images/` is accepted).\n\n\
OUT must lie outside IMAGES_DIR and be new or empty; --force replaces an earlier augment output \
(a folder with augment.csv) as a whole. The run is written to OUT.tmp-<pid> and renamed at the \
end, so a failed run leaves the old OUT as it was.\n\n\
Example:\n  corridor label src/annotations.jsonl --out labels.csv\n  \
corridor augment src/images --labels labels.csv --out noisy --seed 7")]
pub struct Args {
    /// Folder of the clean images
    pub images_dir: PathBuf,
    /// labels.csv from `corridor label`
    #[arg(long)]
    pub labels: PathBuf,
    /// Output folder (created; not inside IMAGES_DIR): `<source>__<noise>.png` + augment.csv
    #[arg(long)]
    pub out: PathBuf,
    /// Replace OUT if it already holds an earlier augment output (it is replaced as a whole)
    #[arg(long)]
    pub force: bool,
    /// Seed of every random choice
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// All four noises per image instead of one random noise
    #[arg(long)]
    pub all_noises: bool,
    #[command(flatten)]
    pub noise: NoiseArgs,
}

/// The noise parameter ranges (DESIGN §7), shared by `augment` and `build`.
#[derive(Debug, clap::Args)]
pub struct NoiseArgs {
    /// Mild Gaussian σ range as a fraction of the width, LOW,HIGH
    #[arg(long, value_parser = super::args::parse_point, default_value = "0.0015,0.003")]
    pub mild_sigma: [f64; 2],
    /// Strong Gaussian σ range as a fraction of the width, LOW,HIGH
    #[arg(long, value_parser = super::args::parse_point, default_value = "0.005,0.009")]
    pub strong_sigma: [f64; 2],
    /// Motion-blur length range as a fraction of the width, LOW,HIGH
    #[arg(long, value_parser = super::args::parse_point, default_value = "0.015,0.035")]
    pub motion_length: [f64; 2],
    /// JPEG quality range, LOW,HIGH (integers, both included)
    #[arg(long, value_parser = super::args::parse_point, default_value = "8,25")]
    pub jpeg_quality: [f64; 2],
}

impl NoiseArgs {
    /// A validated [`NoiseConfig`] from the command-line ranges.
    pub fn config(&self) -> Result<NoiseConfig> {
        let jpeg = self.jpeg_quality;
        let q = |v: f64| -> Result<u8> {
            anyhow::ensure!(
                v.fract() == 0.0 && (1.0..=100.0).contains(&v),
                "--jpeg-quality: `{v}` is not an integer in 1..=100"
            );
            Ok(v as u8)
        };
        let cfg = NoiseConfig {
            mild_sigma_rel: self.mild_sigma,
            strong_sigma_rel: self.strong_sigma,
            motion_length_rel: self.motion_length,
            jpeg_quality: [q(jpeg[0])?, q(jpeg[1])?],
            ..NoiseConfig::default()
        };
        cfg.validate().map_err(anyhow::Error::msg)?;
        Ok(cfg)
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let config = a.noise.config()?;
    check_output(&a.images_dir, &a.out, a.force)?;
    let labels = corridor_schema::labels::read_labels(&a.labels)?;
    let opts = DirOptions { seed: a.seed, all_noises: a.all_noises, config, progress: true };
    // Absolute, so `--out .` still has a name to put the staging folder beside.
    let out =
        if std::fs::symlink_metadata(&a.out).is_ok() { a.out.canonicalize() } else { std::path::absolute(&a.out) }
            .with_context(|| format!("resolving --out {}", a.out.display()))?;
    // Staging folders of augment (or build) runs that were killed beside this --out; the new
    // staging folder is made beside it, its parents with it.
    corridor_dataset::build::recover_stale(&out)?;
    let staging = Staging::create(&out)?;
    let report = a
        .threads
        .pool()?
        .install(|| augment_dir(&a.images_dir, &labels, staging.path(), &opts))
        .with_context(|| format!("augmenting into {}", a.out.display()))?;
    for (image, why) in &report.skipped {
        eprintln!("skipped {image}: {why}");
    }
    if report.rows.is_empty() && !report.skipped.is_empty() {
        bail!(
            "none of the {} labeled images could be augmented (are the labels' paths relative to {}?); \
nothing was written to {}",
            labels.len(),
            a.images_dir.display(),
            a.out.display()
        );
    }
    staging.publish(&out)?;
    eprintln!(
        "wrote {} noisy images of {} labeled images to {} ({} skipped)",
        report.rows.len(),
        labels.len(),
        a.out.display(),
        report.skipped.len()
    );
    if report.skipped.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("error: {} images could not be augmented (the others were written)", report.skipped.len());
        Ok(ExitCode::from(1))
    }
}

/// Refuse an --out that would mix with, or destroy, other files — all before anything is
/// written:
/// - IMAGES_DIR itself, a folder inside it (noisy copies among the clean images: a later
///   `corridor build` or `label` would take them for sources) or a folder containing it
///   (`--force` would delete the clean images);
/// - a non-empty folder without `--force` (its old copies would sit beside the new ones while
///   augment.csv lists only the new), and with `--force` anything but an earlier augment output
///   (one with augment.csv): like `corridor build --force`, which only replaces a dataset,
///   `--force` never deletes an arbitrary folder.
///
/// The first three by `corridor build`'s own test, with `..` and symlinks resolved.
fn check_output(images_dir: &Path, out: &Path, force: bool) -> Result<()> {
    if !images_dir.is_dir() {
        bail!("IMAGES_DIR {} not found (no such folder)", images_dir.display());
    }
    corridor_dataset::build::refuse_around(images_dir, "IMAGES_DIR", out)?;
    if std::fs::symlink_metadata(out).is_err() {
        return Ok(());
    }
    let dst = out.canonicalize().with_context(|| format!("resolving --out {}", out.display()))?;
    if !dst.is_dir() {
        bail!("--out {} exists and is not a folder", out.display());
    }
    let empty = fs::read_dir(&dst).with_context(|| format!("listing {}", out.display()))?.next().is_none();
    if empty {
        return Ok(());
    }
    if !force {
        bail!("{} already exists and is not empty; pass --force to replace it", out.display());
    }
    if out.is_symlink() || !out.join("augment.csv").is_file() {
        bail!(
            "{} is not a corridor augment output (no augment.csv in it): --force only replaces one; \
choose another --out",
            out.display()
        );
    }
    Ok(())
}
