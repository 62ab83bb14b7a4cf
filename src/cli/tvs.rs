//! `corridor tvs`: the traditional visual-servoing baseline on images.

use anyhow::{Context, Result};
use corridor_schema::image_io::load_rgb;
use corridor_tvs::{Analysis, TvsConfig, analyse, draw_overlay};
use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "For each image: line segments (LSD) → the corridor's vanishing point → the \
median line between the two floor–wall edges → ω by the control law (paper profile, clockwise-\
positive). Prints VP (u, v) in pixels, θ_v, ω and the supporting segments, or NIL and why (too few \
segments, no consistent VP, VP outside the frame, no floor–wall pair). NIL is an answer, not an \
error: the exit code is 1 only when an image cannot be read.\n\n\
--json prints one object per line: {\"image\", \"status\": \"ok\"|\"nil\", \"reason\", \"vp\": [u, v], \
\"median\": [u, v], \"theta_v\", \"omega\", \"segments\": {\"left\", \"right\", \"other\"}}.\n\n\
Examples:\n  corridor tvs sample_data/images/*.png\n  corridor tvs a.jpg b.jpg --json --overlay overlays/")]
pub struct Args {
    /// Images to analyse
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Print one JSON object per image and line
    #[arg(long)]
    pub json: bool,
    /// Write each image with its segments, VP and median line drawn into this folder (PNG)
    #[arg(long)]
    pub overlay: Option<PathBuf>,
}

/// The `--json` record of one image.
pub fn json_record(image: &str, a: &Analysis) -> serde_json::Value {
    match &a.result {
        Ok(f) => serde_json::json!({
            "image": image,
            "status": "ok",
            "reason": null,
            "vp": [f.vp.u, f.vp.v],
            "median": [f.median_point.u, f.median_point.v],
            "theta_v": f.theta_v,
            "omega": f.omega.0,
            "segments": f.segments,
        }),
        Err(nil) => serde_json::json!({
            "image": image,
            "status": "nil",
            "reason": nil.reason.key(),
            "vp": null,
            "median": null,
            "theta_v": null,
            "omega": null,
            "segments": null,
        }),
    }
}

fn fmt_seg(s: &[f64; 4]) -> String {
    format!("[{:.1}, {:.1}, {:.1}, {:.1}]", s[0], s[1], s[2], s[3])
}

/// The text report of one image.
pub fn text_record(image: &str, a: &Analysis) -> String {
    match &a.result {
        Ok(f) => {
            let mut s = format!(
                "{image}: vp ({:.2}, {:.2})  theta_v {:.6}  omega {:.6}  ({} left, {} right, {} other segments)\n",
                f.vp.u,
                f.vp.v,
                f.theta_v,
                f.omega.0,
                f.segments.left.len(),
                f.segments.right.len(),
                f.segments.other.len()
            );
            for (name, segs) in [("left", &f.segments.left), ("right", &f.segments.right), ("other", &f.segments.other)]
            {
                for g in segs {
                    s.push_str(&format!("  {name:<5} {}\n", fmt_seg(g)));
                }
            }
            s
        }
        Err(nil) => format!("{image}: NIL ({})\n", nil.reason),
    }
}

/// A file name in `dir` for the overlay of `image`, unique among those already `taken`.
fn overlay_path(dir: &Path, image: &Path, taken: &mut HashSet<PathBuf>) -> PathBuf {
    let stem = image.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
    let mut k = 0;
    loop {
        let name = if k == 0 { format!("{stem}.tvs.png") } else { format!("{stem}-{k}.tvs.png") };
        let p = dir.join(name);
        if taken.insert(p.clone()) {
            return p;
        }
        k += 1;
    }
}

fn write_overlay(path: &Path, img: &image::RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .with_context(|| format!("encoding {}", path.display()))?;
    corridor_schema::io::write_atomic(path, &bytes)?;
    Ok(())
}

pub fn run(a: Args) -> Result<ExitCode> {
    let cfg = TvsConfig::default();
    if let Some(dir) = &a.overlay {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut taken = HashSet::new();
    let mut failed = 0usize;
    let stdout = std::io::stdout();
    for path in &a.images {
        let name = path.display().to_string();
        let img = match load_rgb(path) {
            Ok(img) => img,
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
                continue;
            }
        };
        let an = analyse(&img, &cfg);
        let mut out = stdout.lock();
        if a.json {
            writeln!(out, "{}", json_record(&name, &an))?;
        } else {
            write!(out, "{}", text_record(&name, &an))?;
        }
        drop(out);
        if let Some(dir) = &a.overlay {
            let p = overlay_path(dir, path, &mut taken);
            write_overlay(&p, &draw_overlay(&img, &an))?;
        }
    }
    if failed > 0 {
        eprintln!("error: {failed} of {} images could not be read", a.images.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
