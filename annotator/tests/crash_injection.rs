//! Crash injection for the annotation journal, SQLite's way: a child process records random
//! changes through the real [`Session`] (the code behind every key and click of the app) and
//! prints each change before it starts (`WILL`, with the state it predicts) and once it is
//! confirmed saved (`OK`, with the state it now shows). The parent SIGKILLs it at a random
//! moment — between changes, inside an fsync, halfway through a line — 100 times over the same
//! folder, and after every kill reopens the folder and checks that
//! - every change the child confirmed is there, undo/redo depths included;
//! - the one change in flight is either wholly there or wholly absent;
//! - nothing else changed, and the only unreadable lines are the fragments of torn writes.
//!
//! Headless (no window): the same `Session::open` / `click` / `set_status` / `undo` / `redo`
//! the UI calls, with image metadata filled in as the loader would. Runs in a few seconds.

use corridor_annotator::history::ImageState;
use corridor_annotator::session::{ImageMeta, Session};
use corridor_schema::{Marks, read_journal};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::Path;
use std::time::Duration;

const CHILD_DIR: &str = "CORRIDOR_CRASH_CHILD_DIR";
const CHILD_SEED: &str = "CORRIDOR_CRASH_CHILD_SEED";
const IMAGES: usize = 4;
const KILLS: u64 = 100;
const NAME: &str = "crash";

/// The part of an image's state a change can alter, as one comparable line.
fn snapshot(s: &Session, i: usize) -> String {
    let h = s.entry(i).history();
    format!("{:?}|{:?}|{}|{}", h.state(), h.origin(), h.undo_depth(), h.redo_depth())
}

fn open_headless(dir: &Path) -> Session {
    let mut s = Session::open(dir, NAME).unwrap();
    for i in 0..s.len() {
        let path = s.entry(i).path().to_path_buf();
        let (width, height) = image::image_dimensions(&path).unwrap();
        let sha256 = corridor_schema::image_io::sha256_file(&path).unwrap();
        s.set_meta(i, ImageMeta { sha256, width, height });
    }
    s
}

/// The child: random changes forever, each announced and confirmed on stdout.
#[test]
fn crash_child() {
    let (Ok(dir), Ok(seed)) = (std::env::var(CHILD_DIR), std::env::var(CHILD_SEED)) else { return };
    let mut s = open_headless(Path::new(&dir));
    let mut rng = ChaCha8Rng::seed_from_u64(seed.parse().unwrap());
    let mut out = std::io::stdout().lock();
    // The harness has printed "test crash_child ... " without a newline: start a line of our own.
    writeln!(out).unwrap();
    loop {
        s.go_to(rng.random_range(0..IMAGES));
        let i = s.index();
        let h = s.current().clone();
        let (undo, redo) = (h.undo_depth(), h.redo_depth());
        // The change, and the state it must leave (None: it writes nothing).
        let kind = rng.random_range(0..10);
        let predicted = match kind {
            0..=3 => {
                // Sub-pixel clicks on a 1/1024 px grid: their JSON is exact both ways (serde_json
                // without `float_roundtrip` may read an arbitrary f64 back one ulp off).
                let q =
                    |lo: u32, hi: u32, rng: &mut ChaCha8Rng| f64::from(rng.random_range(lo * 1024..hi * 1024)) / 1024.0;
                let vp = [q(10, 54, &mut rng), q(5, 20, &mut rng)];
                let median = [q(0, 64, &mut rng), 48.0];
                let state = ImageState::Annotated(Marks::Points { vp, median });
                Some((format!("{:?}|Human|{}|0", state, undo + 1), Some((vp, median)), None))
            }
            4..=5 => {
                let state =
                    [ImageState::Unreliable, ImageState::Skipped, ImageState::Cleared][rng.random_range(0..3)].clone();
                (&state != h.state()).then(|| (format!("{:?}|Human|{}|0", state, undo + 1), None, Some(state)))
            }
            6..=7 => {
                h.undo_target().map(|t| (format!("{:?}|{:?}|{}|{}", t.state, t.origin, undo - 1, redo + 1), None, None))
            }
            _ => {
                h.redo_target().map(|t| (format!("{:?}|{:?}|{}|{}", t.state, t.origin, undo + 1, redo - 1), None, None))
            }
        };
        let Some((want, points, status)) = predicted else { continue };
        writeln!(out, "WILL {i} {want}").unwrap();
        out.flush().unwrap();
        let before = s.saved_count();
        match (kind, points, status) {
            (0..=3, Some((vp, median)), _) => {
                s.click(vp);
                s.click(median);
            }
            (4..=5, _, Some(state)) => {
                s.set_status(state);
            }
            (6..=7, _, _) => s.undo(),
            _ => s.redo(),
        }
        assert_eq!(s.saved_count(), before + 1, "{:?}", s.save_error());
        let got = snapshot(&s, i);
        assert_eq!(got, want, "the session did what it predicted");
        writeln!(out, "OK {i} {got}").unwrap();
        out.flush().unwrap();
    }
}

fn make_folder(dir: &Path) {
    for k in 0..IMAGES {
        let img = image::RgbImage::from_fn(64, 48, |u, v| image::Rgb([(u * 4) as u8, (v * 5) as u8, (k * 60) as u8]));
        img.save(dir.join(format!("img_{k}.png"))).unwrap();
    }
}

#[test]
fn sigkill_at_100_random_points_never_loses_a_confirmed_change() {
    let dir = tempfile::tempdir().unwrap();
    make_folder(dir.path());
    let journal = dir.path().join("annotations.jsonl");
    // What the folder must hold: the state of every image, from confirmed changes only.
    let mut model: BTreeMap<usize, String> = {
        let s = open_headless(dir.path());
        (0..IMAGES).map(|i| (i, snapshot(&s, i))).collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let (mut torn, mut in_flight_landed, mut in_flight_lost, mut confirmed_total) = (0, 0, 0, 0);
    for kill in 0..KILLS {
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "crash_child", "--nocapture", "--test-threads=1"])
            .env(CHILD_DIR, dir.path())
            .env(CHILD_SEED, kill.to_string())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        // Let it confirm 0–7 changes, then kill it within the next ~3 ms: before, inside or
        // after the next write and its fsync.
        let confirm = rng.random_range(0..8);
        let mut seen = Vec::new();
        let mut oks = 0;
        while oks < confirm {
            let Some(Ok(line)) = lines.next() else { break };
            oks += usize::from(line.starts_with("OK "));
            seen.push(line);
        }
        std::thread::sleep(Duration::from_micros(rng.random_range(0..3000)));
        child.kill().unwrap(); // SIGKILL: no destructor, no flush
        child.wait().unwrap();
        // Lines it printed before dying are confirmations too.
        seen.extend(lines.map_while(Result::ok));
        let mut pending: Option<(usize, String)> = None;
        // (The test harness prints its own lines too: only ours count.)
        seen.retain(|l| l.starts_with("WILL ") || l.starts_with("OK "));
        for line in &seen {
            let mut it = line.splitn(3, ' ');
            let (tag, i, state) = (it.next().unwrap(), it.next().unwrap(), it.next().unwrap_or(""));
            let i: usize = i.parse().unwrap();
            match tag {
                "WILL" => pending = Some((i, state.to_string())),
                "OK" => {
                    assert_eq!(pending.take().map(|p| p.0), Some(i));
                    model.insert(i, state.to_string());
                    confirmed_total += 1;
                }
                _ => panic!("unexpected line {line}"),
            }
        }
        let bytes = std::fs::read(&journal).unwrap_or_default();
        if !bytes.is_empty() && !bytes.ends_with(b"\n") {
            torn += 1;
        }
        // Reopen: the dead child's lock is taken over, and the state is what was confirmed.
        let s = open_headless(dir.path());
        for i in 0..IMAGES {
            let got = snapshot(&s, i);
            match &pending {
                Some((p, predicted)) if *p == i && got == *predicted => {
                    in_flight_landed += 1;
                    model.insert(i, got);
                }
                Some((p, _)) if *p == i => {
                    in_flight_lost += 1;
                    assert_eq!(
                        got, model[&i],
                        "kill {kill}: image {i} is neither before nor after the change in flight"
                    );
                }
                _ => assert_eq!(got, model[&i], "kill {kill}: image {i} lost a confirmed change or changed by itself"),
            }
        }
        if !seen.is_empty() {
            assert!(s.took_over_lock().is_some(), "kill {kill}: the dead child's lock was taken over");
        }
        drop(s);
        // The only unreadable lines are the torn fragments, each cut off on reopen, and every
        // one reads as a crash fragment (what `label`, `stats` and `tvs` skip with a warning),
        // none as a bad line (what they refuse).
        let j = read_journal(&journal).unwrap();
        assert_eq!(j.errors.len(), torn, "kill {kill}: {:?}", j.errors);
        assert_eq!(j.cut_short.len(), torn, "kill {kill}: {:?}", j.errors);
        assert_eq!(j.bad_lines().count(), 0, "kill {kill}: {:?}", j.errors);
        assert!(!j.torn_tail, "reopening closed the torn line");
    }
    eprintln!(
        "{KILLS} kills: {confirmed_total} confirmed changes kept, in-flight change landed {in_flight_landed} / \
         lost {in_flight_lost} times, {torn} torn lines"
    );
    assert!(confirmed_total > 150, "the children recorded too little to test anything ({confirmed_total})");
    assert!(in_flight_landed + in_flight_lost > 10, "too few kills hit a change in flight");
    // And the labeler reads the survivor.
    corridor_core::label::label_journal(&journal, &corridor_core::control::LabelProfile::paper(), None).unwrap();
}
