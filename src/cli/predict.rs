//! `corridor predict`: ω for images from a trained run.

use anyhow::{Context, Result};
use corridor_trainer::Predictor;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "ω is clockwise-positive (turn right > 0), rad/s. Uses RUN/best.bpk with BatchNorm \
folded into the convolutions.\n\nExamples:\n  corridor predict runs/paper img1.jpg img2.png\n  \
corridor predict runs/paper images/*.png --batch 16 --json")]
pub struct Args {
    /// The run folder `corridor train` wrote
    pub run: PathBuf,
    /// Images to predict
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Images per forward pass
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Print a JSON array of {image, omega}
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.batch == 0 {
        anyhow::bail!("--batch must be at least 1");
    }
    let mut p = Predictor::load(&a.run).with_context(|| format!("loading the run {}", a.run.display()))?;
    p.batch = a.batch;
    let mut results = Vec::with_capacity(a.images.len());
    // Decode a batch at a time so memory stays bounded for long image lists.
    for paths in a.images.chunks(a.batch) {
        let imgs = paths.iter().map(|p| corridor_schema::image_io::load_rgb(p)).collect::<Result<Vec<_>, _>>()?;
        let omegas = p.predict(&imgs)?;
        results.extend(paths.iter().cloned().zip(omegas));
    }
    if a.json {
        let v: Vec<_> =
            results.iter().map(|(p, w)| serde_json::json!({"image": p.display().to_string(), "omega": w})).collect();
        println!("{}", serde_json::Value::Array(v));
    } else {
        for (p, w) in &results {
            println!("{}\t{w:.6}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
