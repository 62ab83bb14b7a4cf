//! `corridor drive`: closed-loop simulation of the wheelchair in synthetic corridors.

use super::args::parse_size;
use anyhow::{Context, Result, bail};
use corridor_core::camera::ImageSize;
use corridor_core::control::{Gains, OmegaCw};
use corridor_drive::controller::{ModelController, TvsController};
use corridor_drive::{
    Controller, CourseRanges, DriveParams, GtController, LabelController, Mount, NilPolicy, SimConfig, drive_all,
    write_outputs,
};
use corridor_tvs::TvsConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// What to do when the controller returns NIL (maps onto [`NilPolicy`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NilPolicyArg {
    /// Keep applying the last ω (0 before the first valid one).
    Hold,
    /// Stop the chair (ν = ω = 0) until a frame gives an ω; a stopped chair sees the same frame,
    /// so the run ends as stalled.
    Stop,
}

#[derive(Debug, clap::Args)]
#[command(
    long_about = "Drive a virtual wheelchair down synthetic corridors (the synth renderer) at a constant \
speed, the controller updating ω at --rate Hz from each camera frame. Each run starts at a random \
lateral offset and heading (up to --max-start-heading degrees to the corridor axis) in a random \
corridor; it succeeds when the chair reaches the end without touching a wall.\n\n\
Controllers: `gt` applies the control law (paper eq. 1–4, pseudo-inverse) to the exact features in \
normalized image coordinates, with h = the camera height and l = --l (l > 0: the camera ahead of \
the axle, which also corrects the lateral offset; l = 0 aligns the heading only). `tvs` runs the \
line-segment baseline on each rendered frame (NIL ⇒ --on-nil), `model:RUN` a trained CNN; both \
output paper-unit ω (l = 0: heading only), scaled by --omega-scale. `label` is a perfect CNN: the \
frame's exact training label (truth.csv's paper-unit ω) scaled the same way — the ceiling of \
`model:RUN` under the same settings.\n\n\
Prints one summary line (runs that reached the end, collided, stalled, timed out). With --out DIR \
it also writes DIR/runs.csv (one row of metrics per run), DIR/summary.json, DIR/trajectories.csv, \
DIR/trajectories.png (top-down, one panel per run: green reached the end, red touched a wall, \
orange stalled, grey timed out; the lateral axis is stretched) and, with --frames K, DIR/frames.png \
(every K-th camera frame of run 0).",
    after_help = "Examples:\n  corridor drive --controller gt --runs 50 --seed 1 --out runs/drive_gt\n  \
corridor drive --controller gt --l 0 --rate 2 --latency 0.5 --out runs/drive_l0 --frames 5\n  \
corridor drive --controller tvs --runs 10 --on-nil hold --out runs/drive_tvs\n  \
corridor drive --controller model:runs/paper --runs 10 --out runs/drive_cnn\n  \
corridor drive --controller model:models/synth --runs 20 --seed 31        # the summary line only"
)]
pub struct Args {
    /// Which controller drives: `gt` (exact features), `label` (the exact training label, a
    /// perfect CNN), `tvs` (the line-segment baseline on each frame) or `model:RUN` (a run folder
    /// of `corridor train`)
    #[arg(long, default_value = "gt")]
    pub controller: String,
    /// tvs and model: multiply their ω (paper units, ≈ 3.4·tan(heading) at 320 px / 60°) by this
    /// before it reaches the wheels; at 0.6 Hz the loop needs a gain below ≈ 1.2 per second
    #[arg(long, default_value_t = 0.2)]
    pub omega_scale: f64,
    /// Number of runs (each in its own corridor)
    #[arg(long, default_value_t = 50)]
    pub runs: u32,
    /// Random seed: run i depends only on (seed, i)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Controller updates per second
    #[arg(long, default_value_t = 0.6)]
    pub rate: f64,
    /// Actuation latency: seconds between a frame and its ω reaching the wheels
    #[arg(long, default_value_t = 0.0)]
    pub latency: f64,
    /// Largest |ω|, rad/s (0 = no limit)
    #[arg(long, default_value_t = 0.6)]
    pub omega_limit: f64,
    /// When the controller gives no ω (NIL): hold the last ω or stop the chair
    #[arg(long, value_enum, default_value = "hold")]
    pub on_nil: NilPolicyArg,
    /// Forward speed ν, m/s
    #[arg(long, default_value_t = 0.2)]
    pub speed: f64,
    /// Camera distance ahead of the wheel axle, m (the law's l)
    #[arg(long = "l", default_value_t = 0.3, allow_hyphen_values = true)]
    pub l: f64,
    /// Error gain λ of the gt controller (normalized units)
    #[arg(long, default_value_t = 0.8)]
    pub lambda: f64,
    /// Camera height, m (also the law's h for gt)
    #[arg(long, default_value_t = 0.5)]
    pub camera_height: f64,
    /// Largest |starting heading| to the corridor axis, degrees
    #[arg(long, default_value_t = 60.0)]
    pub max_start_heading: f64,
    /// Camera image size, WxH (rendered for image-based controllers and --frames)
    #[arg(long, value_parser = parse_size, default_value = "320x240")]
    pub size: [u32; 2],
    /// Keep every K-th camera frame of run 0 and write frames.png
    #[arg(long, default_value_t = 0)]
    pub frames: usize,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// Output folder for runs.csv, summary.json, trajectories.csv/png (and frames.png); without
    /// it only the summary line is printed (the score needs no folder)
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    for (name, v, ok, range) in [
        ("--rate", a.rate, a.rate > 0.0 && a.rate <= 100.0, "(0, 100] Hz"),
        ("--latency", a.latency, a.latency >= 0.0 && a.latency <= 60.0, "[0, 60] s"),
        ("--omega-limit", a.omega_limit, a.omega_limit >= 0.0, "≥ 0 rad/s"),
        ("--speed", a.speed, a.speed > 0.0 && a.speed <= 5.0, "(0, 5] m/s"),
        ("--camera-height", a.camera_height, a.camera_height > 0.05 && a.camera_height < 2.3, "(0.05, 2.3) m"),
        ("--max-start-heading", a.max_start_heading, (0.0..=90.0).contains(&a.max_start_heading), "[0, 90]°"),
        ("--l", a.l, a.l.abs() <= 2.0, "[-2, 2] m"),
        ("--lambda", a.lambda, a.lambda > 0.0, "> 0"),
        ("--omega-scale", a.omega_scale, a.omega_scale > 0.0, "> 0"),
    ] {
        if !ok || !v.is_finite() {
            bail!("{name} = {v} is out of range: it must be finite and in {range}");
        }
    }
    if a.runs == 0 {
        bail!("--runs must be at least 1");
    }
    if a.frames > 0 && a.out.is_none() {
        bail!("--frames {} writes DIR/frames.png: give --out DIR too", a.frames);
    }
    let mount = Mount { ahead_m: a.l, height_m: a.camera_height, ..SimConfig::default().mount };
    let sim = SimConfig {
        v_m_s: a.speed,
        rate_hz: a.rate,
        latency_s: a.latency,
        omega_limit: (a.omega_limit > 0.0).then_some(a.omega_limit),
        on_nil: match a.on_nil {
            NilPolicyArg::Hold => NilPolicy::Hold,
            NilPolicyArg::Stop => NilPolicy::Stop,
        },
        size: ImageSize::new(a.size[0], a.size[1]),
        mount,
        keep_frames_every: a.frames,
        ..SimConfig::default()
    };
    let course = CourseRanges { max_start_heading_deg: a.max_start_heading, ..CourseRanges::default() };
    let params = DriveParams { runs: a.runs, seed: a.seed, sim, course };
    let gains = Gains { lambda: a.lambda, h: a.camera_height, l: a.l, w: 0.0, v_star: a.speed };
    let max_turn = OmegaCw(if a.omega_limit > 0.0 { a.omega_limit } else { 0.6 });
    let scale = a.omega_scale;
    let make: Box<dyn Fn() -> Result<Box<dyn Controller>> + Sync> = match a.controller.as_str() {
        "gt" => Box::new(move || Ok(Box::new(GtController { gains, max_turn }) as Box<dyn Controller>)),
        "label" => {
            Box::new(move || Ok(Box::new(LabelController { omega_scale: scale, max_turn }) as Box<dyn Controller>))
        }
        "tvs" => Box::new(move || {
            Ok(Box::new(TvsController { config: TvsConfig::default(), omega_scale: scale }) as Box<dyn Controller>)
        }),
        other => match other.strip_prefix("model:") {
            Some(run) if !run.is_empty() => {
                let predictor = Arc::new(
                    corridor_trainer::Predictor::load(Path::new(run))
                        .with_context(|| format!("loading the model of run {run}"))?,
                );
                let name = other.to_string();
                Box::new(move || {
                    Ok(Box::new(ModelController {
                        name: name.clone(),
                        predictor: predictor.clone(),
                        omega_scale: scale,
                    }) as Box<dyn Controller>)
                })
            }
            _ => bail!("unknown --controller `{other}` (use gt, label, tvs or model:RUN_DIR)"),
        },
    };
    let threads = a.threads.count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let out = pool.install(|| drive_all(&params, make.as_ref()))?;
    if let Some(dir) = &a.out {
        write_outputs(dir, &out)?;
        corridor_eval::report::trajectories::write_drive_plots(dir, &out, params.sim.goal_margin_m)?;
        eprintln!("wrote {}", dir.display());
    }
    let s = &out.summary;
    println!(
        "{}: {}/{} runs reached the end ({:.0} %), {} collided, {} stalled, {} timed out; mean |lateral| {:.3} m, \
mean |heading| {:.1}°",
        s.controller,
        s.reached_end,
        s.runs,
        100.0 * s.success_rate,
        s.collided,
        s.stalled,
        s.timed_out,
        s.mean_abs_lateral_m,
        s.mean_abs_heading_deg
    );
    Ok(ExitCode::SUCCESS)
}
