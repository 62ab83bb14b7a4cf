//! Per-run metrics and their summary across runs.

use super::sim::{Outcome, RunResult};
use serde::Serialize;

/// One row of `runs.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    pub run: u32,
    pub controller: String,
    pub outcome: Outcome,
    /// Reached the end without touching a wall.
    pub reached_end: bool,
    pub collided: bool,
    pub time_s: f64,
    pub corridor_width_m: f64,
    pub corridor_length_m: f64,
    pub start_x_m: f64,
    pub start_heading_deg: f64,
    /// Time-averaged |x| of the axle's midpoint from the centre line, m.
    pub mean_abs_lateral_m: f64,
    pub max_abs_lateral_m: f64,
    /// Time-averaged |heading error| to the corridor axis, degrees.
    pub mean_abs_heading_deg: f64,
    pub control_steps: u32,
    pub nil_steps: u32,
    pub unreliable_steps: u32,
}

impl RunMetrics {
    pub fn new(run: u32, controller: &str, width_m: f64, length_m: f64, r: &RunResult) -> RunMetrics {
        let tr = &r.trajectory;
        let n = tr.len().max(1) as f64;
        let first = tr.first();
        RunMetrics {
            run,
            controller: controller.to_string(),
            outcome: r.outcome,
            reached_end: r.outcome == Outcome::ReachedEnd,
            collided: r.outcome == Outcome::Collided,
            time_s: tr.last().map_or(0.0, |p| p.t_s),
            corridor_width_m: width_m,
            corridor_length_m: length_m,
            start_x_m: first.map_or(0.0, |p| p.x_m),
            start_heading_deg: first.map_or(0.0, |p| p.heading_rad.to_degrees()),
            mean_abs_lateral_m: tr.iter().map(|p| p.x_m.abs()).sum::<f64>() / n,
            max_abs_lateral_m: tr.iter().map(|p| p.x_m.abs()).fold(0.0, f64::max),
            mean_abs_heading_deg: tr.iter().map(|p| p.heading_rad.abs().to_degrees()).sum::<f64>() / n,
            control_steps: r.control_steps,
            nil_steps: r.nil_steps,
            unreliable_steps: r.unreliable_steps,
        }
    }
}

/// `summary.json`: the runs of one controller, summed up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub controller: String,
    pub runs: u32,
    pub reached_end: u32,
    pub collided: u32,
    pub stalled: u32,
    pub timed_out: u32,
    /// reached_end / runs.
    pub success_rate: f64,
    /// Mean time of the successful runs, s (null when none succeeded).
    pub mean_time_s: Option<f64>,
    pub mean_abs_lateral_m: f64,
    pub max_abs_lateral_m: f64,
    pub mean_abs_heading_deg: f64,
    pub nil_share: f64,
    pub seed: u64,
    pub rate_hz: f64,
    pub latency_s: f64,
    pub omega_limit: Option<f64>,
}

impl Summary {
    pub fn of(controller: &str, rows: &[RunMetrics], seed: u64, cfg: &super::sim::SimConfig) -> Summary {
        let n = rows.len().max(1) as f64;
        let count = |o: Outcome| rows.iter().filter(|r| r.outcome == o).count() as u32;
        let ok: Vec<&RunMetrics> = rows.iter().filter(|r| r.reached_end).collect();
        let steps: u32 = rows.iter().map(|r| r.control_steps).sum();
        Summary {
            controller: controller.to_string(),
            runs: rows.len() as u32,
            reached_end: ok.len() as u32,
            collided: count(Outcome::Collided),
            stalled: count(Outcome::Stalled),
            timed_out: count(Outcome::TimedOut),
            success_rate: ok.len() as f64 / n,
            mean_time_s: (!ok.is_empty()).then(|| ok.iter().map(|r| r.time_s).sum::<f64>() / ok.len() as f64),
            mean_abs_lateral_m: rows.iter().map(|r| r.mean_abs_lateral_m).sum::<f64>() / n,
            max_abs_lateral_m: rows.iter().map(|r| r.max_abs_lateral_m).fold(0.0, f64::max),
            mean_abs_heading_deg: rows.iter().map(|r| r.mean_abs_heading_deg).sum::<f64>() / n,
            nil_share: if steps == 0 {
                0.0
            } else {
                rows.iter().map(|r| r.nil_steps).sum::<u32>() as f64 / f64::from(steps)
            },
            seed,
            rate_hz: cfg.rate_hz,
            latency_s: cfg.latency_s,
            omega_limit: cfg.omega_limit,
        }
    }
}
