//! `corridor stats`: per annotator throughput and agreement, from a source folder's journal and
//! proposals (the computation is `corridor_core::annotation_stats`).

use anyhow::{Result, bail};
use corridor_core::annotation_stats::{PairAgreement, Stats, Summary, compute};
use corridor_core::control::LabelProfile;
use corridor_schema::{AnnotationRecord, PROPOSALS_FILE, read_journal};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
#[command(after_help = "Reads SOURCE_DIR/annotations.jsonl (the current state: the last record per image \
and annotator) and, if present, SOURCE_DIR/proposals.jsonl.\n\n\
Per annotator: images done (annotated + unreliable), annotated, unreliable, skipped; the median active \
seconds per done image and done images per hour of active time (from each record's elapsed_ms: time \
with the image on screen, pauses over 30 s counted as 30 s); and of the done images that had a \
proposal, how many were accepted unchanged, edited, or replaced by the annotator's own marks.\n\n\
Agreement, for every pair of annotators and for each annotator against the proposals, on the images \
both decided: how many got the same status, and over the images both annotated the vanishing-point \
distance (px), |Δθ_v| (rad) and |Δω| (rad/s) — mean, median, max — and the share whose ω turn the \
same way. θ_v and ω use the paper profile, as `corridor label` does.\n\n\
--json prints one object: {images, proposals, annotators: [...], pairs: [...], vs_proposals: [...]}.\n\
Exit code 1 when a journal line cannot be read (named on stderr; the others still count); a line a \
crash cut short is only a warning.\n\n\
Example:\n  corridor stats sample_data --json")]
pub struct Args {
    /// Source folder holding annotations.jsonl (and proposals.jsonl)
    pub source_dir: PathBuf,
    /// Print one JSON object instead of tables
    #[arg(long)]
    pub json: bool,
}

/// Read a journal-format file, printing its bad lines; returns the records and the bad count.
/// Lines a crash cut short are warnings, not bad lines: every journal that lived through a
/// crash keeps one.
fn read(path: &Path) -> Result<(Vec<AnnotationRecord>, usize)> {
    let j = read_journal(path)?;
    for e in j.fragments() {
        eprintln!("warning: {e}");
    }
    for e in j.bad_lines() {
        eprintln!("error: {e}");
    }
    let bad = j.bad_lines().count();
    Ok((j.records.into_iter().map(|(_, r)| r).collect(), bad))
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}")).unwrap_or_else(|| "–".into())
}

fn triple(s: &Summary, digits: usize) -> String {
    format!("{} / {} / {}", fmt(s.mean, digits), fmt(s.median, digits), fmt(s.max, digits))
}

fn pair_rows(title: &str, pairs: &[PairAgreement]) {
    if pairs.is_empty() {
        return;
    }
    println!("\n{title} (images both decided; distances over images both annotated; mean / median / max)");
    println!(
        "{:<24} {:>6} {:>7} {:>6}  {:<26} {:<26} {:<26} {:>6}",
        "pair", "shared", "same st", "both a", "VP distance px", "|Δθ_v| rad", "|Δω| rad/s", "sign"
    );
    for p in pairs {
        println!(
            "{:<24} {:>6} {:>7} {:>6}  {:<26} {:<26} {:<26} {:>6}",
            format!("{} – {}", p.a, p.b),
            p.shared,
            p.same_status,
            p.both_annotated,
            triple(&p.vp_px, 2),
            triple(&p.d_theta_v, 4),
            triple(&p.d_omega, 4),
            p.sign_agreement.map(|s| format!("{:.0}%", s * 100.0)).unwrap_or_else(|| "–".into())
        );
    }
}

fn print_tables(dir: &Path, s: &Stats) {
    println!("{}: {} images with records, {} proposals", dir.display(), s.images, s.proposals);
    println!(
        "\n{:<16} {:>5} {:>9} {:>10} {:>7} {:>8} {:>9}  {:>8} {:>6} {:>8} (of)",
        "annotator",
        "done",
        "annotated",
        "unreliable",
        "skipped",
        "median s",
        "images/h",
        "accepted",
        "edited",
        "replaced"
    );
    for a in &s.annotators {
        println!(
            "{:<16} {:>5} {:>9} {:>10} {:>7} {:>8} {:>9}  {:>8} {:>6} {:>8} ({})",
            a.annotator,
            a.done,
            a.annotated,
            a.unreliable,
            a.skipped,
            fmt(a.median_active_s, 1),
            fmt(a.images_per_hour, 0),
            a.proposals.accepted,
            a.proposals.edited,
            a.proposals.replaced,
            a.proposals.with_proposal
        );
    }
    pair_rows("agreement between annotators", &s.pairs);
    if s.proposals > 0 {
        pair_rows("agreement with the proposals", &s.vs_proposals);
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let dir = &a.source_dir;
    let journal = dir.join("annotations.jsonl");
    if !journal.exists() {
        bail!("{}: no annotation journal (annotations.jsonl) in this folder", dir.display());
    }
    let (records, mut bad) = read(&journal)?;
    let proposals_path = dir.join(PROPOSALS_FILE);
    let proposals = if proposals_path.exists() {
        let (p, b) = read(&proposals_path)?;
        bad += b;
        p
    } else {
        Vec::new()
    };
    let stats = compute(&records, &proposals, &LabelProfile::paper());
    if a.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
    } else {
        print_tables(dir, &stats);
    }
    Ok(if bad > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
