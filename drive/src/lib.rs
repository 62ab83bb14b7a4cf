//! Closed-loop simulation (issue 10): a virtual wheelchair drives down synthetic corridors at
//! constant speed, a controller turning each camera frame (or, for the ground truth, the exact
//! geometry) into ω at ≈ 0.6 Hz, as in the paper's driving experiments.
//!
//! - [`chair`]: the unicycle and the camera mount;
//! - [`controller`]: the [`Controller`] trait and the ground-truth controller;
//! - [`course`]: each run's corridor and start, seeded by (seed, run);
//! - [`sim`]: one run; [`metrics`]: per-run metrics and the summary. The pictures
//!   (trajectories.png, frames.png) are drawn by corridor-eval's `report::trajectories`.
//!
//! Must never depend on: plotters (pictures belong to corridor-eval), clap, the annotator.

pub mod chair;
pub mod controller;
pub mod course;
pub mod metrics;
pub mod sim;

pub use chair::{ChairState, Mount};
pub use controller::{Controller, Decision, GtController, LabelController, Observation};
pub use course::{CourseRanges, sample_course};
pub use metrics::{RunMetrics, Summary};
pub use sim::{NilPolicy, Outcome, RunResult, SimConfig, simulate};

use anyhow::{Context, Result};
use corridor_schema::io::{write_atomic, write_csv_atomic};
use rayon::prelude::*;
use std::path::Path;

/// What to drive.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveParams {
    pub runs: u32,
    pub seed: u64,
    pub sim: SimConfig,
    pub course: CourseRanges,
}

/// All runs of one controller.
#[derive(Debug, Clone)]
pub struct DriveOutput {
    pub controller: String,
    pub rows: Vec<RunMetrics>,
    pub summary: Summary,
    /// (corridor width, corridor length, result) per run.
    pub runs: Vec<(f64, f64, RunResult)>,
}

/// Drive every run, in parallel; `make` builds a fresh controller for each run (controllers
/// keep state, e.g. the last ω). Run i depends only on (seed, i), so the output is the same at
/// any thread count.
pub fn drive_all(p: &DriveParams, make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync)) -> Result<DriveOutput> {
    let results: Vec<(String, f64, f64, RunResult)> = (0..p.runs)
        .into_par_iter()
        .map(|i| {
            let (scene, start) = sample_course(p.seed, i, &p.course, p.sim.chair_half_width_m);
            let mut ctl = make()?;
            // Only run 0 keeps camera frames (for the frame strip).
            let sim =
                SimConfig { keep_frames_every: if i == 0 { p.sim.keep_frames_every } else { 0 }, ..p.sim.clone() };
            let r = simulate(&scene, start, &sim, ctl.as_mut()).with_context(|| format!("run {i}"))?;
            Ok((ctl.name(), scene.width_m, scene.length_m, r))
        })
        .collect::<Result<_>>()?;
    let controller = results.first().map_or_else(String::new, |r| r.0.clone());
    let rows: Vec<RunMetrics> =
        results.iter().enumerate().map(|(i, (name, w, l, r))| RunMetrics::new(i as u32, name, *w, *l, r)).collect();
    let summary = Summary::of(&controller, &rows, p.seed, &p.sim);
    Ok(DriveOutput { controller, rows, summary, runs: results.into_iter().map(|(_, w, l, r)| (w, l, r)).collect() })
}

/// One row of `trajectories.csv`.
#[derive(serde::Serialize)]
struct TrajectoryRow {
    run: u32,
    t_s: f64,
    x_m: f64,
    z_m: f64,
    heading_rad: f64,
    omega: f64,
}

/// Write `runs.csv`, `trajectories.csv` and `summary.json` into `out`.
///
/// A folder of an earlier drive is reused, so its `frames.png` goes first: a run without
/// `--frames` would otherwise leave the earlier run's camera strip beside this run's results.
pub fn write_outputs(out: &Path, d: &DriveOutput) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let stale = out.join("frames.png");
    if stale.is_file() {
        std::fs::remove_file(&stale).with_context(|| format!("removing the earlier drive's {}", stale.display()))?;
    }
    write_csv_atomic(&out.join("runs.csv"), &d.rows)?;
    let traj: Vec<TrajectoryRow> = d
        .runs
        .iter()
        .enumerate()
        .flat_map(|(i, (_, _, r))| {
            r.trajectory.iter().map(move |p| TrajectoryRow {
                run: i as u32,
                t_s: p.t_s,
                x_m: p.x_m,
                z_m: p.z_m,
                heading_rad: p.heading_rad,
                omega: p.omega,
            })
        })
        .collect();
    write_csv_atomic(&out.join("trajectories.csv"), &traj)?;
    let mut json = serde_json::to_string_pretty(&d.summary)?;
    json.push('\n');
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_core::control::{Gains, OmegaCw};

    fn gt(l: f64) -> impl Fn() -> Result<Box<dyn Controller>> + Sync {
        move || {
            let gains = Gains { lambda: 0.8, h: 0.5, l, w: 0.0, v_star: 0.2 };
            Ok(Box::new(GtController { gains, max_turn: OmegaCw(0.6) }) as Box<dyn Controller>)
        }
    }

    fn params(runs: u32, seed: u64, l: f64) -> DriveParams {
        let mut sim = SimConfig::default();
        sim.mount.ahead_m = l;
        DriveParams { runs, seed, sim, course: CourseRanges::default() }
    }

    /// Issue 10's acceptance: with the exact features and l > 0, ≥ 95 % of 50 seeded runs
    /// (starting headings up to 60°, offsets up to 60 % of the free half-width) reach the end
    /// without touching a wall. No image is rendered for the GT controller.
    #[test]
    fn gt_with_camera_ahead_of_the_axle_reaches_the_end_in_95_percent_of_50_runs() {
        let out = drive_all(&params(50, 11, 0.3), &gt(0.3)).unwrap();
        let s = &out.summary;
        assert!(s.reached_end >= 48, "{s:?}");
        assert_eq!(s.reached_end + s.collided + s.stalled + s.timed_out, 50);
        // Reaching the end includes ending near the centre line: l > 0 corrects the offset.
        for (r, (_, _, run)) in out.rows.iter().zip(&out.runs) {
            if r.reached_end {
                let last = run.trajectory.last().unwrap();
                assert!(last.x_m.abs() < 0.15, "run {}: ended {:.3} m off centre", r.run, last.x_m);
            }
        }
    }

    fn one_run(start: ChairState, l: f64) -> RunResult {
        let scene = corridor_synth::Scene {
            width_m: 3.0,
            height_m: 2.6,
            length_m: 40.0,
            look: corridor_synth::Look::plain([0.2; 3], [0.8; 3], [0.5; 3]),
            occluders: vec![],
        };
        let p = params(1, 0, l);
        simulate(&scene, start, &p.sim, gt(l)().unwrap().as_mut()).unwrap()
    }

    /// With l = 0 the law aligns the heading but leaves the lateral offset alone (DESIGN §2).
    #[test]
    fn with_l_zero_the_heading_converges_and_the_offset_stays() {
        let r = one_run(ChairState { x_m: 0.0, z_m: 1.5, heading_rad: 25f64.to_radians() }, 0.0);
        assert_eq!(r.outcome, Outcome::ReachedEnd);
        let late: Vec<_> = r.trajectory.iter().filter(|p| p.t_s > 60.0).collect();
        assert!(!late.is_empty());
        assert!(late.iter().all(|p| p.heading_rad.abs() < 1f64.to_radians()), "heading did not converge");
        let drifted = late[0].x_m;
        assert!(drifted.abs() > 0.05, "heading 25° left must drift left before aligning: {drifted}");
        let last = r.trajectory.last().unwrap();
        assert!((last.x_m - drifted).abs() < 0.05, "l = 0 must not correct the offset: {drifted} → {}", last.x_m);

        // Off-centre but heading straight: ω = 0 all the way with l = 0; corrected with l > 0.
        let straight = ChairState { x_m: 0.4, z_m: 1.5, heading_rad: 0.0 };
        let r0 = one_run(straight, 0.0);
        assert!(r0.trajectory.iter().all(|p| p.omega.abs() < 1e-9 && (p.x_m - 0.4).abs() < 1e-9));
        let r1 = one_run(straight, 0.3);
        assert!(r1.trajectory.last().unwrap().x_m.abs() < 0.05);
    }

    #[test]
    fn the_same_seed_gives_the_same_trajectories_at_any_thread_count() {
        let p = params(4, 5, 0.3);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| drive_all(&p, &gt(0.3))).unwrap();
        let b = two.install(|| drive_all(&p, &gt(0.3))).unwrap();
        for ((_, _, x), (_, _, y)) in a.runs.iter().zip(&b.runs) {
            assert_eq!(x.trajectory, y.trajectory);
        }
        let c = drive_all(&params(4, 6, 0.3), &gt(0.3)).unwrap();
        assert_ne!(a.runs[0].2.trajectory, c.runs[0].2.trajectory);
    }

    /// The TVS controller sees rendered frames: from a straight start in a plain, high-contrast
    /// corridor it finds the floor–wall edges and drives to the end.
    #[test]
    fn tvs_drives_on_rendered_frames() {
        let scene = corridor_synth::Scene {
            width_m: 2.4,
            height_m: 2.6,
            length_m: 8.0,
            look: corridor_synth::Look::plain([0.15; 3], [0.85; 3], [0.5; 3]),
            occluders: vec![],
        };
        let cfg = SimConfig { size: corridor_core::camera::ImageSize::new(160, 120), ..SimConfig::default() };
        let start = ChairState { x_m: 0.1, z_m: 1.5, heading_rad: 5f64.to_radians() };
        let mut ctl = controller::TvsController { config: corridor_tvs::TvsConfig::default(), omega_scale: 0.2 };
        let r = simulate(&scene, start, &cfg, &mut ctl).unwrap();
        assert!(r.control_steps > 5);
        assert!(r.nil_steps < r.control_steps, "TVS found the corridor in no frame");
        assert_eq!(r.outcome, Outcome::ReachedEnd);
        // Heading 5° left: the first command turns right.
        assert!(r.trajectory.iter().find(|p| p.omega != 0.0).is_some_and(|p| p.omega > 0.0));
    }

    /// A controller that never sees anything.
    struct Blind;
    impl Controller for Blind {
        fn name(&self) -> String {
            "blind".into()
        }
        fn needs_image(&self) -> bool {
            false
        }
        fn decide(&mut self, _: &Observation<'_>) -> Result<Decision> {
            Ok(Decision::Nil("no features".into()))
        }
    }

    /// The label controller answers the frame's truth.csv ω times the scale, turning towards the
    /// corridor's axis, and turns back at `max_turn` when the camera faces away.
    #[test]
    fn the_label_controller_is_the_frames_exact_label_scaled() {
        let scene = sample_course(1, 0, &CourseRanges::default(), 0.33).0;
        let cfg = SimConfig::default();
        let mut ctl = LabelController { omega_scale: 0.2, max_turn: OmegaCw(0.6) };
        for (heading_deg, expect_turn_back) in [(30.0f64, false), (120.0, true)] {
            let state = ChairState { x_m: 0.2, z_m: 2.0, heading_rad: heading_deg.to_radians() };
            let pose = state.camera_pose(&cfg.mount);
            let tr = corridor_synth::truth::truth(&scene, &pose, cfg.size);
            let obs = Observation { scene: &scene, pose: &pose, size: cfg.size, truth: &tr, image: None };
            let Decision::Omega(w) = ctl.decide(&obs).unwrap() else { panic!("NIL") };
            match (&tr, expect_turn_back) {
                (Ok(t), false) => {
                    assert_eq!(w.0, t.omega.0 * 0.2);
                    assert!(w.0.signum() == pose.yaw_rad.signum() && w.0 != 0.0, "{w:?} at yaw {}", pose.yaw_rad);
                }
                (Err(_), true) => assert_eq!(w.0, 0.6 * pose.yaw_rad.signum()),
                other => panic!("unexpected {other:?}"),
            }
        }
        // A perfect CNN under drive's defaults reaches the end of every corridor the model
        // fails in (issue 14's 20 runs at seed 31 at full scale; here 5 quick ones).
        let make = || Ok(Box::new(LabelController { omega_scale: 0.2, max_turn: OmegaCw(0.6) }) as Box<dyn Controller>);
        let out = drive_all(
            &DriveParams { runs: 5, seed: 31, sim: SimConfig::default(), course: CourseRanges::default() },
            &make,
        )
        .unwrap();
        assert_eq!(out.summary.reached_end, 5, "{:?}", out.summary);
    }

    #[test]
    fn nil_policies_hold_the_last_omega_or_stall() {
        let scene = sample_course(1, 0, &CourseRanges::default(), 0.33).0;
        let start = ChairState { x_m: 0.0, z_m: 1.5, heading_rad: 0.0 };
        let mut cfg = SimConfig { on_nil: NilPolicy::Stop, ..SimConfig::default() };
        let r = simulate(&scene, start, &cfg, &mut Blind).unwrap();
        assert_eq!(r.outcome, Outcome::Stalled);
        cfg.on_nil = NilPolicy::Hold;
        let r = simulate(&scene, start, &cfg, &mut Blind).unwrap();
        // Holding ω = 0 from a straight start drives straight to the end.
        assert_eq!(r.outcome, Outcome::ReachedEnd);
        assert!(r.nil_steps > 0 && r.nil_steps == r.control_steps);
    }

    /// Latency delays the first turn: with 2 s of latency the chair goes straight for 2 s.
    #[test]
    fn latency_delays_the_command() {
        let scene = sample_course(1, 0, &CourseRanges::default(), 0.33).0;
        let start = ChairState { x_m: 0.0, z_m: 1.5, heading_rad: 0.3 };
        let cfg = SimConfig { latency_s: 2.0, ..SimConfig::default() };
        let r = simulate(&scene, start, &cfg, gt(0.3)().unwrap().as_mut()).unwrap();
        for p in &r.trajectory {
            if p.t_s < 2.0 - 1e-6 {
                assert_eq!(p.omega, 0.0);
                assert_eq!(p.heading_rad, 0.3);
            }
        }
        let turning = r.trajectory.iter().find(|p| p.t_s >= 2.0).unwrap();
        assert!(turning.omega > 0.0, "heading left ⇒ turn right");
    }
}
