//! Issue 17: `corridor build` never destroys a user's work and never builds data that is not
//! what the journal says. Each test here failed before the fix (the build deleted its own source
//! with `--out SRC --force`, trusted the journal's paths and hashes, decoded truncated JPEGs as
//! grey, accepted `--folds` larger than the set, and left the staging folders of killed builds).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

mod common;
use common::{corridor, p, stderr as err};

/// A small synthetic source (images/ + annotations.jsonl with real sha256s + judgments.csv).
fn source(dir: &Path, count: u32) -> PathBuf {
    let src = dir.join("src");
    let o = corridor(&["synth", "--out", p(&src), "--count", &count.to_string(), "--seed", "4", "--size", "64x48"]);
    assert!(o.status.success(), "{}", err(&o));
    src
}

/// Every file under `dir` with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap().flatten() {
            let path = e.path();
            if path.is_dir() {
                walk(&path, out);
            } else {
                out.insert(path.clone(), fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, &mut out);
    out
}

fn leftovers(parent: &Path) -> Vec<String> {
    fs::read_dir(parent)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-") || n.contains(".old-"))
        .collect()
}

#[test]
fn out_equal_to_inside_or_around_the_source_is_refused_and_the_source_survives() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 6);
    let before = tree(&src);
    let inside = src.join("images").join("ds");
    let dotted = src.join("images").join("..");
    for out in [src.clone(), dotted, inside, dir.path().to_path_buf()] {
        let o = corridor(&["build", p(&src), "--out", p(&out), "--force"]);
        assert_eq!(o.status.code(), Some(1), "--out {}: {}", out.display(), err(&o));
        let e = err(&o);
        assert!(e.contains("source folder") || e.contains("contains the source"), "{e}");
        assert_eq!(tree(&src), before, "the source changed after --out {}", out.display());
    }
}

#[test]
fn force_replaces_only_a_corridor_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 8);
    let thesis = dir.path().join("thesis");
    fs::create_dir_all(&thesis).unwrap();
    fs::write(thesis.join("chapter1.tex"), "years of work").unwrap();
    let o = corridor(&["build", p(&src), "--out", p(&thesis), "--force"]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("not a corridor dataset"), "{}", err(&o));
    assert_eq!(fs::read_to_string(thesis.join("chapter1.tex")).unwrap(), "years of work");

    // A real dataset is replaced.
    let ds = dir.path().join("ds");
    assert!(corridor(&["build", p(&src), "--out", p(&ds)]).status.success());
    let o = corridor(&["build", p(&src), "--out", p(&ds), "--force", "--seed", "3"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(corridor(&["check", p(&ds)]).status.success());
    assert!(leftovers(dir.path()).is_empty(), "{:?}", leftovers(dir.path()));
}

#[test]
fn a_replaced_photo_and_paths_outside_the_folder_are_named_and_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 8);
    // A file outside the source folder, and journal records pointing at it both ways.
    let secret = dir.path().join("secret.png");
    image::RgbImage::from_pixel(64, 48, image::Rgb([200, 10, 10])).save(&secret).unwrap();
    let journal = src.join("annotations.jsonl");
    let text = fs::read_to_string(&journal).unwrap();
    let first = text.lines().find(|l| l.contains("\"status\":\"annotated\"")).unwrap().to_string();
    let rec: serde_json::Value = serde_json::from_str(&first).unwrap();
    let image = rec["image"].as_str().unwrap().to_string();
    let mut extra = String::new();
    for (i, path) in ["../secret.png".to_string(), p(&secret).to_string()].iter().enumerate() {
        let mut r = rec.clone();
        r["image"] = serde_json::json!(path);
        r["annotator"] = serde_json::json!(format!("evil{i}"));
        extra += &format!("{r}\n");
    }
    fs::write(&journal, text + &extra).unwrap();
    // Replace an annotated photo after annotation (same size, other content).
    image::RgbImage::from_pixel(64, 48, image::Rgb([1, 2, 3])).save(src.join(&image)).unwrap();

    let ds = dir.path().join("ds");
    let o = corridor(&["build", p(&src), "--out", p(&ds)]);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    assert!(e.contains(&format!("{image}: the file changed since it was annotated")), "{e}");
    assert!(e.contains("../secret.png: path leaves the source folder"), "{e}");
    assert!(e.contains(&format!("{}: path leaves the source folder", p(&secret))), "{e}");
    let meta = fs::read_to_string(ds.join("metadata.csv")).unwrap();
    let id = Path::new(&image).file_stem().unwrap().to_string_lossy().into_owned();
    assert!(!meta.contains(&format!("images/{id}__")), "the changed photo was built:\n{meta}");
    assert!(!meta.contains("secret"), "{meta}");
}

/// A journal line that is no record and no crash fragment (a hand edit, a newer tool's record)
/// stops the build before anything is written, so a `--force` rebuild cannot replace a good
/// dataset with one that silently lacks that image; `--skip-bad-lines` builds without it, named.
/// A crash fragment mid-file (what the annotator leaves after a torn write) never stops it.
#[test]
fn a_hand_edited_journal_line_stops_the_build_unless_it_is_skipped_on_purpose() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 8);
    let ds = dir.path().join("ds");
    assert!(corridor(&["build", p(&src), "--out", p(&ds)]).status.success());
    let before = tree(&ds);
    let journal = src.join("annotations.jsonl");
    let text = fs::read_to_string(&journal).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let k = lines.iter().position(|l| l.contains("\"status\":\"annotated\"")).unwrap();
    let edited = lines[k].clone();
    let image = serde_json::from_str::<serde_json::Value>(&edited).unwrap()["image"].as_str().unwrap().to_string();
    // A quote lost in an editor: malformed JSON, not a prefix of a record.
    lines[k] = edited.replacen("\"status\"", "status\"", 1);
    fs::write(&journal, lines.join("\n") + "\n").unwrap();

    let o = corridor(&["build", p(&src), "--out", p(&ds), "--force"]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    let e = err(&o);
    assert!(e.contains(&format!("annotations.jsonl:{}: malformed JSON", k + 1)), "{e}");
    assert!(e.contains("nothing written") && e.contains("--skip-bad-lines"), "{e}");
    assert_eq!(tree(&ds), before, "a refused build changed the dataset");

    let o = corridor(&["build", p(&src), "--out", p(&ds), "--force", "--skip-bad-lines"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains(&format!("journal: {}:{}: malformed JSON", p(&journal), k + 1)), "{}", err(&o));
    let id = Path::new(&image).file_stem().unwrap().to_string_lossy().into_owned();
    let meta = fs::read_to_string(ds.join("metadata.csv")).unwrap();
    assert!(!meta.contains(&format!("images/{id}__")), "the skipped line's image was built:\n{meta}");

    // The same line torn by a crash instead (a prefix of the record, sealed by a newline).
    lines[k] = edited[..edited.len() / 2].to_string();
    fs::write(&journal, lines.join("\n") + "\n").unwrap();
    let o = corridor(&["build", p(&src), "--out", p(&ds), "--force"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("record cut short"), "{}", err(&o));
    assert!(leftovers(dir.path()).is_empty(), "{:?}", leftovers(dir.path()));
}

#[test]
fn a_truncated_jpeg_is_skipped_by_name_not_built_as_grey() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let o = corridor(&["synth", "--out", p(&src), "--count", "6", "--seed", "4", "--size", "64x48", "--format", "jpg"]);
    assert!(o.status.success(), "{}", err(&o));
    // Cut one annotated JPEG at 2/3 and record the cut file's hash (the annotator saw it so).
    let journal = src.join("annotations.jsonl");
    let text = fs::read_to_string(&journal).unwrap();
    let line = text.lines().find(|l| l.contains("\"status\":\"annotated\"")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(line).unwrap();
    let image = rec["image"].as_str().unwrap();
    let bytes = fs::read(src.join(image)).unwrap();
    let cut = &bytes[..bytes.len() * 2 / 3];
    fs::write(src.join(image), cut).unwrap();
    let sha = corridor_schema::image_io::sha256_hex(cut);
    fs::write(&journal, text.replace(rec["sha256"].as_str().unwrap(), &sha)).unwrap();
    let ds = dir.path().join("ds");
    let o = corridor(&["build", p(&src), "--out", p(&ds)]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains(image) && err(&o).contains("ends prematurely"), "{}", err(&o));
    // `corridor tvs` names it too, exit 1.
    let o = corridor(&["tvs", p(&src.join(image))]);
    assert_eq!(o.status.code(), Some(1));
    assert!(err(&o).contains("ends prematurely"), "{}", err(&o));
}

#[test]
fn more_folds_than_sources_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 6);
    let o = corridor(&["build", p(&src), "--out", p(&dir.path().join("ds")), "--folds", "50"]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("--folds 50 is more than"), "{}", err(&o));
    assert!(!dir.path().join("ds").exists());
}

/// SIGKILL (and SIGINT) a build at random moments: nothing but a complete dataset ever sits
/// under the final name, and the rerun removes whatever the killed build left.
#[test]
fn killed_and_interrupted_builds_leave_nothing_half_written() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 60);
    let ds = dir.path().join("ds");
    // How long one build takes here, to spread the kills over it.
    let t = std::time::Instant::now();
    assert!(corridor(&["build", p(&src), "--out", p(&ds), "--threads", "1"]).status.success());
    let full = t.elapsed().as_millis().max(20) as u64;
    fs::remove_dir_all(&ds).unwrap();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    for round in 0..12 {
        let signal = if round % 2 == 0 { "-KILL" } else { "-INT" };
        let mut args = vec!["build", p(&src), "--out", p(&ds), "--threads", "1"];
        if ds.exists() {
            args.push("--force");
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_corridor"))
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(next() % full));
        let _ = Command::new("kill").arg(signal).arg(child.id().to_string()).status();
        let status = child.wait().unwrap();
        // Killed by SIGINT itself: it arrived before the process installed its handler (it never
        // started building, and an earlier round's SIGKILL leftover is for the next build to
        // remove). Otherwise an interrupted build cleans up after itself at once.
        let died_of_the_signal = std::os::unix::process::ExitStatusExt::signal(&status).is_some();
        if signal == "-INT" && !status.success() && !died_of_the_signal {
            assert!(leftovers(dir.path()).is_empty(), "round {round}: {:?}", leftovers(dir.path()));
        }
        if ds.exists() {
            let o = corridor(&["check", p(&ds)]);
            assert!(o.status.success(), "round {round} ({signal}): a half dataset under the final name: {}", err(&o));
        }
    }
    // The rerun cleans what the SIGKILLed builds left and publishes a complete dataset.
    let mut args = vec!["build", p(&src), "--out", p(&ds)];
    if ds.exists() {
        args.push("--force");
    }
    let o = corridor(&args);
    assert!(o.status.success(), "{}", err(&o));
    assert!(leftovers(dir.path()).is_empty(), "{:?}", leftovers(dir.path()));
    assert!(corridor(&["check", p(&ds)]).status.success());
}

/// A build that could build nothing is an error, and with `--force` it leaves the dataset it
/// would have replaced as it was (it used to swap in an empty one and exit 0): a source whose
/// images/ is missing, and one whose journal is empty or unreadable.
#[test]
fn a_build_of_nothing_is_an_error_and_replaces_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 8);
    let ds = dir.path().join("ds");
    assert!(corridor(&["build", p(&src), "--out", p(&ds)]).status.success());
    let before = tree(&ds);

    let no_images = dir.path().join("no_images");
    fs::create_dir_all(&no_images).unwrap();
    fs::copy(src.join("annotations.jsonl"), no_images.join("annotations.jsonl")).unwrap();
    let o = corridor(&["build", p(&no_images), "--out", p(&ds), "--force"]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("none of the 8 images") && err(&o).contains("left as it was"), "{}", err(&o));
    assert_eq!(tree(&ds), before, "the old dataset changed");

    for (journal, want) in [("", "no record to build from"), ("garbage\n", "annotations.jsonl:1: malformed JSON")] {
        let empty = dir.path().join("empty");
        let _ = fs::remove_dir_all(&empty);
        fs::create_dir_all(&empty).unwrap();
        fs::write(empty.join("annotations.jsonl"), journal).unwrap();
        let o = corridor(&["build", p(&empty), "--out", p(&ds), "--force"]);
        assert_eq!(o.status.code(), Some(1), "{journal:?}: {}", err(&o));
        assert!(err(&o).contains(want) && err(&o).contains("nothing written"), "{}", err(&o));
        assert_eq!(tree(&ds), before, "{journal:?}: the old dataset changed");
        let fresh = dir.path().join("fresh");
        assert_eq!(corridor(&["build", p(&empty), "--out", p(&fresh)]).status.code(), Some(1));
        assert!(!fresh.exists());
    }
    assert!(leftovers(dir.path()).is_empty(), "{:?}", leftovers(dir.path()));
}

/// `pipeline --force` checks that OUT/run is a run before the build replaces OUT/dataset.
#[test]
fn pipeline_force_refuses_before_replacing_anything() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 8);
    let out = dir.path().join("po");
    fs::create_dir_all(out.join("run")).unwrap();
    fs::write(out.join("run").join("notes.txt"), "mine").unwrap();
    assert!(corridor(&["build", p(&src), "--out", p(&out.join("dataset")), "--seed", "3"]).status.success());
    let before = tree(&out);
    let o = corridor(&["pipeline", p(&src), "--out", p(&out), "--epochs", "1", "--force"]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("is not a corridor run"), "{}", err(&o));
    assert_eq!(tree(&out), before);
}

/// `label --out` replaces a labels.csv, never another file: the journal itself, most of all.
#[test]
fn label_never_writes_over_the_journal() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 4);
    let journal = src.join("annotations.jsonl");
    let saved = fs::read(&journal).unwrap();
    for victim in [journal.clone(), src.join("judgments.csv")] {
        let before = fs::read(&victim).unwrap();
        let o = corridor(&["label", p(&journal), "--out", p(&victim)]);
        assert_eq!(o.status.code(), Some(1), "{}", err(&o));
        assert!(err(&o).contains("is not a labels.csv"), "{}", err(&o));
        assert_eq!(fs::read(&victim).unwrap(), before);
    }
    assert_eq!(fs::read(&journal).unwrap(), saved);
    let labels = dir.path().join("labels.csv");
    for _ in 0..2 {
        let o = corridor(&["label", p(&journal), "--out", p(&labels)]);
        assert!(o.status.success(), "re-labeling replaces a labels.csv: {}", err(&o));
    }

    // A record naming a file outside the folder is a bad record, as `build` treats it: no row
    // that `augment` would then read from wherever it points.
    let text = String::from_utf8(saved).unwrap();
    let first = text.lines().find(|l| l.contains("\"status\":\"annotated\"")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(first).unwrap();
    let mut evil = rec.clone();
    evil["image"] = serde_json::json!("../../etc/secret.png");
    evil["annotator"] = serde_json::json!("evil");
    let evil_journal = dir.path().join("evil.jsonl");
    fs::write(&evil_journal, format!("{rec}\n{evil}\n")).unwrap();
    let o = corridor(&["label", p(&evil_journal), "--out", p(&labels)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(err(&o).contains("evil.jsonl:2: ../../etc/secret.png: path leaves the source folder"), "{}", err(&o));
    let rows = fs::read_to_string(&labels).unwrap();
    assert_eq!(rows.lines().count(), 2, "{rows}");
    assert!(!rows.contains("secret"));
}

/// `check` rejects a metadata row whose file lies outside the dataset's images/ folder.
#[test]
fn check_rejects_a_file_name_outside_images() {
    let dir = tempfile::tempdir().unwrap();
    let src = source(dir.path(), 6);
    let ds = dir.path().join("ds");
    assert!(corridor(&["build", p(&src), "--out", p(&ds)]).status.success());
    let meta = fs::read_to_string(ds.join("metadata.csv")).unwrap();
    let first = meta.lines().nth(1).unwrap().split(',').next().unwrap().to_string();
    fs::write(ds.join("metadata.csv"), meta.replacen(&first, &format!("images/../../elsewhere/{}", &first[7..]), 1))
        .unwrap();
    let o = corridor(&["check", p(&ds)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err(&o).contains("metadata.csv:2:") && err(&o).contains("is not a file directly in images/"),
        "{}",
        err(&o)
    );
}
