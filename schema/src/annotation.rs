//! `annotations.jsonl`: the append-only annotation journal (DESIGN §4).
//!
//! One JSON object a line; the last record for an (image, annotator) pair is the current state.
//! Undo and redo append the state they return to (with `op` saying which), so the file is never
//! rewritten and a crash can at worst tear the line being written.

use crate::SCHEMA_VERSION;
use crate::error::{Located, SchemaError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// What the annotator decided about an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Vanishing point and median line marked (points or segments).
    Annotated,
    /// The features can't be marked (VP outside the frame, …): the image goes to judge mode.
    Unreliable,
    /// Looked at, left for later.
    Skipped,
    /// Back to "never annotated" (what undoing the first mark of an image appends). An extension
    /// of DESIGN §4's three statuses: without it an undo of the first mark could not be journaled.
    Cleared,
}

/// Which user action appended the record. Lets the annotator rebuild undo/redo history on reopen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Op {
    #[default]
    Set,
    Undo,
    Redo,
}

/// How the marks of an `annotated` record came about (DESIGN §4). Absent means `human`, so
/// journals written before proposals existed read unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The annotator's own clicks.
    #[default]
    Human,
    /// A proposal (`proposals.jsonl`, TVS) accepted unchanged.
    Proposal,
    /// A proposal whose handles the annotator dragged before it was saved.
    ProposalEdited,
}

impl Origin {
    /// The JSON spelling (`human`, `proposal`, `proposal_edited`).
    pub fn as_str(self) -> &'static str {
        match self {
            Origin::Human => "human",
            Origin::Proposal => "proposal",
            Origin::ProposalEdited => "proposal_edited",
        }
    }
}

/// File name of the proposals inside a source folder (`corridor propose`): records in the
/// journal's format with `annotator: "tvs"`. Never read as labels.
pub const PROPOSALS_FILE: &str = "proposals.jsonl";

/// Camera intrinsics in pixels (for the `normalized` labeling profile).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Why these cannot be a pinhole camera's, if they cannot: every value finite, both focal
    /// lengths positive (K⁻¹ divides by them; a negative one mirrors the image). One check for
    /// the journal, `--intrinsics` and EXIF alike.
    pub fn check(&self) -> Result<(), String> {
        let Intrinsics { fx, fy, cx, cy } = *self;
        if ![fx, fy, cx, cy].iter().all(|v| v.is_finite()) {
            return Err(format!("intrinsics {fx},{fy},{cx},{cy}: all four must be finite"));
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(format!("intrinsics {fx},{fy},{cx},{cy}: the focal lengths fx and fy must be positive"));
        }
        Ok(())
    }

    /// [`check`](Self::check), then whether they can be a `width` × `height` image's: the
    /// horizontal field of view (fx over the width) in [`PLAUSIBLE_FOV_DEG`], fy within a factor
    /// of two of fx (pixels are square to a few per cent on any camera), and the principal point
    /// inside the image. The mistakes a person makes typing them: a focal length in millimetres
    /// (a phone's 4.2 mm read as 4.2 px is a 178° view), and intrinsics calibrated at another
    /// resolution (1920 × 1080's principal point on a 640 × 480 frame); the calibrated search
    /// answers nonsense with either.
    pub fn check_for(&self, width: u32, height: u32) -> Result<(), String> {
        self.check()?;
        let Intrinsics { fx, fy, cx, cy } = *self;
        let (w, h) = (f64::from(width), f64::from(height));
        let fov = 2.0 * (w / 2.0 / fx).atan().to_degrees();
        if !PLAUSIBLE_FOV_DEG.contains(&fov) {
            return Err(format!(
                "intrinsics {fx},{fy},{cx},{cy}: fx = {fx} px is a {fov:.1}° horizontal field of view on this \
                 {width}×{height} image (believable: 2–170°); focal lengths are in pixels: f_px = f_mm × \
                 image width in px ÷ sensor width in mm"
            ));
        }
        if !(0.5..=2.0).contains(&(fy / fx)) {
            return Err(format!(
                "intrinsics {fx},{fy},{cx},{cy}: fy is {:.2} × fx, where a camera's pixels are square to a few \
                 per cent; both are the focal length in pixels",
                fy / fx
            ));
        }
        if !(0.0..=w).contains(&cx) || !(0.0..=h).contains(&cy) {
            return Err(format!(
                "intrinsics {fx},{fy},{cx},{cy}: the principal point ({cx}, {cy}) lies outside this \
                 {width}×{height} image; intrinsics calibrated at another resolution scale with it \
                 (all four by the ratio of the widths)"
            ));
        }
        Ok(())
    }
}

/// Fields of view (degrees) a camera's intrinsics may imply and still be believed: a 1000 mm
/// (35 mm-equivalent) telephoto sees about 2°, a fisheye's pinhole model breaks down well
/// before 170°. Outside it the numbers are garbage (an EXIF FocalPlaneXResolution of 1e-30, a
/// 35 mm value of 65535, a focal length typed in millimetres), and a calibrated search at such
/// a focal length answers nonsense.
pub const PLAUSIBLE_FOV_DEG: std::ops::RangeInclusive<f64> = 2.0..=170.0;

/// Floor–wall edges, each `[u1, v1, u2, v2]` in raw pixels. The VP is their least-squares
/// intersection; the median line is the locus of midpoints between the left and right edge at
/// equal rows. `ceiling` holds ceiling–wall edges, used for the VP only.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Segments {
    #[serde(default)]
    pub left: Vec<[f64; 4]>,
    #[serde(default)]
    pub right: Vec<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ceiling: Vec<[f64; 4]>,
}

/// One line of the journal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnnotationRecord {
    pub schema_version: u32,
    /// Path of the image relative to the journal's folder.
    pub image: String,
    pub sha256: String,
    pub width: u32,
    pub height: u32,
    pub annotator: String,
    /// RFC 3339 time of the action.
    pub time: String,
    pub status: Status,
    /// Vanishing point, raw sub-pixel image coordinates (may lie outside the frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vp: Option<[f64; 2]>,
    /// A second point of the median line, below the VP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<Segments>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<Intrinsics>,
    #[serde(default, skip_serializing_if = "is_set")]
    pub op: Op,
    /// How the marks came about; `None` (absent) reads as [`Origin::Human`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Origin>,
    /// Active time (ms) the annotator had spent on the image when this record was written:
    /// throughput and QA (`corridor stats`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elapsed_ms: Option<u64>,
    /// Only in `proposals.jsonl`: TVS found the VP but not the median line, for this reason; the
    /// proposed median point is straight below the VP (θ_v = 0 assumed, so ω comes from x_v
    /// alone, eq. 4 with θ_v = 0). The annotator says θ_v is missing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial: Option<String>,
}

fn is_set(op: &Op) -> bool {
    *op == Op::Set
}

/// The marks of an `annotated` record, in the form the labeler uses.
#[derive(Debug, Clone, PartialEq)]
pub enum Marks {
    /// VP + second median-line point (preferred when a record has both forms).
    Points {
        vp: [f64; 2],
        median: [f64; 2],
    },
    Segments(Segments),
}

impl AnnotationRecord {
    /// Check what serde can't: finite coordinates, positive size, marks present for `annotated`.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err(format!("image size {}x{} must be positive", self.width, self.height));
        }
        if self.image.is_empty() {
            return Err("empty image path".into());
        }
        let mut coords: Vec<(&str, f64)> = Vec::new();
        if let Some(p) = &self.vp {
            coords.extend(p.iter().map(|&c| ("vp", c)));
        }
        if let Some(p) = &self.median {
            coords.extend(p.iter().map(|&c| ("median", c)));
        }
        if let Some(s) = &self.segments {
            for seg in s.left.iter().chain(&s.right).chain(&s.ceiling) {
                coords.extend(seg.iter().map(|&c| ("segments", c)));
            }
        }
        if let Some(k) = &self.intrinsics {
            coords.extend([("intrinsics", k.fx), ("intrinsics", k.fy), ("intrinsics", k.cx), ("intrinsics", k.cy)]);
        }
        if let Some((field, c)) = coords.iter().find(|(_, c)| !c.is_finite()) {
            return Err(format!("non-finite value {c} in `{field}`"));
        }
        if let Some(k) = &self.intrinsics {
            k.check()?;
        }
        if self.status == Status::Annotated {
            self.marks().map(|_| ())?;
        }
        Ok(())
    }

    /// The marks of an annotated record; an error says which field is missing.
    pub fn marks(&self) -> Result<Marks, String> {
        match (&self.vp, &self.median, &self.segments) {
            (Some(vp), Some(median), _) => Ok(Marks::Points { vp: *vp, median: *median }),
            (_, _, Some(s)) => Ok(Marks::Segments(s.clone())),
            (Some(_), None, None) => Err("`vp` given without `median`".into()),
            (None, Some(_), None) => Err("`median` given without `vp`".into()),
            (None, None, None) => Err("status `annotated` needs `vp` + `median` or `segments`".into()),
        }
    }
}

/// A journal read leniently: every good record with its line, every bad line as an error.
#[derive(Debug, Default)]
pub struct Journal {
    pub records: Vec<(u64, AnnotationRecord)>,
    pub errors: Vec<Located>,
    /// True when the last line had no newline and did not parse: a write torn by a crash.
    pub torn_tail: bool,
    /// Lines (numbers) that are the beginning of a record cut off: the JSON, or a UTF-8
    /// character, ends early. Only a write interrupted by a crash leaves one, and the annotator
    /// seals such a tail with a newline on its next start, so it stays mid-file for good. The
    /// change on it was never confirmed (the append had not returned), so readers skip it with a
    /// warning, where any other bad line ([`Journal::bad_lines`]) is a mistake to name.
    pub cut_short: Vec<u64>,
    /// Lines (numbers, with the version they carry) of a schema this build does not read: a
    /// newer tool wrote them, so nothing this build writes may go into the same journal.
    pub unsupported_versions: Vec<(u64, serde_json::Value)>,
}

impl Journal {
    /// The current state: the last record per (image, annotator), with its line, in image order.
    pub fn latest(&self) -> BTreeMap<(String, String), (u64, &AnnotationRecord)> {
        let mut out = BTreeMap::new();
        for (line, r) in &self.records {
            out.insert((r.image.clone(), r.annotator.clone()), (*line, r));
        }
        out
    }

    /// The unreadable lines that are not [`Journal::cut_short`]: hand edits, another tool's
    /// output, a wrong file. These are the caller's bad input; crash fragments are not.
    pub fn bad_lines(&self) -> impl Iterator<Item = &Located> {
        self.errors.iter().filter(|e| !e.line.is_some_and(|l| self.cut_short.contains(&l)))
    }

    /// The [`Journal::bad_lines`] as one error message (the first five, `FILE:LINE: problem`
    /// each on its own line, and how many more), or `None` when there are none: what `build`,
    /// `eval --annotations` and `tvs --journal` refuse with, the same words in each.
    pub fn bad_lines_message(&self) -> Option<String> {
        let bad: Vec<String> = self.bad_lines().map(|e| e.to_string()).collect();
        let first = bad.first()?;
        if bad.len() == 1 {
            return Some(format!("{first} (not a crash fragment)"));
        }
        let more = if bad.len() > 5 { format!("\n  … and {} more", bad.len() - 5) } else { String::new() };
        Some(format!(
            "{} unreadable journal lines (not crash fragments):\n  {}{more}",
            bad.len(),
            bad[..bad.len().min(5)].join("\n  ")
        ))
    }

    /// The unreadable lines that are crash fragments ([`Journal::cut_short`]).
    pub fn fragments(&self) -> impl Iterator<Item = &Located> {
        self.errors.iter().filter(|e| e.line.is_some_and(|l| self.cut_short.contains(&l)))
    }
}

/// What a [`Journal::cut_short`] line is, after the parser's own words in its message.
pub const CUT_SHORT: &str = "a write torn by a crash; that change was never saved, the line is skipped";

/// Parse one journal line (already known to be non-empty).
pub fn parse_record(text: &str) -> Result<AnnotationRecord, String> {
    parse_line(text).map_err(|e| e.message)
}

/// Why a line is no record: the message, and the `schema_version` it carries when that version
/// is the reason (a newer tool wrote it: [`Journal::unsupported_versions`]).
struct LineError {
    message: String,
    other_version: Option<serde_json::Value>,
    /// The JSON ended early (serde's `Category::Eof`): the text is a prefix of a value.
    cut_short: bool,
}

impl From<String> for LineError {
    fn from(message: String) -> Self {
        LineError { message, other_version: None, cut_short: false }
    }
}

fn parse_line(text: &str) -> Result<AnnotationRecord, LineError> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        let cut_short = e.classify() == serde_json::error::Category::Eof;
        let message =
            if cut_short { format!("record cut short ({e}): {CUT_SHORT}") } else { format!("malformed JSON: {e}") };
        LineError { message, other_version: None, cut_short }
    })?;
    let version = value.get("schema_version").ok_or_else(|| "missing `schema_version`".to_string())?;
    match version.as_u64() {
        Some(v) if v == u64::from(SCHEMA_VERSION) => {}
        _ => {
            return Err(LineError {
                message: format!("unsupported schema_version {version} (this build reads {SCHEMA_VERSION})"),
                other_version: Some(version.clone()),
                cut_short: false,
            });
        }
    }
    let mut record: AnnotationRecord = serde_json::from_value(value).map_err(|e| format!("bad record: {e}"))?;
    record.image = normalized_image_path(&record.image);
    record.validate()?;
    Ok(record)
}

/// Whether a record's `image` names a file inside the journal's folder (relative, no `..`): the
/// only kind a label or a dataset may be made from — anything else reads whatever lies there.
pub fn image_inside_folder(image: &str) -> bool {
    !image.is_empty()
        && Path::new(image)
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_) | std::path::Component::CurDir))
}

/// What a path outside the folder is called wherever one is refused.
pub const OUTSIDE_FOLDER: &str = "path leaves the source folder (absolute or with ..)";

/// `image` with its `.` and empty segments dropped (`./images//a.jpg` → `images/a.jpg`), so two
/// spellings of one file are one key of "the last record per (image, annotator) wins"; a hand-
/// edited or scripted journal otherwise kept an older record of the same photo beside the newer.
/// (`..` stays: such a path leaves the folder and is refused where it is used.)
pub fn normalized_image_path(image: &str) -> String {
    let parts: Vec<&str> = image.split('/').filter(|p| !p.is_empty() && *p != ".").collect();
    let joined = parts.join("/");
    if image.starts_with('/') { format!("/{joined}") } else { joined }
}

/// Read a journal. I/O failure is an error; bad lines are collected in [`Journal::errors`] so the
/// caller can report all of them and still use the good ones.
pub fn read_journal(path: &Path) -> Result<Journal, SchemaError> {
    let bytes = std::fs::read(path).map_err(|e| SchemaError::io(path, e))?;
    Ok(parse_journal(path, &bytes))
}

/// [`read_journal`] on bytes already in memory; `path` only names the source in errors.
pub fn parse_journal(path: &Path, bytes: &[u8]) -> Journal {
    let mut journal = Journal::default();
    // A UTF-8 byte-order mark (Windows editors add one when they save) is not part of line 1.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let ends_with_newline = bytes.ends_with(b"\n");
    let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
    let n = lines.len();
    for (i, raw) in lines.into_iter().enumerate() {
        let line_no = i as u64 + 1;
        let last = i + 1 == n && !ends_with_newline;
        // Never decode lossily: a record with a replaced byte would silently name another file.
        let line = match std::str::from_utf8(raw) {
            Ok(l) => l,
            Err(e) => {
                if last {
                    journal.torn_tail = true;
                }
                // No error length: the line ends inside a character, as a torn write can.
                let msg = if e.error_len().is_none() {
                    journal.cut_short.push(line_no);
                    format!("record cut short (inside a character at byte {}): {CUT_SHORT}", e.valid_up_to() + 1)
                } else {
                    format!("invalid UTF-8 at byte {} of the line; line ignored", e.valid_up_to() + 1)
                };
                journal.errors.push(Located::new(path, Some(line_no), msg));
                continue;
            }
        };
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        match parse_line(trimmed) {
            Ok(r) => journal.records.push((line_no, r)),
            Err(LineError { message: msg, other_version, cut_short }) => {
                if last {
                    journal.torn_tail = true;
                }
                if cut_short {
                    journal.cut_short.push(line_no);
                }
                if let Some(v) = other_version {
                    journal.unsupported_versions.push((line_no, v));
                }
                let msg = if last && !cut_short { format!("{msg} (torn last line, ignored)") } else { msg };
                journal.errors.push(Located::new(path, Some(line_no), msg));
            }
        }
    }
    journal
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_that_cannot_be_this_images_say_why() {
        let k = |fx, fy, cx, cy| Intrinsics { fx, fy, cx, cy };
        // The York Urban camera on its 640 × 480 frames: 2·atan(320 / 674.9) = 50.7°.
        assert_eq!(k(674.9, 674.9, 307.6, 251.5).check_for(640, 480), Ok(()));
        // A phone's 4.2 mm typed as pixels: 2·atan(320 / 4.2) = 178.5°.
        let e = k(4.2, 4.2, 320.0, 240.0).check_for(640, 480).unwrap_err();
        assert!(e.contains("178.5° horizontal field of view") && e.contains("in pixels"), "{e}");
        // The 2° telephoto end: 2·atan(320 / 9166) = 4.0° passes, 2·atan(320 / 20000) = 1.8° does not.
        assert_eq!(k(9166.0, 9166.0, 320.0, 240.0).check_for(640, 480), Ok(()));
        assert!(k(20000.0, 20000.0, 320.0, 240.0).check_for(640, 480).unwrap_err().contains("1.8°"));
        // 1920 × 1080 intrinsics on a 640 × 480 frame: the principal point is off the image.
        let e = k(1500.0, 1500.0, 960.0, 540.0).check_for(640, 480).unwrap_err();
        assert!(e.contains("principal point (960, 540) lies outside this 640×480 image"), "{e}");
        // fy in other units than fx.
        assert!(k(500.0, 1200.0, 320.0, 240.0).check_for(640, 480).unwrap_err().contains("2.40 × fx"));
        // And what `check` refuses, first.
        assert!(k(-500.0, 500.0, 320.0, 240.0).check_for(640, 480).unwrap_err().contains("positive"));
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_record() {
        let text = format!("\u{feff}{}\n", line(r#","status":"unreliable""#));
        let j = parse_journal(Path::new("j.jsonl"), text.as_bytes());
        assert!(j.errors.is_empty(), "{:?}", j.errors);
        assert_eq!(j.records.len(), 1);
    }

    #[test]
    fn two_spellings_of_one_image_are_one_key() {
        for (given, want) in [
            ("images/a.jpg", "images/a.jpg"),
            ("./images/a.jpg", "images/a.jpg"),
            ("images//./a.jpg", "images/a.jpg"),
            ("/abs/./a.jpg", "/abs/a.jpg"),
            ("../x.jpg", "../x.jpg"),
        ] {
            assert_eq!(normalized_image_path(given), want, "{given}");
        }
        let text = format!(
            "{}\n{}\n",
            line(r#","status":"unreliable""#).replace("\"a.png\"", "\"./a.png\""),
            line(r#","status":"skipped""#)
        );
        let j = parse_journal(Path::new("j.jsonl"), text.as_bytes());
        let latest = j.latest();
        assert_eq!(latest.len(), 1, "{latest:?}");
        assert_eq!(latest.values().next().unwrap().1.status, Status::Skipped);
    }

    #[test]
    fn invalid_utf8_is_named_not_decoded_lossily() {
        let good = r#"{"schema_version":1,"image":"a.png","sha256":"00","width":224,"height":224,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"unreliable"}"#;
        let mut bytes = format!("{good}\n").into_bytes();
        bytes.extend(
            good.replace("a.png", "b\u{e9}.png").into_bytes().iter().map(|&b| if b == 0xC3 { 0xFF } else { b }),
        );
        bytes.push(b'\n');
        let j = parse_journal(Path::new("j.jsonl"), &bytes);
        assert_eq!(j.records.len(), 1);
        assert_eq!(j.errors.len(), 1);
        let e = j.errors[0].to_string();
        assert!(e.starts_with("j.jsonl:2: invalid UTF-8 at byte"), "{e}");
    }

    fn line(extra: &str) -> String {
        format!(
            r#"{{"schema_version":1,"image":"a.png","sha256":"00","width":224,"height":224,"annotator":"ann","time":"2026-01-01T00:00:00Z"{extra}}}"#
        )
    }

    #[test]
    fn reads_points_and_segments() {
        let text = format!(
            "{}\n{}\n",
            line(r#","status":"annotated","vp":[150,100],"median":[60,224]"#),
            line(r#","status":"annotated","segments":{"left":[[0,200,50,150]],"right":[[224,200,170,150]]}"#)
        );
        let j = parse_journal(Path::new("j.jsonl"), text.as_bytes());
        assert!(j.errors.is_empty(), "{:?}", j.errors);
        assert_eq!(j.records[0].1.marks().unwrap(), Marks::Points { vp: [150.0, 100.0], median: [60.0, 224.0] });
        assert!(matches!(j.records[1].1.marks().unwrap(), Marks::Segments(_)));
        // Both lines are for the same (image, annotator): the last one wins.
        let latest = j.latest();
        assert_eq!(latest.len(), 1);
        assert_eq!(latest.values().next().unwrap().0, 2);
    }

    #[test]
    fn rejects_unknown_version_status_and_missing_marks_with_line_numbers() {
        let text = format!(
            "{}\n{}\n{}\n{}\n",
            line(r#","status":"skipped""#).replace("\"schema_version\":1", "\"schema_version\":7"),
            line(r#","status":"maybe""#),
            line(r#","status":"annotated","vp":[1,2]"#),
            "{not json"
        );
        let j = parse_journal(Path::new("j.jsonl"), text.as_bytes());
        assert!(j.records.is_empty());
        let msgs: Vec<String> = j.errors.iter().map(|e| e.to_string()).collect();
        assert!(msgs[0].starts_with("j.jsonl:1: unsupported schema_version 7"), "{}", msgs[0]);
        assert!(msgs[1].starts_with("j.jsonl:2: bad record: unknown variant `maybe`"), "{}", msgs[1]);
        assert!(msgs[2].contains("j.jsonl:3: `vp` given without `median`"), "{}", msgs[2]);
        assert!(msgs[3].starts_with("j.jsonl:4: malformed JSON"), "{}", msgs[3]);
        assert!(!j.torn_tail);
    }

    /// The refusal names the first five bad lines by number and counts the rest; a crash
    /// fragment is not among them, and a journal with only fragments has no refusal.
    #[test]
    fn the_bad_lines_message_names_five_counts_the_rest_and_skips_fragments() {
        let good = line(r#","status":"unreliable""#);
        let fragment = &good[..good.len() / 2];
        let text = format!("{good}\n{fragment}\n{}\n", ["oops"; 7].join("\n"));
        let msg = parse_journal(Path::new("j.jsonl"), text.as_bytes()).bad_lines_message().unwrap();
        assert!(
            msg.starts_with("7 unreadable journal lines (not crash fragments):\n  j.jsonl:3: malformed JSON"),
            "{msg}"
        );
        assert!(msg.contains("j.jsonl:7:") && !msg.contains("j.jsonl:8:") && !msg.contains("j.jsonl:2:"), "{msg}");
        assert!(msg.ends_with("… and 2 more"), "{msg}");
        let one = parse_journal(Path::new("j.jsonl"), format!("{good}\noops\n").as_bytes());
        assert!(one.bad_lines_message().unwrap().ends_with("(not a crash fragment)"));
        let torn = parse_journal(Path::new("j.jsonl"), format!("{good}\n{fragment}\n{good}\n").as_bytes());
        assert_eq!(torn.bad_lines_message(), None);
    }

    #[test]
    fn torn_last_line_is_reported_and_the_rest_kept() {
        let good = line(r#","status":"unreliable""#);
        let text = format!("{good}\n{}", &good[..good.len() / 2]);
        let j = parse_journal(Path::new("j.jsonl"), text.as_bytes());
        assert_eq!(j.records.len(), 1);
        assert!(j.torn_tail);
        assert!(j.errors[0].to_string().contains("record cut short"), "{}", j.errors[0]);
        assert_eq!(j.cut_short, [2]);
    }

    /// A write torn at any byte leaves a line that is a crash fragment, and nothing else is one:
    /// each prefix of a real record (a two-byte character in it, so some cuts fall inside a
    /// character) is `cut_short`, while a hand edit's typo, a wrong value, a line of prose and a
    /// newer schema are [`Journal::bad_lines`].
    #[test]
    fn every_prefix_of_a_record_is_a_crash_fragment_and_a_typo_is_not() {
        let good = line(r#","status":"annotated","vp":[120.5,80],"median":[60,224]"#)
            .replace(r#""annotator":"ann""#, r#""annotator":"Zoë""#);
        assert!(parse_record(&good).is_ok());
        let bytes = good.as_bytes();
        for cut in 1..bytes.len() {
            // Sealed mid-file (what the annotator leaves) and torn at the very end.
            let nl: &[u8] = b"\n";
            for text in [[&bytes[..cut], nl, bytes, nl].concat(), [bytes, nl, &bytes[..cut]].concat()] {
                let j = parse_journal(Path::new("j.jsonl"), &text);
                assert_eq!(j.records.len(), 1, "cut at {cut}");
                assert_eq!(j.cut_short.len(), 1, "cut at {cut}: {:?}", j.errors);
                assert_eq!(j.bad_lines().count(), 0, "cut at {cut}");
                assert!(j.fragments().all(|e| e.message.starts_with("record cut short")), "{:?}", j.errors);
            }
        }
        let typos = [
            good.replacen(',', " ", 1),                                   // a comma deleted
            good.replace("120.5", "12O.5"),                               // a letter for a digit
            good.replace("annotated", "annotatd"),                        // an unknown status
            good.replace(r#""vp":[120.5,80],"#, ""),                      // a mark deleted
            "these are my notes".to_string(),                             // prose
            good.replace("\"schema_version\":1", "\"schema_version\":7"), // a newer tool
            format!("{good}}}"),                                          // a brace too many
        ];
        for t in &typos {
            let j = parse_journal(Path::new("j.jsonl"), format!("{t}\n{good}\n").as_bytes());
            assert!(j.cut_short.is_empty(), "{t}: {:?}", j.errors);
            assert_eq!(j.bad_lines().count(), 1, "{t}");
        }
        // A byte that is never UTF-8 is no torn character.
        let j = parse_journal(Path::new("j.jsonl"), &[&b"{\"a\xff\":1}\n"[..], bytes].concat());
        assert!(j.cut_short.is_empty() && j.bad_lines().count() == 1, "{:?}", j.errors);
    }

    #[test]
    fn origin_and_elapsed_are_optional_and_round_trip() {
        // An old record (no origin, no elapsed_ms) reads as human with no time.
        let old = parse_record(&line(r#","status":"annotated","vp":[1,2],"median":[3,4]"#)).unwrap();
        assert_eq!((old.origin, old.elapsed_ms), (None, None));
        assert!(!serde_json::to_string(&old).unwrap().contains("origin"));
        let new = parse_record(&line(
            r#","status":"annotated","vp":[1,2],"median":[3,4],"origin":"proposal_edited","elapsed_ms":1520"#,
        ))
        .unwrap();
        assert_eq!((new.origin, new.elapsed_ms), (Some(Origin::ProposalEdited), Some(1520)));
        let text = serde_json::to_string(&new).unwrap();
        assert!(text.contains(r#""origin":"proposal_edited""#) && text.contains(r#""elapsed_ms":1520"#), "{text}");
        assert_eq!(parse_record(&text).unwrap(), new);
        let bad = parse_record(&line(r#","status":"skipped","origin":"robot""#)).unwrap_err();
        assert!(bad.contains("unknown variant `robot`"), "{bad}");
    }

    #[test]
    fn round_trips_through_json() {
        let r = parse_record(&line(r#","status":"annotated","vp":[1.25,2.5],"median":[3,400],"op":"undo""#)).unwrap();
        let back = parse_record(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(r, back);
        assert_eq!(back.op, Op::Undo);
    }
}
