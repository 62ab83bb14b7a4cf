//! `corridor deep-feature`: x_v from ω (paper eq. 9, inverted by Cardano).

use anyhow::{Result, bail};
use corridor_core::control::{OmegaCw, deep_feature_x_v};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Prints x_v with 10 significant digits (scientific notation outside \
1e-5..1e10, so a tiny or huge x_v is never rounded to 0 or padded with hundreds of digits).\n\n\
Example:\n  corridor deep-feature --omega 0.823595    # x_v in paper units")]
pub struct Args {
    /// ω in rad/s, clockwise-positive (may be negative: `--omega -0.74`)
    #[arg(long, allow_hyphen_values = true)]
    pub omega: f64,
    /// The gain λ of ω = λ(x_v + x_v³)
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    pub lambda: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if !a.omega.is_finite() || !a.lambda.is_finite() || a.lambda == 0.0 {
        bail!("--omega must be finite and --lambda finite and non-zero");
    }
    let x = deep_feature_x_v(OmegaCw(a.omega), a.lambda);
    // The solver is finite for every finite input; this guards a script against a NaN anyway.
    if !x.is_finite() {
        bail!("x_v for --omega {} --lambda {} is not a finite number", a.omega, a.lambda);
    }
    println!("{}", significant(x));
    Ok(ExitCode::SUCCESS)
}

/// `x` with 10 significant digits: fixed-point where that stays short, else scientific. A fixed
/// number of decimals (the old `{:.9}`) printed 0.000000000 for `--omega 1e-8` (x_v = 1e-10).
fn significant(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let exp = x.abs().log10().floor();
    if (-5.0..10.0).contains(&exp) { format!("{x:.*}", (9.0 - exp) as usize) } else { format!("{x:.9e}") }
}

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn ten_significant_digits_at_every_scale() {
        assert_eq!(significant(-7.399594842555621e-3), "-0.007399594843");
        assert_eq!(significant(1e-10), "1.000000000e-10");
        assert_eq!(significant(4.641588833612779e51), "4.641588834e51");
        assert_eq!(significant(1.5159802276928), "1.515980228");
        assert_eq!(significant(0.0), "0");
    }
}
