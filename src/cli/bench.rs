//! `corridor bench`: throughput of each stage on this machine, in images per second.
//!
//! Each stage's measurement lives with the stage (`synth::bench`, `corridor_augment::bench`, …);
//! this file runs it in a thread pool of the asked size and prints the figures.

use anyhow::Result;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    Augment,
    Tvs,
    Synth,
    Train,
    Infer,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "Figures are images per second on this machine. Examples:\n  \
corridor bench augment --threads 1\n  corridor bench synth --json\n  corridor bench tvs --threads 1 --compare-opencv")]
pub struct Args {
    /// Which stage to measure
    #[arg(value_enum)]
    pub stage: Stage,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Print one JSON object of img/s figures instead of a table
    #[arg(long)]
    pub json: bool,
    /// With `tvs`: also time OpenCV's LSD alone on one core on the same 640×480 images
    /// (python3 with opencv-python-headless; tvs/scripts/bench_opencv.py)
    #[arg(long)]
    pub compare_opencv: bool,
}

/// The 640×480 synth images of the TVS bench, with their intrinsics.
fn tvs_images(w: u32, h: u32, n: u32) -> Result<Vec<(image::RgbImage, corridor_core::camera::Intrinsics)>> {
    use rayon::prelude::*;
    let p = corridor_synth::SynthParams::new(n, 0x7715, corridor_core::camera::ImageSize::new(w, h));
    (0..n)
        .into_par_iter()
        .map(|i| {
            let it = corridor_synth::item(&p, i, true)?;
            Ok((it.image, it.truth.intrinsics))
        })
        .collect()
}

/// OpenCV's LSD (one thread) on TVS's 640×480 bench images, img/s: the images go to a
/// temporary folder as PNG, the script (embedded, so the binary needs no checkout) times them.
fn opencv_lsd_rate() -> Result<f64> {
    use anyhow::Context;
    let dir = std::env::temp_dir().join(format!("corridor-bench-opencv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let result = (|| -> Result<f64> {
        for (i, (img, _)) in tvs_images(640, 480, corridor_tvs::bench::VGA_IMAGES)?.iter().enumerate() {
            let p = dir.join(format!("{i:02}.png"));
            img.save(&p).with_context(|| format!("writing {}", p.display()))?;
        }
        let script = dir.join("bench_opencv.py");
        std::fs::write(&script, include_str!("../../tvs/scripts/bench_opencv.py"))?;
        let out = std::process::Command::new("python3")
            .arg(&script)
            .arg(&dir)
            .arg("--json")
            .output()
            .context("running python3 (needed for --compare-opencv)")?;
        if !out.status.success() {
            anyhow::bail!(
                "OpenCV LSD bench failed: {} (pip install opencv-python-headless)",
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).context("reading the OpenCV bench's JSON")?;
        v["opencv_lsd_img_s"].as_f64().ok_or_else(|| anyhow::anyhow!("the OpenCV bench printed no opencv_lsd_img_s"))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// One measured figure: a key (stable, used in `--json`) and images per second.
pub type Figure = (String, f64);

fn measure(stage: Stage) -> Result<Vec<Figure>> {
    match stage {
        Stage::Synth => corridor_synth::bench::measure(),
        // ResNet-18 at 224×224, random weights and inputs (corridor_trainer::bench).
        Stage::Train => {
            use corridor_trainer::{ModelKind, bench};
            Ok(vec![("train_b8".into(), bench::train_throughput(ModelKind::Resnet18, 224, 8, 12))])
        }
        Stage::Infer => {
            use corridor_trainer::{ModelKind, bench};
            Ok(vec![
                ("infer_b1".into(), bench::infer_throughput(ModelKind::Resnet18, 224, 1, 12)),
                ("infer_b8".into(), bench::infer_throughput(ModelKind::Resnet18, 224, 8, 3)),
            ])
        }
        Stage::Tvs => corridor_tvs::bench::measure(tvs_images),
        Stage::Augment => Ok(corridor_augment::bench()),
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let threads = a.threads.count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let mut figures = pool.install(|| measure(a.stage))?;
    if a.compare_opencv {
        if a.stage != Stage::Tvs {
            anyhow::bail!("--compare-opencv goes with `corridor bench tvs` only");
        }
        // Same images, same core count (one), right after TVS's own figures.
        let cv = opencv_lsd_rate()?;
        let tvs = figures.iter().find(|f| f.0 == "tvs_640x480_1thread").map_or(f64::NAN, |f| f.1);
        figures.push(("opencv_lsd_640x480_1thread".into(), cv));
        figures.push(("tvs_speedup_vs_opencv_lsd".into(), tvs / cv));
    }
    if a.json {
        let obj: serde_json::Map<String, serde_json::Value> =
            figures.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect();
        println!("{}", serde_json::Value::Object(obj));
    } else {
        println!("{:<24} {:>12}   ({threads} threads)", "figure", "img/s");
        for (k, v) in &figures {
            println!("{k:<24} {v:>12.1}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
