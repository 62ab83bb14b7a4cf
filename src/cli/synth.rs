//! `corridor synth`: render synthetic corridors with exact ground truth.

use super::args::{parse_point, parse_size};
use anyhow::Result;
use corridor_core::camera::ImageSize;
use corridor_schema::{SynthFormat, SynthRanges};
use corridor_synth::real::{Domain, Family};
use corridor_synth::write::LookKind;
use corridor_synth::{SynthParams, generate};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Png,
    Jpg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LookArg {
    /// Textured box corridors (issue 3; what sample_data/ holds)
    Classic,
    /// Domain randomization towards real photos: glossy floors, glass, clutter, people, lens
    Realistic,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FamilyArg {
    All,
    A,
    B,
}

#[derive(Debug, clap::Args)]
#[command(
    long_about = "Render synthetic corridor images whose vanishing point, median line and ω are known \
exactly: a pinhole camera (random height, pitch, roll, field of view, lateral offset and yaw) inside a \
textured box corridor (random width, height, floor, doors, posters, lights, people). With --look \
realistic: glossy floors, glass walls and windows, lockers, benches, plants, side openings, stairs, \
people, exposed ceilings, mixed lights, bloom and the camera's marks (auto exposure, white balance, \
vignetting, barrel distortion, defocus, noise), each a chance or range set with --set and recorded \
in synth.json (docs/synth.md).\n\n\
Writes DIR/images/, DIR/annotations.jsonl (annotator `synth`: exact VP + median point and the four \
floor–wall/ceiling–wall edges; `unreliable` when the VP is outside the frame), DIR/truth.csv (pose and \
exact features), DIR/judgments.csv (the true turn direction of each unreliable image, 3 passes) and \
DIR/synth.json (these parameters). The same arguments give byte-identical files at any --threads.",
    after_help = "Examples:\n  corridor synth --out runs/synth --count 200 --seed 1 --size 320x240\n  \
corridor synth --out runs/synth_jpg --count 240 --seed 7 --format jpg --unreliable-share 0.1\n  \
corridor synth --out runs/real --count 2000 --seed 1 --look realistic --set people=0.8 --set glossy_floor=0.7\n  \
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
    /// Look of the corridors
    #[arg(long, value_enum, default_value = "classic")]
    pub look: LookArg,
    /// Realistic look: draw every categorical choice (patterns, palettes, lights, clutter
    /// kinds) from half `a`, half `b` or all of them (held-out-look tests)
    #[arg(long, value_enum, default_value = "all")]
    pub family: FamilyArg,
    /// Realistic look: set one element's chance or range, NAME=VALUE or NAME=LOW,HIGH
    /// (repeatable; names and defaults in docs/synth.md, all recorded in synth.json)
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Corridor width range, m, LOW,HIGH [classic 1.6,3.2; realistic 1.5,6]
    #[arg(long, value_parser = parse_point)]
    pub corridor_width: Option<[f64; 2]>,
    /// Corridor height range, m, LOW,HIGH [classic 2.4,3.2; realistic 2.4,4.5]
    #[arg(long, value_parser = parse_point)]
    pub corridor_height: Option<[f64; 2]>,
    /// Camera height range above the floor, m, LOW,HIGH [classic 0.6,1.4; realistic 0.45,1.8]
    #[arg(long, value_parser = parse_point)]
    pub camera_height: Option<[f64; 2]>,
    /// Camera pitch range, degrees (positive = looking down), LOW,HIGH [classic -3,10; realistic -12,12]
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub pitch: Option<[f64; 2]>,
    /// Camera roll range, degrees, LOW,HIGH [classic -3,3; realistic -4,4]
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub roll: Option<[f64; 2]>,
    /// Horizontal field-of-view range, degrees, LOW,HIGH [classic 55,75; realistic 45,80]
    #[arg(long, value_parser = parse_point)]
    pub hfov: Option<[f64; 2]>,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Replace the run in a folder that already holds one (it must have synth.json): its
    /// images, journal and tables are replaced as a whole; files synth did not write are kept
    #[arg(long)]
    pub overwrite: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let look = match a.look {
        LookArg::Classic => LookKind::Classic,
        LookArg::Realistic => LookKind::Realistic,
    };
    let defaults = if look == LookKind::Realistic { SynthParams::realistic_ranges() } else { SynthRanges::default() };
    let mut domain = Domain {
        family: match a.family {
            FamilyArg::All => Family::All,
            FamilyArg::A => Family::A,
            FamilyArg::B => Family::B,
        },
        ..Domain::default()
    };
    if look == LookKind::Classic && (a.family != FamilyArg::All || !a.set.is_empty()) {
        anyhow::bail!("--family and --set apply to --look realistic only");
    }
    for s in &a.set {
        domain.set(s).map_err(anyhow::Error::msg)?;
    }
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
            corridor_width_m: a.corridor_width.unwrap_or(defaults.corridor_width_m),
            corridor_height_m: a.corridor_height.unwrap_or(defaults.corridor_height_m),
            camera_height_m: a.camera_height.unwrap_or(defaults.camera_height_m),
            pitch_deg: a.pitch.unwrap_or(defaults.pitch_deg),
            roll_deg: a.roll.unwrap_or(defaults.roll_deg),
            hfov_deg: a.hfov.unwrap_or(defaults.hfov_deg),
        },
        look,
        domain,
    };
    params.validate()?;
    let threads = a.threads.count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let bar = super::args::image_bar(a.count as usize)?;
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
