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
corridor bench augment --threads 1\n  corridor bench synth --json\n  corridor bench tvs --threads 1 --compare-opencv --repeat 5   # ratio: median of 5 paired runs\n  \
corridor bench infer --threads 2 --compare-torch --repeat 3   # beside PyTorch, median of 3\n  \
corridor bench train --threads 2 --onednn --compare-torch      # convolutions on oneDNN (train --device onednn)\n\n\
--compare-torch runs trainer/scripts/bench_torch.py (a copy is built into corridor) with the same model, \
batch sizes and threads after each corridor measurement; it needs `pip install torch torchvision`.")]
pub struct Args {
    /// Which stage to measure
    #[arg(value_enum)]
    pub stage: Stage,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Print one JSON object of img/s figures instead of a table
    #[arg(long)]
    pub json: bool,
    /// train/infer: measure PyTorch too (same model, batches and threads), right after corridor
    #[arg(long)]
    pub compare_torch: bool,
    /// Run the measurement N times (corridor then PyTorch or OpenCV, back to back) and report the median
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub repeat: usize,
    /// train: run the convolutions on oneDNN, PyTorch's CPU kernels, as `train --device onednn`
    /// does, instead of the built-in im2col + GEMM (needs `apt install libdnnl2`)
    #[arg(long)]
    pub onednn: bool,
    /// The Python interpreter that has torch and torchvision
    #[arg(long, default_value = "python3", value_name = "PATH")]
    pub python: String,
    /// With `tvs`: also time OpenCV's LSD alone on one core on the same 640×480 images
    /// (python3 with opencv-python-headless; tvs/scripts/bench_opencv.py)
    #[arg(long)]
    pub compare_opencv: bool,
}

/// PyTorch's side of the comparison (issue 18), built in so any working directory works.
const BENCH_TORCH_PY: &str = include_str!("../../trainer/scripts/bench_torch.py");

/// Run bench_torch.py for `stage` on `threads` threads: its figures and torch's version.
fn measure_torch(python: &str, stage: Stage, threads: usize) -> Result<(Vec<Figure>, String)> {
    use anyhow::Context;
    use std::io::Write;
    let name = match stage {
        Stage::Train => "train",
        Stage::Infer => "infer",
        _ => anyhow::bail!("--compare-torch applies to `bench train` and `bench infer`"),
    };
    let mut child = std::process::Command::new(python)
        .args(["-", name, "--threads", &threads.to_string(), "--json"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {python} for --compare-torch"))?;
    child.stdin.take().context("stdin of python")?.write_all(BENCH_TORCH_PY.as_bytes())?;
    let out = child.wait_with_output()?;
    if !out.status.success() {
        anyhow::bail!(
            "bench_torch.py failed ({}): {}\n(install with `pip install torch torchvision`)",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .with_context(|| format!("bench_torch.py printed no JSON: {}", String::from_utf8_lossy(&out.stdout)))?;
    let version = v["torch_version"].as_str().unwrap_or("?").to_string();
    let figures = v
        .as_object()
        .map(|m| m.iter().filter_map(|(k, x)| x.as_f64().map(|f| (k.clone(), f))).collect())
        .unwrap_or_default();
    Ok((figures, version))
}

/// The CPU's name and the vector extensions the kernels can use (README table header).
fn cpu_line() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split(':').nth(1)))
        .map_or_else(|| std::env::consts::ARCH.to_string(), |m| m.trim().to_string());
    let flags: Vec<&str> = info.lines().find(|l| l.starts_with("flags")).map_or(Vec::new(), |l| {
        l.split_whitespace().filter(|f| ["avx2", "fma", "avx512f", "avx512bw", "amx_tile"].contains(f)).collect()
    });
    format!("{model}; {}", flags.join(" "))
}

/// The median of each figure over repeated runs (figures keep their first run's order).
fn medians(runs: &[Vec<Figure>]) -> Vec<Figure> {
    let Some(first) = runs.first() else { return Vec::new() };
    first
        .iter()
        .map(|(k, _)| {
            let mut v: Vec<f64> =
                runs.iter().filter_map(|r| r.iter().find(|(rk, _)| rk == k).map(|(_, x)| *x)).collect();
            v.sort_by(f64::total_cmp);
            let m = if v.len() % 2 == 1 { v[v.len() / 2] } else { (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0 };
            (k.clone(), m)
        })
        .collect()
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

/// OpenCV's LSD (one thread) on TVS's 640×480 bench images: the images go once to a temporary
/// folder as PNG (removed on drop), the script (embedded, so the binary needs no checkout)
/// times them in [`OpencvLsd::rate`], img/s.
struct OpencvLsd {
    dir: std::path::PathBuf,
}

impl OpencvLsd {
    fn new() -> Result<Self> {
        use anyhow::Context;
        let dir = std::env::temp_dir().join(format!("corridor-bench-opencv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let bench = OpencvLsd { dir };
        for (i, (img, _)) in tvs_images(640, 480, corridor_tvs::bench::VGA_IMAGES)?.iter().enumerate() {
            let p = bench.dir.join(format!("{i:02}.png"));
            img.save(&p).with_context(|| format!("writing {}", p.display()))?;
        }
        std::fs::write(bench.dir.join("bench_opencv.py"), include_str!("../../tvs/scripts/bench_opencv.py"))?;
        Ok(bench)
    }

    fn rate(&self) -> Result<f64> {
        use anyhow::Context;
        let out = std::process::Command::new("python3")
            .arg(self.dir.join("bench_opencv.py"))
            .arg(&self.dir)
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
    }
}

impl Drop for OpencvLsd {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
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
    if a.repeat == 0 {
        anyhow::bail!("--repeat must be at least 1");
    }
    if a.compare_opencv && a.stage != Stage::Tvs {
        anyhow::bail!("--compare-opencv goes with `corridor bench tvs` only");
    }
    if a.onednn {
        if a.stage != Stage::Train {
            // Inference runs on corridor's own engine (BN folded, NHWC), not burn's convolutions.
            anyhow::bail!("--onednn applies to `bench train` only");
        }
        corridor_trainer::DeviceChoice::Onednn.device()?;
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let opencv = if a.compare_opencv { Some(OpencvLsd::new()?) } else { None };
    let (mut ours, mut torch, mut torch_version) = (Vec::new(), Vec::new(), None);
    for _ in 0..a.repeat {
        let mut run = pool.install(|| measure(a.stage))?;
        if a.compare_torch {
            let (f, v) = measure_torch(&a.python, a.stage, threads)?;
            torch.push(f);
            torch_version = Some(v);
        }
        if let Some(opencv) = &opencv {
            // Same images, same core count (one), right after this run's TVS figures: the
            // machine's speed drifts by tens of percent over minutes, so each run gets its own
            // OpenCV figure and ratio, and the ratio reported is the median of the runs' ratios.
            let cv = opencv.rate()?;
            let tvs = run.iter().find(|f| f.0 == "tvs_640x480_1thread").map_or(f64::NAN, |f| f.1);
            run.push(("opencv_lsd_640x480_1thread".into(), cv));
            run.push(("tvs_speedup_vs_opencv_lsd".into(), tvs / cv));
        }
        ours.push(run);
    }
    let mut figures = medians(&ours);
    if a.compare_opencv && a.repeat > 1 {
        let ratios = ours.iter().filter_map(|r| r.iter().find(|f| f.0 == "tvs_speedup_vs_opencv_lsd").map(|f| f.1));
        let (lo, hi) = ratios.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
        figures.push(("tvs_speedup_vs_opencv_lsd_lowest".into(), lo));
        figures.push(("tvs_speedup_vs_opencv_lsd_highest".into(), hi));
    }
    let torch = medians(&torch);
    let runs = if a.repeat > 1 { format!(", median of {} runs", a.repeat) } else { String::new() };
    if a.json {
        let mut obj: serde_json::Map<String, serde_json::Value> =
            figures.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect();
        for (k, v) in &torch {
            obj.insert(format!("torch_{k}"), serde_json::json!(v));
        }
        println!("{}", serde_json::Value::Object(obj));
    } else if let Some(version) = torch_version {
        println!("{}", cpu_line());
        println!(
            "{:<24} {:>12} {:>14} {:>7}   ({threads} threads{runs}, torch {version})",
            "figure", "corridor", "pytorch", "ratio"
        );
        for (k, v) in &figures {
            let t = torch.iter().find(|(tk, _)| tk == k).map_or(f64::NAN, |(_, t)| *t);
            println!("{k:<24} {v:>12.1} {t:>14.1} {:>6.2}x", v / t);
        }
    } else {
        println!("{:<24} {:>12}   ({threads} threads{runs})", "figure", "img/s");
        for (k, v) in &figures {
            println!("{k:<24} {v:>12.1}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
