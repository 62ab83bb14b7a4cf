//! One closed-loop run: render (if asked) → controller → ω (limit, latency, NIL policy) →
//! unicycle integration, until the chair reaches the end, touches a wall, stalls or runs out of
//! time.

use super::chair::{ChairState, Mount};
use super::controller::{Controller, Decision, Observation};
use anyhow::Result;
use corridor_core::camera::ImageSize;
use corridor_core::control::OmegaCw;
use corridor_synth::{Scene, render, truth};
use image::RgbImage;
use std::collections::VecDeque;

/// What to do when the controller returns NIL (e.g. TVS found no vanishing point).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NilPolicy {
    /// Keep applying the last ω (0 before the first valid one).
    Hold,
    /// Stop the chair (ν = ω = 0) until a frame gives an ω; a stopped chair sees the same frame,
    /// so the run ends as stalled.
    Stop,
}

/// The simulation's constants.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Forward speed ν, m/s (the paper's ν* = 0.2).
    pub v_m_s: f64,
    /// Controller updates per second (the paper's ≈ 0.6 Hz).
    pub rate_hz: f64,
    /// Delay between a frame and its ω reaching the wheels, s.
    pub latency_s: f64,
    /// |ω| is clipped to this, rad/s.
    pub omega_limit: Option<f64>,
    pub on_nil: NilPolicy,
    /// Integration step, s.
    pub dt_s: f64,
    /// Camera image size (rendered only for controllers that look at images).
    pub size: ImageSize,
    /// The camera: level by default (pitch 0), as the law's interaction matrix assumes — with a
    /// pitched camera y_v ≠ 0 makes ρ ≠ 0, and an off-centre chair gets ω ≠ 0 even with l = 0.
    pub mount: Mount,
    /// Half the chair's width, m: it touches a wall when |x| + this ≥ corridor half-width.
    pub chair_half_width_m: f64,
    /// The run succeeds when the axle is this close to the end wall, m.
    pub goal_margin_m: f64,
    /// Give up after this many times the straight-line travel time.
    pub time_limit_factor: f64,
    /// Keep the camera image of every k-th control step (0 = none) for a frame strip.
    pub keep_frames_every: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            v_m_s: 0.2,
            rate_hz: 0.6,
            latency_s: 0.0,
            omega_limit: Some(0.6),
            on_nil: NilPolicy::Hold,
            dt_s: 0.05,
            size: ImageSize::new(320, 240),
            mount: Mount { ahead_m: 0.3, height_m: 0.5, pitch_rad: 0.0, hfov_rad: 60f64.to_radians() },
            chair_half_width_m: 0.33,
            goal_margin_m: 2.0,
            time_limit_factor: 3.0,
            keep_frames_every: 0,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    ReachedEnd,
    Collided,
    Stalled,
    TimedOut,
}

/// One integration step of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrajectoryPoint {
    pub t_s: f64,
    pub x_m: f64,
    pub z_m: f64,
    pub heading_rad: f64,
    /// ω applied during the step (clockwise-positive, after limit and latency).
    pub omega: f64,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub outcome: Outcome,
    pub trajectory: Vec<TrajectoryPoint>,
    pub control_steps: u32,
    pub nil_steps: u32,
    /// Control steps whose frame was unreliable (VP outside the frame or none).
    pub unreliable_steps: u32,
    pub frames: Vec<RgbImage>,
}

/// Drive one run from `start` down `scene`.
pub fn simulate(scene: &Scene, start: ChairState, cfg: &SimConfig, ctl: &mut dyn Controller) -> Result<RunResult> {
    let period = 1.0 / cfg.rate_hz;
    let travel = (scene.length_m - cfg.goal_margin_m - start.z_m).max(0.0) / cfg.v_m_s;
    let t_max = cfg.time_limit_factor * travel.max(10.0);
    let mut state = start;
    // Time is step · dt (not a running sum) so it stays exact at every step.
    let mut step = 0u64;
    let mut t = 0.0f64;
    let mut next_control = 0.0f64;
    // Commands on their way to the wheels: (time they take effect, ω, stop).
    let mut pending: VecDeque<(f64, OmegaCw, bool)> = VecDeque::new();
    let (mut applied, mut stopped) = (OmegaCw(0.0), false);
    let mut last_valid = OmegaCw(0.0);
    let mut out = RunResult {
        outcome: Outcome::TimedOut,
        trajectory: Vec::new(),
        control_steps: 0,
        nil_steps: 0,
        unreliable_steps: 0,
        frames: Vec::new(),
    };
    let hw = scene.width_m / 2.0;
    let limit = |w: OmegaCw| match cfg.omega_limit {
        Some(m) => OmegaCw(w.0.clamp(-m, m)),
        None => w,
    };
    loop {
        if t >= next_control - 1e-9 {
            next_control += period;
            let pose = state.camera_pose(&cfg.mount);
            let tr = truth(scene, &pose, cfg.size);
            let reliable = matches!(&tr, Ok(x) if x.reliable);
            let keep = cfg.keep_frames_every > 0 && (out.control_steps as usize).is_multiple_of(cfg.keep_frames_every);
            let image = (ctl.needs_image() || keep).then(|| render(scene, &pose, cfg.size));
            let obs = Observation { scene, pose: &pose, size: cfg.size, truth: &tr, image: image.as_ref() };
            let decision = ctl.decide(&obs)?;
            out.control_steps += 1;
            if !reliable {
                out.unreliable_steps += 1;
            }
            if let (true, Some(img)) = (keep, image) {
                out.frames.push(img);
            }
            let cmd = match decision {
                Decision::Omega(w) => {
                    last_valid = limit(w);
                    (last_valid, false)
                }
                Decision::Nil(_) => {
                    out.nil_steps += 1;
                    match cfg.on_nil {
                        NilPolicy::Hold => (last_valid, false),
                        NilPolicy::Stop => (OmegaCw(0.0), true),
                    }
                }
            };
            if cmd.1 && stopped && pending.is_empty() {
                // Stopped and still blind: the frame cannot change any more.
                out.outcome = Outcome::Stalled;
                break;
            }
            pending.push_back((t + cfg.latency_s, cmd.0, cmd.1));
        }
        while pending.front().is_some_and(|(at, ..)| *at <= t + 1e-9) {
            if let Some((_, w, s)) = pending.pop_front() {
                applied = w;
                stopped = s;
            }
        }
        let v = if stopped { 0.0 } else { cfg.v_m_s };
        out.trajectory.push(TrajectoryPoint {
            t_s: t,
            x_m: state.x_m,
            z_m: state.z_m,
            heading_rad: state.heading_rad,
            omega: applied.0,
        });
        if state.z_m >= scene.length_m - cfg.goal_margin_m {
            out.outcome = Outcome::ReachedEnd;
            break;
        }
        if state.x_m.abs() + cfg.chair_half_width_m >= hw || state.z_m <= cfg.chair_half_width_m {
            out.outcome = Outcome::Collided;
            break;
        }
        if t >= t_max {
            break;
        }
        state = state.step(v, if stopped { OmegaCw(0.0) } else { applied }, cfg.dt_s);
        step += 1;
        t = step as f64 * cfg.dt_s;
    }
    Ok(out)
}
