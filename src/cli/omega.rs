//! `corridor omega`: the control law on one pair of points.

use super::args::{ProfileArgs, parse_point, parse_size};
use anyhow::{Context, Result};
use corridor_core::camera::{ImageSize, Pixel};
use corridor_core::control::label_pixels;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Example (DESIGN §2, first worked example):\n  \
corridor omega --vp 150,100 --median 60,224 --size 224,224    # prints 0.823595")]
pub struct Args {
    /// Vanishing point U,V in pixels (may be negative: `--vp -40,100` or `--vp=-40,100`)
    #[arg(long, allow_hyphen_values = true, value_parser = parse_point)]
    pub vp: [f64; 2],
    /// A second point U,V on the median line, below the VP
    #[arg(long, allow_hyphen_values = true, value_parser = parse_point)]
    pub median: [f64; 2],
    /// Image size W,H (or WxH) in pixels
    #[arg(long, value_parser = parse_size)]
    pub size: [u32; 2],
    #[command(flatten)]
    pub profile: ProfileArgs,
    /// Print {x_v, y_v, theta_v, rho, omega} as JSON instead of ω alone
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let profile = a.profile.profile().map_err(anyhow::Error::msg)?;
    let intrinsics = a.profile.intrinsics().map_err(anyhow::Error::msg)?;
    let (f, w) = label_pixels(
        Pixel::new(a.vp[0], a.vp[1]),
        Pixel::new(a.median[0], a.median[1]),
        ImageSize::new(a.size[0], a.size[1]),
        intrinsics,
        &profile,
    )
    .context("cannot compute ω")?;
    if a.json {
        let v = serde_json::json!({"x_v": f.x_v, "y_v": f.y_v, "theta_v": f.theta_v, "rho": f.rho, "omega": w.0});
        println!("{v}");
    } else {
        println!("{:.6}", w.0);
    }
    Ok(ExitCode::SUCCESS)
}
