//! Judge-mode state (paper §IV-C): each judge sees the unreliable images three times, each pass
//! freshly shuffled, and answers LEFT / RIGHT / unsure. Every answer is one fsync'd row of
//! `DIR/judgments.csv` the moment it is given; reopening resumes at the first unanswered image.
//!
//! Reproducibility: pass p's order is the sorted image list shuffled by a ChaCha8 stream seeded
//! with that pass's `block_seed`, which every row of the pass stores. A pass that has rows reuses
//! their seed; a new pass draws a fresh seed (from `--seed` if given, else from the OS), retrying
//! until its order differs from the earlier passes' when more than two orders exist.

use crate::journal::{JOURNAL_FILE, now_rfc3339};
use anyhow::{Context, Result, bail};
use corridor_schema::io::append_line_durable;
use corridor_schema::judgment::{JUDGMENT_COLUMNS, read_judgments};
use corridor_schema::{Choice, JudgmentRow, Status};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};

pub const JUDGMENTS_FILE: &str = "judgments.csv";
pub const PASSES: u8 = 3;

/// Where a judge session stands.
#[derive(Debug)]
pub struct JudgeSession {
    pub dir: PathBuf,
    pub annotator: String,
    /// The unreliable images, sorted (relative paths as in the journal).
    pub images: Vec<String>,
    /// Per pass: its block seed and the order (indices into `images`).
    pub passes: Vec<(u64, Vec<usize>)>,
    /// Every row of the file (all judges), for the summary.
    pub rows: Vec<JudgmentRow>,
    done: HashSet<(u8, String)>,
    /// Seed source for passes not started yet: `Some(s)` = deterministic from `--seed`.
    base_seed: Option<u64>,
    /// A torn last row found (and cut off) on open, for the UI to report.
    pub repaired: Option<String>,
    pub save_error: Option<String>,
    /// One window per (folder, judge): held until the session is dropped.
    _lock: crate::lock::FolderLock,
}

/// The pass and position of the next image to judge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Position {
    pub pass: u8,
    /// 0-based place within the pass.
    pub place: usize,
    pub image: String,
}

/// The shuffled order of `n` images for a block seed.
pub fn order_for(n: usize, block_seed: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(block_seed));
    order
}

/// Seed `attempt` for pass `pass` of `annotator` under a base seed: a SplitMix64 mix of the
/// three, so passes and judges get unrelated streams.
pub fn derived_seed(base: u64, annotator: &str, pass: u8, attempt: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in annotator.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
    }
    let mut z = base ^ h ^ (u64::from(pass) << 56) ^ attempt.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Unreliable images of the journal: those whose last record (for any annotator) says so.
pub fn unreliable_images(dir: &Path) -> Result<Vec<String>> {
    let path = dir.join(JOURNAL_FILE);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let journal = corridor_schema::read_journal(&path)?;
    let set: BTreeSet<String> = journal
        .latest()
        .into_iter()
        .filter(|(_, (_, r))| r.status == Status::Unreliable)
        .map(|((image, _), _)| image)
        .collect();
    Ok(set.into_iter().collect())
}

/// Cut a torn last row (a crash mid-append) off `judgments.csv`, so the file stays a valid CSV;
/// returns a note saying what was cut.
fn repair_torn_tail(path: &Path) -> Result<Option<String>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(None);
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let torn = String::from_utf8_lossy(&bytes[keep..]).into_owned();
    let f = std::fs::OpenOptions::new().write(true).open(path)?;
    f.set_len(keep as u64)?;
    f.sync_all()?;
    Ok(Some(format!("{}: the last row was torn by a crash and was dropped: {torn:?}", path.display())))
}

impl JudgeSession {
    pub fn open(dir: &Path, annotator: &str, base_seed: Option<u64>) -> Result<JudgeSession> {
        let lock = crate::lock::lock_folder(dir, annotator)?;
        let images = unreliable_images(dir)?;
        let path = dir.join(JUDGMENTS_FILE);
        let mut repaired = None;
        let rows = if path.exists() && std::fs::metadata(&path)?.len() > 0 {
            repaired = repair_torn_tail(&path)?;
            read_judgments(&path)?
        } else {
            Vec::new()
        };
        let done = rows.iter().filter(|r| r.annotator == annotator).map(|r| (r.pass, r.image.clone())).collect();
        let mut s = JudgeSession {
            dir: dir.to_path_buf(),
            annotator: annotator.to_string(),
            images,
            passes: Vec::new(),
            rows,
            done,
            base_seed,
            repaired,
            save_error: None,
            _lock: lock,
        };
        s.plan_passes();
        Ok(s)
    }

    pub fn path(&self) -> PathBuf {
        self.dir.join(JUDGMENTS_FILE)
    }

    /// Orders of all passes: stored seeds where rows exist, fresh distinct ones otherwise.
    fn plan_passes(&mut self) {
        let n = self.images.len();
        // n! orders exist; only insist on distinct orders when three of them do.
        let distinct_possible = n >= 3;
        let mut passes: Vec<(u64, Vec<usize>)> = Vec::new();
        for pass in 1..=PASSES {
            let stored =
                self.rows.iter().find(|r| r.annotator == self.annotator && r.pass == pass).map(|r| r.block_seed);
            let seed = match stored {
                Some(s) => s,
                None => {
                    let mut attempt = 0u64;
                    loop {
                        let s = match self.base_seed {
                            Some(b) => derived_seed(b, &self.annotator, pass, attempt),
                            None => rand::random::<u64>(),
                        };
                        let o = order_for(n, s);
                        if !distinct_possible || attempt > 64 || passes.iter().all(|(_, p)| *p != o) {
                            break s;
                        }
                        attempt += 1;
                    }
                }
            };
            passes.push((seed, order_for(n, seed)));
        }
        self.passes = passes;
    }

    /// The next image to judge, or `None` when all passes are done.
    pub fn position(&self) -> Option<Position> {
        for (p, (_, order)) in self.passes.iter().enumerate() {
            let pass = p as u8 + 1;
            for (place, &i) in order.iter().enumerate() {
                let image = &self.images[i];
                if !self.done.contains(&(pass, image.clone())) {
                    return Some(Position { pass, place, image: image.clone() });
                }
            }
        }
        None
    }

    /// Answers given by this judge / total answers due.
    pub fn progress(&self) -> (usize, usize) {
        let mine = self.done.iter().filter(|(_, img)| self.images.binary_search(img).is_ok()).count();
        (mine, self.images.len() * usize::from(PASSES))
    }

    /// Record an answer for the current image: the row is on disk (fsync'd) before this returns
    /// `Ok`, and only then does the session move on.
    pub fn answer(&mut self, choice: Choice, reaction_ms: u64) -> Result<()> {
        let Some(pos) = self.position() else { bail!("all passes are done") };
        let row = JudgmentRow {
            image: pos.image.clone(),
            annotator: self.annotator.clone(),
            pass: pos.pass,
            choice,
            reaction_ms,
            block_seed: self.passes[usize::from(pos.pass - 1)].0,
            time: now_rfc3339(),
        };
        let path = self.path();
        let result = (|| -> Result<()> {
            let empty = !path.exists() || std::fs::metadata(&path)?.len() == 0;
            if empty {
                append_line_durable(&path, &JUDGMENT_COLUMNS.join(","))?;
            }
            append_line_durable(&path, &csv_line(&row)?)?;
            Ok(())
        })();
        match result {
            Ok(()) => {
                self.save_error = None;
                self.done.insert((row.pass, row.image.clone()));
                self.rows.push(row);
                Ok(())
            }
            Err(e) => {
                self.save_error = Some(format!("NOT SAVED: {e:#}"));
                Err(e)
            }
        }
    }

    pub fn summary(&self) -> Summary {
        summarize(&self.rows, &self.images)
    }
}

/// One row as a CSV line (no header, no newline), quoted as the csv crate does.
fn csv_line(row: &JudgmentRow) -> Result<String> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.serialize(row)?;
    w.flush()?;
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{}", e.error()))?;
    let text = String::from_utf8(bytes)?;
    Ok(text.trim_end_matches(['\n', '\r']).to_string())
}

pub use corridor_core::judges::{JudgeConsistency as Consistency, majority};

/// What the end screen shows; computed by corridor-core's [`corridor_core::judges`], the same
/// functions `corridor eval` scores with, so the screen and report.html always agree.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub judges: Vec<Consistency>,
    /// Fleiss' κ over images every judge answered, each judge's answer its majority over the
    /// passes (no majority → unsure); `None` with fewer than two judges or when undefined.
    pub kappa: Option<f64>,
    pub kappa_items: usize,
}

/// Per-judge consistency and inter-judge agreement over `rows` restricted to `images`.
pub fn summarize(rows: &[JudgmentRow], images: &[String]) -> Summary {
    let wanted: BTreeSet<&str> = images.iter().map(String::as_str).collect();
    let judged: Vec<corridor_core::judges::Judged> = rows
        .iter()
        .filter(|r| wanted.contains(r.image.as_str()))
        .map(|r| corridor_core::judges::Judged {
            image: r.image.clone(),
            annotator: r.annotator.clone(),
            pass: r.pass,
            choice: r.choice,
        })
        .collect();
    let k = corridor_core::judges::inter_judge_kappa(&judged);
    Summary { judges: corridor_core::judges::judge_consistency(&judged), kappa: k.kappa, kappa_items: k.items }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(judge: &str, image: &str, pass: u8, choice: Choice) -> JudgmentRow {
        JudgmentRow {
            image: image.into(),
            annotator: judge.into(),
            pass,
            choice,
            reaction_ms: 500,
            block_seed: 1,
            time: "t".into(),
        }
    }

    #[test]
    fn majority_of_three() {
        use Choice::*;
        assert_eq!(majority(&[Left, Left, Right]), Left);
        assert_eq!(majority(&[Right, Unsure, Right]), Right);
        assert_eq!(majority(&[Left, Right, Unsure]), Unsure);
    }

    #[test]
    fn consistency_and_kappa_by_hand() {
        use Choice::*;
        let images: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        let mut rows = Vec::new();
        // Judge x: a = L L L (identical), b = R R L (2 of 3 pairs disagree: 1/3 agree).
        for (p, c) in [(1, Left), (2, Left), (3, Left)] {
            rows.push(row("x", "a", p, c));
        }
        for (p, c) in [(1, Right), (2, Right), (3, Left)] {
            rows.push(row("x", "b", p, c));
        }
        // Judge y agrees with x's majorities: a = L, b = R.
        for p in 1..=3 {
            rows.push(row("y", "a", p, Left));
            rows.push(row("y", "b", p, Right));
        }
        let s = summarize(&rows, &images);
        let x = &s.judges[0];
        assert_eq!((x.annotator.as_str(), x.n_images, x.identical), ("x", 2, 1));
        assert!((x.pairwise.unwrap() - (1.0 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        // Two raters in full agreement on two items with p_L = p_R = 0.5: κ = (1 − 0.5)/(1 − 0.5) = 1.
        assert_eq!(s.kappa_items, 2);
        assert!((s.kappa.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn orders_are_reproducible_from_the_block_seed() {
        assert_eq!(order_for(10, 42), order_for(10, 42));
        assert_ne!(order_for(10, 42), order_for(10, 43));
        let mut o = order_for(10, 7);
        o.sort();
        assert_eq!(o, (0..10).collect::<Vec<_>>());
    }
}
