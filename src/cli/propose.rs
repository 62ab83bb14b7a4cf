//! `corridor propose`: TVS over a source folder → `SOURCE_DIR/proposals.jsonl`, for the annotator
//! to show as proposals (accepted with one key). Never labels: `label` and `build` read only
//! `annotations.jsonl`.

use super::args::ThreadsArg;
use anyhow::{Context, Result, bail};
use corridor_schema::exif::intrinsics_from_exif;
use corridor_schema::folder::FolderImage;
use corridor_schema::image_io::{load_rgb_with_bytes, sha256_hex};
use corridor_schema::{AnnotationRecord, Intrinsics, Op, PROPOSALS_FILE, SCHEMA_VERSION, Segments, Status};
use corridor_tvs::{NilReason, Status as TvsStatus, TvsConfig, tvs};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// The `annotator` of every proposal record.
pub const PROPOSER: &str = "tvs";

#[derive(Debug, clap::Args)]
#[command(after_help = "Runs TVS (line segments → vanishing point → median line) on every .jpg/.png under \
SOURCE_DIR (recursively, hidden folders skipped, as the annotator lists them) and writes \
SOURCE_DIR/proposals.jsonl: one record per image in the journal's format (DESIGN §4) with annotator \
\"tvs\" — status annotated with the VP, the median point and the floor–wall edges TVS used, or \
status unreliable where TVS finds the VP outside the frame. A partial answer (the VP found, the median \
line not) is proposed with its median point straight below the VP and `partial` set to the reason (θ_v = 0 \
assumed; the annotator says θ_v is missing). Images TVS answers NIL for otherwise get no proposal. With \
--intrinsics (or a focal length in a photo's EXIF) TVS runs its calibrated Manhattan search. The file is replaced atomically; records are in image order whatever --threads is.\n\n\
corridor-annotator shows each proposal dashed with its ω: Enter accepts it unchanged (origin \
\"proposal\"), dragging a handle edits it (\"proposal_edited\"), a click starts your own marks. \
Proposals are never labels: label and build read only annotations.jsonl.\n\n\
Exit code 1 when an image cannot be read (named on stderr; the others are still proposed).\n\n\
Example:\n  corridor propose sample_data && corridor-annotator sample_data")]
pub struct Args {
    /// Source folder (images/ … and annotations.jsonl)
    pub source_dir: PathBuf,
    /// Camera intrinsics in pixels, recorded in every proposal (the normalized profile uses them)
    #[arg(long, value_name = "FX,FY,CX,CY", value_parser = parse_intrinsics, allow_hyphen_values = true)]
    pub intrinsics: Option<Intrinsics>,
    #[command(flatten)]
    pub threads: ThreadsArg,
}

/// Parse `FX,FY,CX,CY` (focal lengths positive, all finite).
pub fn parse_intrinsics(s: &str) -> Result<Intrinsics, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 4 {
        return Err(format!("expected FX,FY,CX,CY (four numbers), got `{s}`"));
    }
    let mut v = [0.0; 4];
    for (dst, t) in v.iter_mut().zip(&parts) {
        *dst = t
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{t}` is not a finite number"))?;
    }
    if v[0] <= 0.0 || v[1] <= 0.0 {
        return Err("FX and FY must be positive".into());
    }
    Ok(Intrinsics { fx: v[0], fy: v[1], cx: v[2], cy: v[3] })
}

/// What TVS made of one image.
enum Outcome {
    Proposed(Box<AnnotationRecord>),
    Nil(NilReason),
    Unreadable(String),
    /// `--intrinsics` that cannot be this image's (`Intrinsics::check_for`).
    Misfit(String),
}

fn propose_one(img: &FolderImage, intrinsics: Option<Intrinsics>, time: &str) -> Outcome {
    let (bytes, rgb) = match load_rgb_with_bytes(&img.path) {
        Ok(x) => x,
        Err(e) => return Outcome::Unreadable(e.to_string()),
    };
    let sha256 = sha256_hex(&bytes);
    if let Some(e) = intrinsics.and_then(|k| k.check_for(rgb.width(), rgb.height()).err()) {
        return Outcome::Misfit(format!("{}: {e} (from --intrinsics)", img.path.display()));
    }
    // Without --intrinsics, a photo's EXIF focal length (principal point at the centre).
    let intrinsics = intrinsics.or_else(|| intrinsics_from_exif(&bytes, rgb.width(), rgb.height()));
    let mut r = AnnotationRecord {
        schema_version: SCHEMA_VERSION,
        image: img.rel.clone(),
        sha256,
        width: rgb.width(),
        height: rgb.height(),
        annotator: PROPOSER.into(),
        time: time.into(),
        status: Status::Unreliable,
        vp: None,
        median: None,
        segments: None,
        intrinsics,
        op: Op::Set,
        origin: None,
        elapsed_ms: None,
        partial: None,
    };
    // With intrinsics TVS runs its calibrated Manhattan search (issue 15).
    match tvs(&rgb, &TvsConfig { intrinsics, ..TvsConfig::default() }) {
        Ok(f) => {
            r.status = Status::Annotated;
            if let TvsStatus::Partial(why) = f.status {
                // The VP without a median line: its median point is straight below the VP.
                r.partial = Some(why.to_string());
            }
            r.vp = Some([f.vp.u, f.vp.v]);
            r.median = Some([f.median_point.u, f.median_point.v]);
            r.segments = Some(Segments { left: f.segments.left, right: f.segments.right, ceiling: Vec::new() });
        }
        Err(nil) if nil.reason == NilReason::VpOutsideFrame => {}
        Err(nil) => return Outcome::Nil(nil.reason),
    }
    match r.validate() {
        Ok(()) => Outcome::Proposed(Box::new(r)),
        Err(e) => Outcome::Unreadable(format!("{}: TVS gave an invalid record: {e}", img.path.display())),
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let dir = &a.source_dir;
    if !dir.is_dir() {
        bail!("{}: not a folder", dir.display());
    }
    let images = super::args::folder_images(dir)?;
    let time = time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .context("formatting the time")?;
    let bar = super::args::image_bar(images.len())?;
    let start = std::time::Instant::now();
    let pool = a.threads.pool()?;
    // Collected in image order: the file is the same whatever the thread count.
    let outcomes: Vec<Outcome> = pool.install(|| {
        images
            .par_iter()
            .map(|img| {
                let o = propose_one(img, a.intrinsics, &time);
                bar.inc(1);
                o
            })
            .collect()
    });
    bar.finish_and_clear();
    let (mut lines, mut unreliable, mut failed) = (String::new(), 0usize, 0usize);
    let mut misfits: Vec<String> = Vec::new();
    let mut nil: BTreeMap<String, usize> = BTreeMap::new();
    let (mut proposed, mut partial) = (0usize, 0usize);
    for o in outcomes {
        match o {
            Outcome::Proposed(r) => {
                proposed += 1;
                if r.status == Status::Unreliable {
                    unreliable += 1;
                }
                if r.partial.is_some() {
                    partial += 1;
                }
                lines.push_str(&serde_json::to_string(&r)?);
                lines.push('\n');
            }
            Outcome::Nil(reason) => *nil.entry(reason.to_string()).or_default() += 1,
            Outcome::Unreadable(msg) => {
                failed += 1;
                eprintln!("error: {msg}");
            }
            Outcome::Misfit(msg) => misfits.push(msg),
        }
    }
    // Intrinsics that do not fit an image are a mistake in the command, not in the folder:
    // say so and leave the last proposals file as it was.
    if let Some(first) = misfits.first() {
        bail!(
            "{first}{}; nothing written",
            if misfits.len() > 1 { format!(" (and {} more images)", misfits.len() - 1) } else { String::new() }
        );
    }
    let out = dir.join(PROPOSALS_FILE);
    corridor_schema::io::write_atomic(&out, lines.as_bytes())?;
    let nil_text = if nil.is_empty() {
        "none".to_string()
    } else {
        nil.iter().map(|(k, n)| format!("{k} {n}")).collect::<Vec<_>>().join(", ")
    };
    eprintln!(
        "proposed {proposed} of {} images ({} VP + median point, {partial} VP with θ_v missing, {unreliable} \
         unreliable); NIL: {nil_text}; unreadable {failed} → {} in {:.1} s",
        images.len(),
        proposed - unreliable - partial,
        out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_parse_four_finite_numbers_with_positive_focals() {
        let k = parse_intrinsics("500,510.5,-3,240").unwrap();
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (500.0, 510.5, -3.0, 240.0));
        assert!(parse_intrinsics("500,500,320").unwrap_err().contains("four numbers"));
        assert!(parse_intrinsics("0,500,320,240").unwrap_err().contains("positive"));
        assert!(parse_intrinsics("500,inf,320,240").unwrap_err().contains("finite"));
    }
}
