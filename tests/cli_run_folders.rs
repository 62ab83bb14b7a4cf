//! Run folders through the real binary: a damaged config.json is refused when a run is loaded,
//! a `train` that fails before its first epoch leaves no stub behind, and `--resume` never
//! rewrites a run to fewer epochs than it holds. Tiny runs (small CNN, 32 px, 1–2 epochs) on a
//! dataset built from a copy of sample_data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

fn corridor() -> Command {
    Command::new(env!("CARGO_BIN_EXE_corridor"))
}

/// `corridor train DATA --out RUN --model small --input-size 32 --quiet` plus `extra`.
fn train(data: &Path, run: &Path, extra: &[&str]) -> Output {
    let mut c = corridor();
    c.arg("train").arg(data).arg("--out").arg(run);
    c.args(["--model", "small", "--input-size", "32", "--quiet"]).args(extra);
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), stderr(o));
}

/// `corridor build` of a copy of sample_data into `dir/ds` (sample_data itself stays as it is).
fn dataset(dir: &Path) -> PathBuf {
    let src = common::checkout().join("sample_data");
    let sd = dir.join("sd");
    std::fs::create_dir_all(sd.join("images")).unwrap();
    for sub in ["", "images"] {
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() {
                std::fs::copy(e.path(), sd.join(sub).join(e.file_name())).unwrap();
            }
        }
    }
    let ds = dir.join("ds");
    let o = corridor().arg("build").arg(&sd).arg("--out").arg(&ds).output().unwrap();
    assert_ok(&o);
    ds
}

/// A copy of `run` whose config.json says `"input_size": size`.
fn with_input_size(run: &Path, to: &Path, size: u32) -> PathBuf {
    std::fs::create_dir_all(to).unwrap();
    for f in ["config.json", "best.bpk"] {
        std::fs::copy(run.join(f), to.join(f)).unwrap();
    }
    let mut c: serde_json::Value = serde_json::from_slice(&std::fs::read(to.join("config.json")).unwrap()).unwrap();
    c["train"]["input_size"] = size.into();
    std::fs::write(to.join("config.json"), serde_json::to_vec_pretty(&c).unwrap()).unwrap();
    to.to_path_buf()
}

#[test]
fn a_bad_input_size_in_a_loaded_config_is_refused_with_the_trains_range() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dataset(dir.path());
    let image = ds.join("images/synth_000000__clean.png");
    let run = dir.path().join("run");
    assert_ok(&train(&ds, &run, &["--epochs", "1"]));

    // 0 panicked, 100000 aborted on a 30 GB allocation, 7 answered though train refuses it.
    for (size, rule) in [(0, "8..=1024 for small, got 0"), (100_000, "got 100000"), (7, "got 7")] {
        let bad = with_input_size(&run, &dir.path().join(format!("bad{size}")), size);
        let o = corridor().arg("predict").arg(&bad).arg(&image).output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "input_size {size}: {err}");
        assert!(err.contains(&bad.join("config.json").display().to_string()) && err.contains(rule), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        // `train --init` reads the same config.json, by the same rule, and writes nothing.
        let out = dir.path().join(format!("init{size}"));
        let o = train(&ds, &out, &["--epochs", "1", "--init", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(rule), "{}", stderr(&o));
        assert!(!out.exists());
    }

    // The heatmap model's multiple of 32, on the bundled model.
    let synth = common::checkout().join("models/synth");
    let bad = with_input_size(&synth, &dir.path().join("heat40"), 40);
    let o = corridor().arg("predict").arg(&bad).arg(&image).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("multiple of 32 for heatmap"), "{}", stderr(&o));
}

#[test]
fn a_train_that_fails_before_its_first_epoch_leaves_no_stub() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dataset(dir.path());
    let not_weights = dir.path().join("sd/README.md");
    let resnet_with = |out: &Path| {
        let mut c = corridor();
        c.arg("train").arg(&ds).arg("--out").arg(out);
        c.args(["--model", "resnet18", "--epochs", "1", "--input-size", "32", "--quiet", "--weights"]);
        c.arg(&not_weights).output().unwrap()
    };

    // Weights that are not a safetensors file: no folder left, the corrected command runs.
    let run = dir.path().join("r2");
    let o = resnet_with(&run);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a safetensors file") && stderr(&o).contains("was removed"), "{}", stderr(&o));
    assert!(!run.exists(), "the failed run left {}", run.display());
    assert_ok(&train(&ds, &run, &["--epochs", "1"]));

    // A folder that existed before stays, with what it held; only config.json goes.
    for (name, notes) in [("mine", true), ("empty", false)] {
        let out = dir.path().join(name);
        std::fs::create_dir_all(&out).unwrap();
        if notes {
            std::fs::write(out.join("notes.txt"), "my notes").unwrap();
        }
        assert_eq!(resnet_with(&out).status.code(), Some(1));
        assert!(out.is_dir() && !out.join("config.json").exists() && !out.join("checkpoint").exists());
        if notes {
            assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "my notes");
        }
        assert_ok(&train(&ds, &out, &["--epochs", "1"]));
    }

    // An --init run whose best.bpk is not a checkpoint.
    let corrupt = dir.path().join("corrupt");
    std::fs::create_dir_all(&corrupt).unwrap();
    std::fs::copy(run.join("config.json"), corrupt.join("config.json")).unwrap();
    std::fs::write(corrupt.join("best.bpk"), "garbage").unwrap();
    let out = dir.path().join("from_corrupt");
    let o = train(&ds, &out, &["--epochs", "1", "--init", corrupt.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!out.exists(), "{}", stderr(&o));

    // An image that does not decode, past --no-verify.
    let broken = dir.path().join("broken");
    std::fs::create_dir_all(broken.join("images")).unwrap();
    for e in std::fs::read_dir(&ds).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), broken.join(e.file_name())).unwrap();
        }
    }
    for e in std::fs::read_dir(ds.join("images")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), broken.join("images").join(e.file_name())).unwrap();
    }
    std::fs::write(broken.join("images/synth_000000__clean.png"), "not a png").unwrap();
    let out = dir.path().join("from_broken");
    let o = train(&broken, &out, &["--epochs", "1", "--no-verify"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("synth_000000__clean.png"), "{}", stderr(&o));
    assert!(!out.exists());

    // But a run with a finished epoch keeps everything when its resume fails the same way.
    let o = train(&broken, &run, &["--epochs", "2", "--no-verify", "--resume"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    for f in ["config.json", "best.bpk", "log.csv", "checkpoint/state.json"] {
        assert!(run.join(f).is_file(), "{f} is gone: {}", stderr(&o));
    }
    assert_ok(&train(&ds, &run, &["--epochs", "2", "--resume"]));
}

#[test]
fn resume_never_rewrites_a_run_to_fewer_epochs_than_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dataset(dir.path());
    let run = dir.path().join("r3");
    assert_ok(&train(&ds, &run, &["--epochs", "2"]));
    let config = std::fs::read(run.join("config.json")).unwrap();

    let o = train(&ds, &run, &["--epochs", "1", "--resume"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("already has 2 epochs; --epochs must be at least 2 to resume"), "{err}");
    assert_eq!(std::fs::read(run.join("config.json")).unwrap(), config, "config.json was rewritten");

    // As many epochs as it has: nothing to do, said so, no NaN, config.json untouched.
    let o = train(&ds, &run, &["--epochs", "2", "--resume"]);
    assert_ok(&o);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("already has its 2 epochs") && !out.contains("NaN"), "{out}");
    assert_eq!(std::fs::read(run.join("config.json")).unwrap(), config, "config.json was rewritten");
}

/// The run is `predict`'s and `eval`'s first argument, and the one a new user gets wrong. Each
/// usual mistake is named for what it is (exit 1, nothing written), where before an image said
/// "photo.jpg/config.json: Not a directory" and swapped `eval` arguments were named by the
/// dataset reader ("models/synth/metadata.csv: No such file").
#[test]
fn a_run_argument_that_is_no_run_folder_says_what_it_is() {
    let root = &common::checkout();
    let (src, model) = (root.join("sample_data"), root.join("models/synth"));
    let image = src.join("images/synth_000000.jpg");
    let dir = tempfile::tempdir().unwrap();
    let fake_dataset = dir.path().join("ds");
    std::fs::create_dir(&fake_dataset).unwrap();
    std::fs::write(fake_dataset.join("dataset.json"), "{}").unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "x").unwrap();
    let cases: [(&Path, &str); 6] = [
        (&image, "an image, not a run folder: the run comes first, then the images (`corridor predict models/synth "),
        (&src, "a source folder (images and annotations.jsonl), not a run folder"),
        (&fake_dataset, "a dataset (`corridor build`'s output), not a run folder"),
        (&empty, "no config.json in it: not a run folder"),
        (&text, "a file, not a run folder"),
        (&dir.path().join("nope"), "no such run folder"),
    ];
    for (run, want) in cases {
        // With images after it, and alone (the run forgotten: the image taken for it).
        for o in [
            corridor().arg("predict").arg(run).arg(&image).output().unwrap(),
            corridor().arg("predict").arg(run).output().unwrap(),
        ] {
            assert_eq!(o.status.code(), Some(1), "{}: {}", run.display(), stderr(&o));
            assert!(stderr(&o).contains(&format!("{}: {want}", run.display())), "{}", stderr(&o));
            assert!(o.stdout.is_empty());
        }
    }
    // A run with no image after it.
    let o = corridor().arg("predict").arg(&model).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no images given"), "{}", stderr(&o));
    // `eval DATASET RUN`, swapped: the run named, no report written.
    let out = dir.path().join("report");
    let o = corridor().arg("eval").arg(&src).arg(&model).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a run folder"), "{}", stderr(&o));
    assert!(!out.exists());
    // The bundled run itself passes.
    assert_ok(&corridor().arg("predict").arg(&model).arg(&image).output().unwrap());

    // And the dataset argument of `train`, `eval` and `check`: the source folder it was built
    // from (the usual slip), or the run, said as such; nothing written.
    let src_says = format!(
        "{}: a source folder (images and annotations.jsonl), not a dataset: `corridor build {} --out DATASET`",
        src.display(),
        src.display()
    );
    let run_says = format!("{}: a run folder (`corridor train`'s output), not a dataset", model.display());
    let new_run = dir.path().join("run");
    for (args, want) in [
        (vec!["train".as_ref(), src.as_os_str(), "--out".as_ref(), new_run.as_os_str()], &src_says),
        (vec!["train".as_ref(), model.as_os_str(), "--out".as_ref(), new_run.as_os_str()], &run_says),
        (vec!["eval".as_ref(), model.as_os_str(), src.as_os_str(), "--out".as_ref(), out.as_os_str()], &src_says),
        (vec!["check".as_ref(), src.as_os_str()], &src_says),
    ] {
        let o = corridor().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want.as_str()), "{args:?}: {}", stderr(&o));
    }
    assert!(!new_run.exists() && !out.exists());
}
