//! `label`: the annotation journal → `labels.csv` through the control law (DESIGN §3).

use crate::camera::{ImageSize, Pixel};
use crate::control::{ControlError, LabelProfile, label_pixels};
use crate::geometry::features_from_segments;
use corridor_schema::{AnnotationRecord, Intrinsics, LabelRow, Located, Marks, Status};
use std::collections::BTreeMap;
use std::path::Path;

/// What labeling a journal produced: good rows, per-record errors, and what was not labelable.
#[derive(Debug, Default)]
pub struct LabelOutcome {
    pub rows: Vec<LabelRow>,
    /// Bad input: unreadable lines (but crash fragments) and records that cannot be labeled.
    pub errors: Vec<Located>,
    /// Lines a crash cut short ([`corridor_schema::annotation::Journal::cut_short`]): skipped,
    /// not errors, since every journal that lived through a crash keeps one for good.
    pub fragments: Vec<Located>,
    /// Current records per status (after "last record wins").
    pub by_status: BTreeMap<&'static str, usize>,
    /// Images whose row averages several annotators.
    pub multi_annotator: usize,
}

/// The VP and median point of an annotated record, in pixels. Segment marks go through the
/// least-squares construction; the median point is one image height below the VP.
pub fn marks_to_pixels(r: &AnnotationRecord) -> Result<(Pixel, Pixel), String> {
    marks_pixels(&r.marks()?, r.height)
}

/// [`marks_to_pixels`] of marks on an image `height` pixels high.
pub fn marks_pixels(marks: &Marks, height: u32) -> Result<(Pixel, Pixel), String> {
    match marks {
        Marks::Points { vp, median } => Ok((Pixel::new(vp[0], vp[1]), Pixel::new(median[0], median[1]))),
        Marks::Segments(s) => features_from_segments(&s.left, &s.right, &s.ceiling, f64::from(height))
            .map_err(|e| format!("segments: {e}")),
    }
}

/// Label one annotated record; `intrinsics` (from the command line) override the record's own.
pub fn label_record(
    r: &AnnotationRecord,
    profile: &LabelProfile,
    intrinsics: Option<Intrinsics>,
) -> Result<LabelRow, String> {
    let (vp, median) = marks_to_pixels(r)?;
    let (f, w) = label_pixels(vp, median, ImageSize::new(r.width, r.height), intrinsics.or(r.intrinsics), profile)
        .map_err(|e: ControlError| e.to_string())?;
    Ok(LabelRow {
        image: r.image.clone(),
        x_v: f.x_v,
        y_v: f.y_v,
        theta_v: f.theta_v,
        rho: f.rho,
        omega: w.0,
        profile: profile.name.clone(),
        form: profile.form.as_str().into(),
    })
}

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Annotated => "annotated",
        Status::Unreliable => "unreliable",
        Status::Skipped => "skipped",
        Status::Cleared => "cleared",
    }
}

/// Label a journal: the last record per (image, annotator) wins; an image marked by several
/// annotators gets the mean of their features and ω. Bad lines and unlabelable records are
/// collected as errors with their line; the good rows are still returned, sorted by image.
pub fn label_journal(
    path: &Path,
    profile: &LabelProfile,
    intrinsics: Option<Intrinsics>,
) -> Result<LabelOutcome, corridor_schema::SchemaError> {
    Ok(label_read_journal(&corridor_schema::read_journal(path)?, path, profile, intrinsics))
}

/// [`label_journal`] of a journal already read from `path` (which the errors name): a caller
/// that checked the journal labels the very lines it checked, not a second read that an
/// annotator still at work may have appended to.
pub fn label_read_journal(
    journal: &corridor_schema::annotation::Journal,
    path: &Path,
    profile: &LabelProfile,
    intrinsics: Option<Intrinsics>,
) -> LabelOutcome {
    let mut out = LabelOutcome {
        errors: journal.bad_lines().cloned().collect(),
        fragments: journal.fragments().cloned().collect(),
        ..Default::default()
    };
    let mut per_image: BTreeMap<String, Vec<LabelRow>> = BTreeMap::new();
    for (line, r) in journal.latest().into_values() {
        *out.by_status.entry(status_name(r.status)).or_default() += 1;
        if r.status != Status::Annotated {
            continue;
        }
        if !corridor_schema::annotation::image_inside_folder(&r.image) {
            let msg = format!("{}: {}", r.image, corridor_schema::annotation::OUTSIDE_FOLDER);
            out.errors.push(Located::new(path, Some(line), msg));
            continue;
        }
        match label_record(r, profile, intrinsics) {
            Ok(row) => per_image.entry(row.image.clone()).or_default().push(row),
            Err(msg) => out.errors.push(Located::new(path, Some(line), format!("{}: {msg}", r.image))),
        }
    }
    out.errors.sort_by_key(|e| e.line);
    for (_, rows) in per_image {
        if rows.len() > 1 {
            out.multi_annotator += 1;
        }
        out.rows.push(mean_row(rows));
    }
    out
}

fn mean_row(rows: Vec<LabelRow>) -> LabelRow {
    let n = rows.len() as f64;
    let mut it = rows.into_iter();
    let Some(mut acc) = it.next() else { unreachable!("mean_row is called with at least one row") };
    for r in it {
        acc.x_v += r.x_v;
        acc.y_v += r.y_v;
        acc.theta_v += r.theta_v;
        acc.rho += r.rho;
        acc.omega += r.omega;
    }
    for v in [&mut acc.x_v, &mut acc.y_v, &mut acc.theta_v, &mut acc.rho, &mut acc.omega] {
        *v /= n;
    }
    acc
}
