//! `corridor tvs`: the traditional visual-servoing baseline on images.

use anyhow::{Context, Result, bail};
use corridor_schema::Intrinsics;
use corridor_schema::exif::intrinsics_from_exif;
use corridor_schema::image_io::load_rgb_with_bytes;
use corridor_tvs::{Analysis, Status, TvsConfig, analyse, draw_overlay};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "For each image: line segments (LSD) → the corridor's vanishing point → the \
median line between the two floor–wall edges → ω by the control law (paper profile, clockwise-\
positive). Prints VP (u, v) in pixels, θ_v, ω and the supporting segments; PARTIAL when the VP is \
found but the median line is not (ω from x_v alone, θ_v = 0, and why); or NIL and why (too few \
segments, no consistent VP, VP outside the frame). NIL is an answer, not an error: the exit code \
is 1 only when an image cannot be read, an option is malformed, or the intrinsics given cannot \
be the image's (a horizontal field of view outside 2–170°, as a focal length typed in millimetres \
gives; fy not within 2× of fx; the principal point outside the image, as intrinsics of another \
resolution give): each such image is named with why.\n\n\
With intrinsics (--intrinsics, or an image's record in --journal) the VP comes from a calibrated \
Manhattan-world search: three orthogonal directions, the corridor's axis the horizontal one nearest \
the optical axis. A photo whose EXIF gives its focal length (FocalLengthIn35mmFilm, or FocalLength with the \
focal-plane resolution) gets the calibrated search too, principal point at the centre (--no-exif: \
not). Without, from pixel-domain voting, falling back to the Manhattan search with an \
estimated focal length.\n\n\
Where the first look answers NIL for want of segments or of a consistent VP, TVS looks again: \
at a lower line-support floor, then with the grey levels raised 1.5×; where it still answers NIL \
for any reason but a VP outside the frame, once more on the image's lightness equalized tile by \
tile (CLAHE: dim or flat photos), kept only as a full answer. A retry's answer needs four lines \
from over 20° around its VP. Only NILs are retried: an answer of the first look never changes.\n\n\
--json prints one object per line: {\"image\", \"status\": \"ok\"|\"partial\"|\"nil\", \"reason\", \
\"vp\": [u, v] (also on a NIL for a VP outside the frame), \"median\": [u, v], \"theta_v\", \"omega\", \
\"segments\": {\"left\", \"right\", \"other\"}, \"vp_source\": \"pixel\"|\"calibrated\"|\"estimated_focal\", \
\"focal_px\", \"intrinsics_source\": \"journal\"|\"flag\"|\"exif\"|null}.\n\n\
Examples:\n  corridor tvs sample_data/images/*.jpg\n  corridor tvs a.jpg b.jpg --json --overlay overlays/\n  \
corridor tvs photo.jpg --intrinsics 674.9,674.9,307.6,251.5\n  corridor tvs photos/ --json   # every image under a folder\n  \
corridor tvs sample_data/images/ --journal sample_data/annotations.jsonl")]
pub struct Args {
    /// Images to analyse, or folders of them (searched recursively, in sorted order)
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Print one JSON object per image and line
    #[arg(long)]
    pub json: bool,
    /// Write each image with its segments, VP and median line drawn into this folder (PNG)
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Camera intrinsics in pixels, FX,FY,CX,CY: turns on the calibrated (Manhattan) search
    /// (checked against each image's size)
    #[arg(long, value_name = "FX,FY,CX,CY", allow_hyphen_values = true)]
    pub intrinsics: Option<String>,
    /// An annotations.jsonl whose records' `intrinsics` apply to their images (they win over
    /// --intrinsics for those images)
    #[arg(long, value_name = "FILE")]
    pub journal: Option<PathBuf>,
    /// NIL instead of a partial answer where the median line is not found
    #[arg(long)]
    pub no_partial: bool,
    /// Ignore the focal length in a photo's EXIF (by default a photo with one and no other
    /// intrinsics gets the calibrated search, principal point at the image centre)
    #[arg(long)]
    pub no_exif: bool,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
}

/// `FX,FY,CX,CY` → intrinsics; focal lengths must be positive, all four finite.
pub fn parse_intrinsics(text: &str) -> Result<Intrinsics> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("--intrinsics {text:?}: {e} (want FX,FY,CX,CY in pixels)"))?;
    let [fx, fy, cx, cy] = v[..] else { bail!("--intrinsics {text:?}: want 4 numbers FX,FY,CX,CY, got {}", v.len()) };
    let k = Intrinsics { fx, fy, cx, cy };
    k.check().map_err(|e| anyhow::anyhow!("--intrinsics {text:?}: {e}"))?;
    Ok(k)
}

/// Image path (canonical) → intrinsics, from the latest record of each image that carries them.
fn journal_intrinsics(path: &Path) -> Result<HashMap<PathBuf, Intrinsics>> {
    let j = corridor_schema::read_journal(path)?;
    // A line cut short is what a crash during an append leaves (the annotator seals it with a
    // newline on its next start, so it stays mid-file): said, and skipped. Any other bad line
    // is an error.
    if let Some(bad) = j.bad_lines_message() {
        bail!("{bad}");
    }
    for e in j.fragments() {
        eprintln!("warning: {e}");
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = HashMap::new();
    for (_, rec) in j.records.iter() {
        if let Some(k) = rec.intrinsics {
            let p = dir.join(&rec.image);
            out.insert(p.canonicalize().unwrap_or(p), k);
        }
    }
    Ok(out)
}

/// The `--json` record of one image.
pub fn json_record(image: &str, a: &Analysis) -> serde_json::Value {
    match &a.result {
        Ok(f) => serde_json::json!({
            "image": image,
            "status": f.status.key(),
            "reason": match f.status { Status::Partial(r) => Some(r.key()), Status::Ok => None },
            "vp": [f.vp.u, f.vp.v],
            "median": [f.median_point.u, f.median_point.v],
            "theta_v": f.theta_v,
            "omega": f.omega.0,
            "segments": f.segments,
            "vp_source": f.vp_source,
            "focal_px": f.focal_px,
        }),
        Err(nil) => serde_json::json!({
            "image": image,
            "status": "nil",
            "reason": nil.reason.key(),
            "vp": nil.vp.map(|p| [p.u, p.v]),
            "median": null,
            "theta_v": null,
            "omega": null,
            "segments": null,
            "vp_source": a.source,
            "focal_px": null,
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
            let status = match f.status {
                Status::Ok => String::new(),
                Status::Partial(r) => format!("PARTIAL ({r}): "),
            };
            let mut s = format!(
                "{image}: {status}vp ({:.2}, {:.2})  theta_v {:.6}  omega {:.6}  ({} left, {} right, {} other segments)\n",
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

/// One image's answer, whose intrinsics it used, and its overlay (PNG bytes) when asked for.
struct Done {
    an: Analysis,
    from: Option<&'static str>,
    png: Option<Vec<u8>>,
}

pub fn run(mut a: Args) -> Result<ExitCode> {
    a.images = super::args::expand_image_args(&a.images)?;
    let mut cfg = TvsConfig { partial: !a.no_partial, ..TvsConfig::default() };
    cfg.intrinsics = a.intrinsics.as_deref().map(parse_intrinsics).transpose()?;
    let per_image = a.journal.as_deref().map(journal_intrinsics).transpose()?.unwrap_or_default();
    if let Some(dir) = &a.overlay {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let pool = a.threads.pool()?;
    let mut taken = HashSet::new();
    let inputs: HashSet<PathBuf> = a.images.iter().filter_map(|p| p.canonicalize().ok()).collect();
    // One image: decode, choose its intrinsics, analyse, draw its overlay (PNG bytes).
    let one = |path: &PathBuf| -> Result<Done, String> {
        let (bytes, img) = load_rgb_with_bytes(path).map_err(|e| e.to_string())?;
        let key = path.canonicalize().unwrap_or_else(|_| path.clone());
        // Whose intrinsics: the image's journal record, then --intrinsics, then the photo's EXIF.
        let chosen =
            per_image.get(&key).map(|k| (*k, "journal")).or(cfg.intrinsics.map(|k| (k, "flag"))).or_else(|| {
                (!a.no_exif)
                    .then(|| intrinsics_from_exif(&bytes, img.width(), img.height()))
                    .flatten()
                    .map(|k| (k, "exif"))
            });
        let (intrinsics, from) = (chosen.map(|c| c.0), chosen.map(|c| c.1));
        // Typed intrinsics must fit the image (EXIF's are checked where they are read).
        if let (Some(k), Some(src @ ("flag" | "journal"))) = (intrinsics, from) {
            let whose = if src == "flag" {
                "--intrinsics".to_string()
            } else {
                format!("its record in {}", a.journal.as_deref().unwrap_or(Path::new("--journal")).display())
            };
            k.check_for(img.width(), img.height()).map_err(|e| format!("{}: {e} (from {whose})", path.display()))?;
        }
        let an = analyse(&img, &TvsConfig { intrinsics, ..cfg.clone() });
        let png = match &a.overlay {
            Some(_) => Some(super::args::png_bytes(path, &draw_overlay(&img, &an)).map_err(|e| format!("{e:#}"))?),
            None => None,
        };
        Ok(Done { an, from, png })
    };
    let mut failed = 0usize;
    let stdout = std::io::stdout();
    let bar = super::args::image_bar(a.images.len())?;
    // A few images per worker at a time, in parallel; answers and overlays come out in the
    // order given, whatever --threads is, and memory stays bounded for long lists.
    for chunk in a.images.chunks(4 * pool.current_num_threads()) {
        let done: Vec<_> = pool.install(|| chunk.par_iter().map(one).collect());
        for (path, d) in chunk.iter().zip(done) {
            let Done { an, from, png } = match d {
                Ok(x) => x,
                Err(e) => {
                    bar.suspend(|| eprintln!("error: {e}"));
                    failed += 1;
                    continue;
                }
            };
            let name = path.display().to_string();
            bar.suspend(|| -> std::io::Result<()> {
                let mut out = stdout.lock();
                if a.json {
                    let mut rec = json_record(&name, &an);
                    rec["intrinsics_source"] = serde_json::json!(from);
                    writeln!(out, "{rec}")
                } else {
                    write!(out, "{}", text_record(&name, &an))
                }
            })?;
            if let (Some(dir), Some(png)) = (&a.overlay, png) {
                let p = super::args::overlay_path(dir, path, "tvs", &mut taken, &inputs);
                corridor_schema::io::write_atomic(&p, &png)?;
            }
        }
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    if failed > 0 {
        eprintln!(
            "error: {failed} of {} images could not be read or analysed (each named above with why)",
            a.images.len()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
