//! What a run folder holds after a refused, diverged or initialised run (issues 14 and 17).

mod common;

use burn::tensor::Device;
use corridor_trainer::model::ModelKind;
use corridor_trainer::training::initial_model;
use corridor_trainer::{Predictor, RunControl, TrainConfig, train};

fn small(epochs: usize) -> TrainConfig {
    TrainConfig {
        model: ModelKind::Small,
        epochs,
        batch: 8,
        lr: 0.01,
        input_size: 32,
        seed: 3,
        ..TrainConfig::default()
    }
}

fn quiet() -> RunControl {
    RunControl { progress: false, ..RunControl::default() }
}

/// A small dataset under `dir`/data (24 train, 8 val, seed 5) and its images, in metadata order.
fn dataset_and_images(dir: &std::path::Path) -> (std::path::PathBuf, Vec<image::RgbImage>) {
    let data = dir.join("data");
    common::make_dataset(&data, 24, 8, 5);
    let rows = corridor_schema::dataset::read_metadata(&data.join("metadata.csv")).unwrap();
    let imgs = rows.iter().map(|r| corridor_schema::image_io::load_rgb(&data.join(&r.file_name)).unwrap()).collect();
    (data, imgs)
}

#[test]
fn a_batch_larger_than_the_training_set_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 12, 4, 1);
    let run = dir.path().join("run");
    let err = train(&data, &run, &TrainConfig { batch: 16, ..small(1) }, &quiet()).unwrap_err().to_string();
    assert!(err.contains("--batch 16") && err.contains("12 train images"), "{err}");
    assert!(!run.exists(), "a refused run left {}", run.display());
    // The whole set as one batch is fine.
    train(&data, &run, &TrainConfig { batch: 12, ..small(1) }, &quiet()).unwrap();
}

#[test]
fn a_diverged_run_does_not_block_the_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 40, 8, 2);
    let run = dir.path().join("run");
    let err = train(&data, &run, &TrainConfig { lr: 1e15, ..small(2) }, &quiet()).unwrap_err().to_string();
    assert!(err.contains("training diverged at epoch 1") && err.contains("lower --lr"), "{err}");
    assert!(err.contains("held no finished epoch and was removed"), "{err}");
    assert!(!run.exists(), "the diverged run left {}", run.display());
    // The same command with a sane learning rate starts afresh in the same folder.
    let s = train(&data, &run, &small(1), &quiet()).unwrap();
    assert_eq!(s.epochs_total, 1);
}

#[test]
fn a_diverged_run_in_a_folder_the_user_made_keeps_the_folder_and_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 40, 8, 2);
    let run = dir.path().join("mine");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("notes.txt"), "my notes").unwrap();
    train(&data, &run, &TrainConfig { lr: 1e15, ..small(1) }, &quiet()).unwrap_err();
    assert_eq!(std::fs::read_to_string(run.join("notes.txt")).unwrap(), "my notes");
    assert!(!run.join("config.json").exists());
    train(&data, &run, &small(1), &quiet()).unwrap();
}

#[test]
fn init_starts_from_the_source_runs_weights() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 24, 8, 5);
    let source = dir.path().join("source");
    train(&data, &source, &small(2), &quiet()).unwrap();

    // At step 0 the new run's model predicts exactly what the source run predicts.
    let cfg = TrainConfig { init: Some(source.clone()), seed: 99, ..small(1) };
    let start = initial_model(&cfg, &Device::flex()).unwrap();
    let rows = corridor_schema::dataset::read_metadata(&data.join("metadata.csv")).unwrap();
    let imgs: Vec<_> =
        rows.iter().map(|r| corridor_schema::image_io::load_rgb(&data.join(&r.file_name)).unwrap()).collect();
    let ours = Predictor::from_model(&start, 32).predict(&imgs).unwrap();
    let theirs = Predictor::load(&source).unwrap().predict(&imgs).unwrap();
    assert_eq!(ours, theirs);
    // While a fresh model with that seed predicts something else.
    let fresh = initial_model(&TrainConfig { init: None, ..cfg.clone() }, &Device::flex()).unwrap();
    assert_ne!(Predictor::from_model(&fresh, 32).predict(&imgs).unwrap(), theirs);

    // A run with --init records where it started.
    let run = dir.path().join("tuned");
    train(&data, &run, &cfg, &quiet()).unwrap();
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(c["train"]["init"], source.display().to_string());
    assert_eq!(c["init_sha256"], corridor_schema::image_io::sha256_file(&source.join("best.bpk")).unwrap());

    // Another model kind or input size is refused, naming both.
    let err = train(&data, &dir.path().join("x"), &TrainConfig { input_size: 40, ..cfg.clone() }, &quiet())
        .unwrap_err()
        .to_string();
    assert!(err.contains("small at 32 px") && err.contains("small at 40 px"), "{err}");
    let err = train(&data, &dir.path().join("y"), &TrainConfig { init: Some(data.clone()), ..cfg }, &quiet())
        .unwrap_err()
        .to_string();
    // A dataset given as --init is named as what it is.
    assert!(err.contains("a dataset (`corridor build`'s output), not a run folder"), "{err}");
}

#[test]
fn the_heatmap_cnn_fine_tunes_at_another_input_size_from_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 24, 8, 5);
    let heatmap = |size| TrainConfig { model: ModelKind::Heatmap, input_size: size, ..small(1) };
    let source = dir.path().join("source");
    train(&data, &source, &heatmap(32), &quiet()).unwrap();

    // Initialised at 64 px from the 32 px run, the network holds the very weights it holds when
    // initialised at 32 px: both answer alike at 64 px, and unlike a fresh network.
    let rows = corridor_schema::dataset::read_metadata(&data.join("metadata.csv")).unwrap();
    let imgs: Vec<_> =
        rows.iter().map(|r| corridor_schema::image_io::load_rgb(&data.join(&r.file_name)).unwrap()).collect();
    let at = |size| {
        let cfg = TrainConfig { init: Some(source.clone()), seed: 99, ..heatmap(size) };
        Predictor::from_model(&initial_model(&cfg, &Device::flex()).unwrap(), 64).predict(&imgs).unwrap()
    };
    let (from_64, from_32) = (at(64), at(32));
    assert_eq!(from_64, from_32);
    let fresh = initial_model(&TrainConfig { seed: 99, ..heatmap(64) }, &Device::flex()).unwrap();
    assert_ne!(Predictor::from_model(&fresh, 64).predict(&imgs).unwrap(), from_64);

    // The run trains and records both sizes' provenance: its own size, the source's weights.
    let run = dir.path().join("tuned");
    train(&data, &run, &TrainConfig { init: Some(source.clone()), ..heatmap(64) }, &quiet()).unwrap();
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(c["train"]["input_size"], 64);
    assert_eq!(c["init_sha256"], corridor_schema::image_io::sha256_file(&source.join("best.bpk")).unwrap());
    assert_eq!(Predictor::load(&run).unwrap().input_sizes(), &[64]);
}

/// `--model heatmap-context --init HEATMAP_RUN`: the heatmap run's weights with the context
/// branch added silent, so the new run starts from exactly the heatmap run's answers; it trains,
/// is recorded as heatmap-context, and loads back as one. Other kinds cannot start it.
#[test]
fn a_heatmap_run_starts_a_heatmap_context_run() {
    let dir = tempfile::tempdir().unwrap();
    let (data, imgs) = dataset_and_images(dir.path());
    let source = dir.path().join("heat");
    train(&data, &source, &TrainConfig { model: ModelKind::Heatmap, ..small(1) }, &quiet()).unwrap();
    let ctx = TrainConfig { model: ModelKind::HeatmapContext, init: Some(source.clone()), ..small(1) };
    let start = initial_model(&ctx, &Device::flex()).unwrap();
    assert_eq!(start.kind(), ModelKind::HeatmapContext);
    let heat = Predictor::load(&source).unwrap().predict(&imgs).unwrap();
    assert_eq!(Predictor::from_model(&start, 32).predict(&imgs).unwrap(), heat);

    let run = dir.path().join("ctx");
    train(&data, &run, &ctx, &quiet()).unwrap();
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(c["train"]["model"], "heatmap-context");
    let tuned = Predictor::load(&run).unwrap().predict(&imgs).unwrap();
    assert_ne!(tuned, heat, "a trained epoch moves the answers");
    // A heatmap-context run starts another (its branch kept); a small run starts none.
    let again = initial_model(&TrainConfig { init: Some(run.clone()), ..ctx.clone() }, &Device::flex()).unwrap();
    assert_eq!(Predictor::from_model(&again, 32).predict(&imgs).unwrap(), tuned);
    let small_run = dir.path().join("small");
    train(&data, &small_run, &small(1), &quiet()).unwrap();
    let err = initial_model(&TrainConfig { init: Some(small_run), ..ctx }, &Device::flex()).unwrap_err().to_string();
    assert!(err.contains("small at 32 px") && err.contains("heatmap-context"), "{err}");
}

/// config.json's `predict_input_size` (models/synth answers at 160, 192, 224 and 256 px with weights
/// trained at 160): `Predictor::load` resizes to it, exactly as the same weights wrapped at that
/// size do, and a resume keeps it; a list of sizes answers the mean of those sizes' answers; a
/// model whose head reads a fixed grid is refused another size, naming
/// the file and the field, and so is `--input-size` (`at_input_sizes`).
#[test]
fn predict_input_size_is_what_a_loaded_run_answers_at() {
    let dir = tempfile::tempdir().unwrap();
    let (data, imgs) = dataset_and_images(dir.path());
    let heatmap = TrainConfig { model: ModelKind::Heatmap, ..small(1) };
    let run = dir.path().join("heat");
    train(&data, &run, &heatmap, &quiet()).unwrap();
    let set = |run: &std::path::Path, size: serde_json::Value| {
        let path = run.join("config.json");
        let mut c: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        c["predict_input_size"] = size;
        std::fs::write(&path, serde_json::to_vec_pretty(&c).unwrap()).unwrap();
    };
    let at_32 = Predictor::load(&run).unwrap().predict(&imgs).unwrap();
    let at_64 = Predictor::load(&run).unwrap().at_input_sizes(&[64]).unwrap().predict(&imgs).unwrap();
    assert_ne!(at_32, at_64, "another size is another answer");
    set(&run, 64.into());
    let loaded = Predictor::load(&run).unwrap();
    assert_eq!(loaded.input_sizes(), &[64]);
    assert_eq!(loaded.predict(&imgs).unwrap(), at_64);
    // --input-size 32 gives the training size's answer back.
    assert_eq!(loaded.at_input_sizes(&[32]).unwrap().predict(&imgs).unwrap(), at_32);
    // A resume to more epochs keeps the field.
    train(&data, &run, &TrainConfig { epochs: 2, ..heatmap.clone() }, &RunControl { resume: true, ..quiet() }).unwrap();
    assert_eq!(Predictor::load(&run).unwrap().input_sizes(), &[64]);
    let at_64 = Predictor::load(&run).unwrap().predict(&imgs).unwrap();
    let at_32 = Predictor::load(&run).unwrap().at_input_sizes(&[32]).unwrap().predict(&imgs).unwrap();
    // Two sizes: the mean of their answers, image by image, in the file and from --input-size;
    // a resume keeps the list.
    let mean: Vec<f64> = at_32.iter().zip(&at_64).map(|(a, b)| (a + b) / 2.0).collect();
    set(&run, serde_json::json!([32, 64]));
    let both = Predictor::load(&run).unwrap();
    assert_eq!(both.input_sizes(), &[32, 64]);
    assert_eq!(both.predict(&imgs).unwrap(), mean);
    let flag = Predictor::load(&run).unwrap().at_input_sizes(&[64, 32]).unwrap();
    let flagged = flag.predict(&imgs).unwrap();
    assert!(flagged.iter().zip(&mean).all(|(a, b)| (a - b).abs() < 1e-12), "{flagged:?} vs {mean:?}");
    train(&data, &run, &TrainConfig { epochs: 3, ..heatmap.clone() }, &RunControl { resume: true, ..quiet() }).unwrap();
    assert_eq!(Predictor::load(&run).unwrap().input_sizes(), &[32, 64]);
    // Not a multiple of 32 for the heatmap CNN, alone or in a list, or an empty list: refused on
    // reading, naming file and field.
    for bad in [serde_json::json!(48), serde_json::json!([32, 48]), serde_json::json!([])] {
        set(&run, bad.clone());
        let Err(err) = Predictor::load(&run).map(|_| ()) else { panic!("{bad} accepted") };
        let err = err.to_string();
        assert!(err.contains("config.json") && err.contains("predict_input_size"), "{bad}: {err}");
        assert!(bad == serde_json::json!([]) || err.contains("48"), "{bad}: {err}");
    }

    // The small CNN: only its own size.
    let small_run = dir.path().join("small");
    train(&data, &small_run, &small(1), &quiet()).unwrap();
    let Err(err) = Predictor::load(&small_run).unwrap().at_input_sizes(&[64]).map(|_| ()) else { panic!("accepted") };
    let err = err.to_string();
    assert!(err.contains("--input-size") && err.contains("training size 32"), "{err}");
    set(&small_run, 64.into());
    let Err(err) = Predictor::load(&small_run).map(|_| ()) else { panic!("accepted") };
    let err = err.to_string();
    assert!(err.contains("predict_input_size") && err.contains("training size 32"), "{err}");
}

/// config.json's `predict_clahe` (models/synth equalizes each photo's lightness; here on one
/// 32-px tile, the 32×32 images' whole frame): `Predictor::load` applies it before resizing — its answers are the same run's, without the field, on the
/// equalized images — a resume keeps it, and values it cannot use are refused naming the file
/// and the field.
#[test]
fn predict_clahe_equalizes_each_image_before_it_is_resized() {
    use corridor_trainer::contrast::Clahe;
    let dir = tempfile::tempdir().unwrap();
    let (data, imgs) = dataset_and_images(dir.path());
    let run = dir.path().join("run");
    let cfg = small(1);
    train(&data, &run, &cfg, &quiet()).unwrap();
    let set = |value: serde_json::Value| {
        let path = run.join("config.json");
        let mut c: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        c["predict_clahe"] = value;
        std::fs::write(&path, serde_json::to_vec_pretty(&c).unwrap()).unwrap();
    };
    let plain = Predictor::load(&run).unwrap();
    assert_eq!(plain.clahe, None, "absent = none");
    let c = Clahe { clip_limit: 3.0, tiles: 1 };
    let equalized: Vec<image::RgbImage> = imgs.iter().map(|i| c.apply(i)).collect();
    assert_ne!(equalized, imgs, "the test images must change");
    let expected = plain.predict(&equalized).unwrap();
    assert_ne!(expected, plain.predict(&imgs).unwrap());
    set(serde_json::json!({"clip_limit": 3.0, "tiles": 1}));
    let loaded = Predictor::load(&run).unwrap();
    assert_eq!(loaded.clahe, Some(c));
    assert_eq!(loaded.predict(&imgs).unwrap(), expected);
    train(&data, &run, &TrainConfig { epochs: 2, ..cfg }, &RunControl { resume: true, ..quiet() }).unwrap();
    assert_eq!(Predictor::load(&run).unwrap().clahe, Some(c), "a resume keeps it");
    for (bad, names) in [
        (serde_json::json!({"clip_limit": 0.5, "tiles": 8}), "clip_limit"),
        (serde_json::json!({"clip_limit": 2.0, "tiles": 0}), "tiles"),
        (serde_json::json!({"clip": 2.0, "tiles": 8}), "clip"),
    ] {
        set(bad.clone());
        let Err(err) = Predictor::load(&run).map(|_| ()) else { panic!("{bad} accepted") };
        let err = err.to_string();
        assert!(err.contains("config.json") && err.contains(names), "{bad}: {err}");
    }
}

/// `clahe` in the hyperparameters (`train --clahe`) trains on each image equalized before it is
/// resized, and the run answers on equalized images: the same seed on a copy of the dataset
/// whose images were equalized beforehand (and no `clahe`) gives the same weights byte for
/// byte, and that run's answers on the equalized images are the `clahe` run's on the originals.
#[test]
fn a_run_trained_with_clahe_learns_and_answers_on_equalized_images() {
    use corridor_trainer::contrast::Clahe;
    let dir = tempfile::tempdir().unwrap();
    let (data, imgs) = dataset_and_images(dir.path());
    let c = Clahe { clip_limit: 3.0, tiles: 1 };
    let pre = dir.path().join("pre");
    copy_dir(&data, &pre);
    let rows = corridor_schema::dataset::read_metadata(&data.join("metadata.csv")).unwrap();
    for (r, img) in rows.iter().zip(&imgs) {
        c.apply(img).save(pre.join(&r.file_name)).unwrap();
    }
    let (with, without) = (dir.path().join("with"), dir.path().join("without"));
    train(&data, &with, &TrainConfig { clahe: Some(c), ..small(1) }, &quiet()).unwrap();
    train(&pre, &without, &small(1), &quiet()).unwrap();
    let bytes = |run: &std::path::Path| std::fs::read(run.join("best.bpk")).unwrap();
    assert_eq!(bytes(&with), bytes(&without), "the same pixels, the same seed: the same weights");
    assert_ne!(bytes(&with), {
        let plain = dir.path().join("plain");
        train(&data, &plain, &small(1), &quiet()).unwrap();
        bytes(&plain)
    });
    let (a, b) = (Predictor::load(&with).unwrap(), Predictor::load(&without).unwrap());
    assert_eq!((a.clahe, b.clahe), (Some(c), None), "config.json's predict_clahe");
    let equalized: Vec<image::RgbImage> = imgs.iter().map(|i| c.apply(i)).collect();
    assert_eq!(a.predict(&imgs).unwrap(), b.predict(&equalized).unwrap());
    // Out of range: refused before anything is written.
    let bad = dir.path().join("bad");
    let err =
        train(&data, &bad, &TrainConfig { clahe: Some(Clahe { clip_limit: 0.5, tiles: 1 }), ..small(1) }, &quiet())
            .unwrap_err()
            .to_string();
    assert!(err.contains("--clahe") && err.contains("clip_limit"), "{err}");
    assert!(!bad.exists());
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}
