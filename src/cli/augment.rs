//! `corridor augment`: clean images + labels.csv → noisy images with the same ω + augment.csv.

use anyhow::{Context, Result};
use corridor_augment::NoiseConfig;
use corridor_augment::pipeline::{DirOptions, augment_dir};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Each labeled image gets one noise drawn uniformly from the four (mild \
Gaussian blur, strong Gaussian blur, motion blur, JPEG) — or all four with --all-noises — with \
parameters relative to the image width (DESIGN §7), recorded in the noise_params column. The \
random stream of every output is seeded from (seed, source id, noise), so any --threads gives the \
same bytes. Label paths are resolved against IMAGES_DIR (a leading `images/` is accepted).\n\n\
Example:\n  corridor label src/annotations.jsonl --out labels.csv\n  \
corridor augment src/images --labels labels.csv --out noisy --seed 7")]
pub struct Args {
    /// Folder of the clean images
    pub images_dir: PathBuf,
    /// labels.csv from `corridor label`
    #[arg(long)]
    pub labels: PathBuf,
    /// Output folder (created): `<source>__<noise>.png` + augment.csv
    #[arg(long)]
    pub out: PathBuf,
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
    let labels = corridor_schema::labels::read_labels(&a.labels)?;
    let opts = DirOptions { seed: a.seed, all_noises: a.all_noises, config, progress: true };
    let report = a
        .threads
        .pool()?
        .install(|| augment_dir(&a.images_dir, &labels, &a.out, &opts))
        .with_context(|| format!("augmenting into {}", a.out.display()))?;
    for (image, why) in &report.skipped {
        eprintln!("skipped {image}: {why}");
    }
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
