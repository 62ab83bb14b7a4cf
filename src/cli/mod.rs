//! The `corridor` command line (DESIGN §6). One file per command; this file only routes.
//!
//! Exit codes: 0 success, 1 bad input (the message names file, line/record and problem),
//! 2 usage error (clap).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod annotate;
mod args;
mod augment;
mod bench;
mod build;
mod check;
mod cv;
mod deep_feature;
mod drive;
mod eval;
mod label;
mod omega;
mod pipeline;
mod predict;
mod propose;
mod stats;
mod synth;
mod train;
mod tvs;

#[derive(Debug, Parser)]
#[command(
    name = "corridor",
    version,
    about = "Corridor-following: label, augment, build, train and evaluate a steering CNN",
    long_about = "corridor turns annotated corridor photographs into a training set for a CNN that \
steers a wheelchair (Dorbala, Hafez, Jawahar, IROS 2019), and trains and scores that CNN.\n\n\
Angular velocity ω is reported clockwise-positive (turn right > 0), in rad/s, as in the paper.\n\
Pixels are (u, v) with the origin top-left and v pointing down.",
    after_help = "Examples:\n  corridor omega --vp 150,100 --median 60,224 --size 224,224\n  \
corridor label sample_data/annotations.jsonl --out labels.csv"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start the annotator (corridor-annotator) on a folder of images: mark, or judge
    Annotate(annotate::Args),
    /// ω from a vanishing point and a median-line point (the control law, paper eq. 1–4)
    Omega(omega::Args),
    /// x_v from ω by inverting the deep-feature law ω = λ(x_v + x_v³) (paper eq. 9, Cardano)
    DeepFeature(deep_feature::Args),
    /// Turn an annotation journal into labels.csv
    Label(label::Args),
    /// Noisy copies of labeled images (the paper's four noises), same ω
    Augment(augment::Args),
    /// Label + split + augment + export a source folder into a dataset
    Build(build::Args),
    /// Verify a dataset's checksums, schema and split integrity
    Check(check::Args),
    /// K-fold cross-validation (paper §II-C): K trainings, each scored on its held-out fold
    Cv(cv::Args),
    /// Throughput of a stage on this machine (img/s)
    Bench(bench::Args),
    /// Render synthetic corridors with exact VP, median line, edges and ω
    Synth(synth::Args),
    /// Closed-loop simulation: drive a virtual wheelchair down synthetic corridors
    Drive(drive::Args),
    /// Train the steering CNN (ResNet-18 or small) on a dataset/ folder
    Train(train::Args),
    /// ω for images from a trained run
    Predict(predict::Args),
    /// The traditional baseline: line segments → vanishing point → median line → ω, or NIL
    Tvs(tvs::Args),
    /// Score a trained run on a dataset beside the TVS baseline: report.html, metrics.json, plots
    Eval(eval::Args),
    /// The main job: build → train → eval a source folder in one command
    Pipeline(pipeline::Args),
    /// TVS proposals for the annotator: SOURCE_DIR/proposals.jsonl (never labels)
    Propose(propose::Args),
    /// Per annotator throughput and agreement (between annotators and with the proposals)
    Stats(stats::Args),
}

/// Parse the command line, run the command, map errors to exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Annotate(a) => annotate::run(a),
        Command::Omega(a) => omega::run(a),
        Command::DeepFeature(a) => deep_feature::run(a),
        Command::Label(a) => label::run(a),
        Command::Augment(a) => augment::run(a),
        Command::Build(a) => build::run(a),
        Command::Check(a) => check::run(a),
        Command::Cv(a) => cv::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Drive(a) => drive::run(a),
        Command::Train(a) => train::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Tvs(a) => tvs::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Pipeline(a) => pipeline::run(a),
        Command::Propose(a) => propose::run(a),
        Command::Stats(a) => stats::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
