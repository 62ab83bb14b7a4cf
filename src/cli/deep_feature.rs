//! `corridor deep-feature`: x_v from ω (paper eq. 9, inverted by Cardano).

use anyhow::{Result, bail};
use corridor_core::control::{OmegaCw, deep_feature_x_v};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  corridor deep-feature --omega 0.823595    # x_v in paper units")]
pub struct Args {
    /// ω in rad/s, clockwise-positive (may be negative: `--omega -0.74`)
    #[arg(long, allow_hyphen_values = true)]
    pub omega: f64,
    /// The gain λ of ω = λ(x_v + x_v³)
    #[arg(long, default_value_t = 100.0)]
    pub lambda: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if !a.omega.is_finite() || !a.lambda.is_finite() || a.lambda == 0.0 {
        bail!("--omega must be finite and --lambda finite and non-zero");
    }
    println!("{:.9}", deep_feature_x_v(OmegaCw(a.omega), a.lambda));
    Ok(ExitCode::SUCCESS)
}
