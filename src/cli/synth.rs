//! `corridor synth`: render synthetic corridors with exact ground truth.

use super::args::{parse_point, parse_size};
use anyhow::Result;
use corridor_core::camera::ImageSize;
use corridor_schema::{SynthFormat, SynthRanges};
use corridor_synth::{SynthParams, generate};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Png,
    Jpg,
}

#[derive(Debug, clap::Args)]
#[command(
    long_about = "Render synthetic corridor images whose vanishing point, median line and ω are known \
exactly: a pinhole camera (random height, pitch, roll, field of view, lateral offset and yaw) inside a \
textured box corridor (random width, height, floor, doors, posters, lights, people).\n\n\
Writes DIR/images/, DIR/annotations.jsonl (annotator `synth`: exact VP + median point and the four \
floor–wall/ceiling–wall edges; `unreliable` when the VP is outside the frame), DIR/truth.csv (pose and \
exact features), DIR/judgments.csv (the true turn direction of each unreliable image, 3 passes) and \
DIR/synth.json (these parameters). The same arguments give byte-identical files at any --threads.",
    after_help = "Examples:\n  corridor synth --out runs/synth --count 200 --seed 1 --size 320x240\n  \
corridor synth --out runs/synth_jpg --count 240 --seed 7 --format jpg --unreliable-share 0.1\n  \
corridor label runs/synth/annotations.jsonl --out runs/synth_labels.csv"
)]
pub struct Args {
    /// Output folder (created; must not already hold a run unless --overwrite)
    #[arg(long)]
    pub out: PathBuf,
    /// Number of images
    #[arg(long)]
    pub count: u32,
    /// Random seed: image i depends only on (seed, i)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Image size, WxH
    #[arg(long, value_parser = parse_size, default_value = "320x240")]
    pub size: [u32; 2],
    /// Share of unreliable images (VP outside the frame, large yaw): exactly round(F·N) of them
    #[arg(long, default_value_t = 0.1)]
    pub unreliable_share: f64,
    /// Image file format
    #[arg(long, value_enum, default_value = "png")]
    pub format: Format,
    /// JPEG quality 1..100 (with --format jpg)
    #[arg(long, default_value_t = 92)]
    pub jpeg_quality: u8,
    /// Anti-aliasing: each pixel averages S×S rays
    #[arg(long, default_value_t = corridor_synth::DEFAULT_SUPERSAMPLING)]
    pub supersampling: u32,
    /// Corridor width range, m, LOW,HIGH
    #[arg(long, value_parser = parse_point, default_value = "1.6,3.2")]
    pub corridor_width: [f64; 2],
    /// Corridor height range, m, LOW,HIGH
    #[arg(long, value_parser = parse_point, default_value = "2.4,3.2")]
    pub corridor_height: [f64; 2],
    /// Camera height range above the floor, m, LOW,HIGH
    #[arg(long, value_parser = parse_point, default_value = "0.6,1.4")]
    pub camera_height: [f64; 2],
    /// Camera pitch range, degrees (positive = looking down), LOW,HIGH
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, default_value = "-3,10")]
    pub pitch: [f64; 2],
    /// Camera roll range, degrees, LOW,HIGH
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, default_value = "-3,3")]
    pub roll: [f64; 2],
    /// Horizontal field-of-view range, degrees, LOW,HIGH
    #[arg(long, value_parser = parse_point, default_value = "55,75")]
    pub hfov: [f64; 2],
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Write into a folder that already holds a run (its files are replaced)
    #[arg(long)]
    pub overwrite: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let params = SynthParams {
        count: a.count,
        seed: a.seed,
        size: ImageSize::new(a.size[0], a.size[1]),
        unreliable_share: a.unreliable_share,
        format: match a.format {
            Format::Png => SynthFormat::Png,
            Format::Jpg => SynthFormat::Jpg,
        },
        jpeg_quality: a.jpeg_quality,
        supersampling: a.supersampling,
        ranges: SynthRanges {
            corridor_width_m: a.corridor_width,
            corridor_height_m: a.corridor_height,
            camera_height_m: a.camera_height,
            pitch_deg: a.pitch,
            roll_deg: a.roll,
            hfov_deg: a.hfov,
        },
    };
    params.validate()?;
    let threads = a.threads.count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let bar = ProgressBar::new(u64::from(a.count));
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} images ({per_sec}, eta {eta})")?
            .progress_chars("=> "),
    );
    let start = std::time::Instant::now();
    let summary = pool.install(|| generate(&params, &a.out, a.overwrite, &bar))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "wrote {} images ({} reliable, {} unreliable, {:.1} MB) to {} in {secs:.1} s ({:.1} images/s)",
        a.count,
        summary.reliable,
        summary.unreliable,
        summary.image_bytes as f64 / 1e6,
        a.out.display(),
        f64::from(a.count) / secs
    );
    Ok(ExitCode::SUCCESS)
}
