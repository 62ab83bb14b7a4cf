//! End-to-end behaviour of the trainer on a tiny synthetic dataset.

mod common;

use burn::tensor::Device;
use corridor_trainer::model::{ModelKind, Regressor};
use corridor_trainer::{Predictor, RunControl, TrainConfig, train};

fn small_cfg(epochs: usize) -> TrainConfig {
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

/// No progress bar; a fresh run.
fn quiet() -> RunControl {
    RunControl { progress: false, ..RunControl::default() }
}

/// Continue the run.
fn resume() -> RunControl {
    RunControl { resume: true, ..quiet() }
}

#[test]
fn small_cnn_learns_the_column_position() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 96, 24, 1);
    let run = dir.path().join("run");
    let s = train(&data, &run, &small_cfg(8), &quiet()).unwrap();
    eprintln!("small CNN, 8 epochs: best val R² {:.4}, val MSE {:.5}", s.best_val_r2, s.best_val_loss);
    assert!(s.best_val_r2 > 0.5, "val R² {} (loss {})", s.best_val_r2, s.best_val_loss);
    assert_eq!((s.epochs_run, s.train_images, s.val_images), (8, 96, 24));

    // The files of the run.
    let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
    assert!(log.starts_with("epoch,train_loss,val_loss,val_r2,lr,img_per_s,seconds\n"), "{log}");
    assert_eq!(log.lines().count(), 9);
    let cfg: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    let sha = corridor_schema::image_io::sha256_file(&data.join("dataset.json")).unwrap();
    assert_eq!(cfg["dataset_sha256"], sha);
    assert_eq!(cfg["train"]["lr"], 0.01);
    assert_eq!(cfg["train"]["model"], "small");
    assert_eq!(cfg["tool_version"], env!("CARGO_PKG_VERSION"));

    // The inference API (BN folded) reproduces the validation R² the loop measured.
    let p = Predictor::load(&run).unwrap();
    let rows = corridor_schema::dataset::read_metadata(&data.join("metadata.csv")).unwrap();
    let val: Vec<_> = rows.iter().filter(|r| r.split == corridor_schema::Split::Val).collect();
    let imgs: Vec<_> =
        val.iter().map(|r| corridor_schema::image_io::load_rgb(&data.join(&r.file_name)).unwrap()).collect();
    let pred = p.predict(&imgs).unwrap();
    let truth: Vec<f64> = val.iter().map(|r| r.omega.unwrap()).collect();
    let r2 = corridor_core::metrics::r2_score(&truth, &pred).unwrap();
    assert!((r2 - s.best_val_r2).abs() < 1e-3, "predictor R² {r2} vs loop {}", s.best_val_r2);
    // Any batch length gives the same answers.
    let one = p.predict(&imgs[..1]).unwrap();
    assert!((one[0] - pred[0]).abs() < 1e-5);
    assert!(p.predict(&[]).unwrap().is_empty());

    // A second run into the same folder is refused instead of overwriting it.
    let err = train(&data, &run, &small_cfg(8), &quiet()).unwrap_err().to_string();
    assert!(err.contains("config.json: already holds a run"), "{err}");
}

/// Every tensor of a small-CNN checkpoint, in a fixed order.
fn weights_of(path: &std::path::Path) -> Vec<Vec<f32>> {
    let bytes = std::fs::read(path).unwrap();
    let record = burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes)).unwrap();
    use burn::module::Module;
    let m = Regressor::new(ModelKind::Small, 0, &Device::flex()).load_record(record);
    let Regressor::Small(m) = m else { panic!("not small") };
    let v = |t: burn::tensor::Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap();
    let v4 = |t: burn::tensor::Tensor<4>| t.into_data().try_to_vec::<f32>().unwrap();
    let mut out = Vec::new();
    for s in &m.stages {
        out.push(v4(s.conv.weight.val()));
        out.push(v(s.bn.gamma.val()));
        out.push(v(s.bn.beta.val()));
        out.push(v(s.bn.running_mean.value()));
        out.push(v(s.bn.running_var.value()));
    }
    out.push(m.fc.weight.val().into_data().try_to_vec::<f32>().unwrap());
    out.push(v(m.fc.bias.as_ref().unwrap().val()));
    out
}

#[test]
fn resume_after_an_epoch_gives_the_same_weights_as_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 40, 8, 2);
    let cfg = TrainConfig {
        augment: corridor_trainer::Augment { hflip: true, jitter: 0.2, ..corridor_trainer::Augment::NONE },
        lr: 0.003,
        ..small_cfg(3)
    };

    let whole = dir.path().join("whole");
    train(&data, &whole, &cfg, &quiet()).unwrap();

    let parts = dir.path().join("parts");
    train(&data, &parts, &TrainConfig { epochs: 1, ..cfg.clone() }, &quiet()).unwrap();
    let after_one = weights_of(&corridor_trainer::training::last_checkpoint(&parts).unwrap());
    let s = train(&data, &parts, &cfg, &resume()).unwrap();
    assert_eq!((s.epochs_run, s.epochs_total), (2, 3));

    let a = weights_of(&corridor_trainer::training::last_checkpoint(&whole).unwrap());
    let b = weights_of(&corridor_trainer::training::last_checkpoint(&parts).unwrap());
    assert_eq!(a, b, "resumed weights differ from the uninterrupted run");
    assert_ne!(a, after_one, "epochs 2–3 changed nothing");
    let log_a = std::fs::read_to_string(whole.join("log.csv")).unwrap();
    let log_b = std::fs::read_to_string(parts.join("log.csv")).unwrap();
    // The logs agree too (to the last digits serde_json's float parsing keeps on resume).
    let losses = |s: &str| -> Vec<Vec<f64>> {
        s.lines().skip(1).map(|l| l.split(',').take(4).map(|v| v.parse().unwrap()).collect()).collect()
    };
    let (la, lb) = (losses(&log_a), losses(&log_b));
    assert_eq!(la.len(), 3);
    for (x, y) in la.iter().flatten().zip(lb.iter().flatten()) {
        assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{la:?} vs {lb:?}");
    }
    // Same seed, fresh folder ⇒ same weights; resuming with other settings is refused.
    let again = dir.path().join("again");
    train(&data, &again, &cfg, &quiet()).unwrap();
    assert_eq!(a, weights_of(&corridor_trainer::training::last_checkpoint(&again).unwrap()));
    let err = train(&data, &parts, &TrainConfig { lr: 0.02, ..cfg }, &resume()).unwrap_err().to_string();
    assert!(err.contains("--resume needs the same settings"), "{err}");
    assert!(err.contains("--lr differs: the run has 0.003, this call asks 0.02"), "{err}");
}

#[test]
fn bad_dataset_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 8, 2, 4);
    std::fs::write(data.join("images/img_003.png"), b"not a png").unwrap();
    let err = train(&data, &dir.path().join("run"), &small_cfg(1), &quiet()).unwrap_err().to_string();
    assert!(err.contains("img_003.png"), "{err}");
    let err =
        train(&dir.path().join("nowhere"), &dir.path().join("run2"), &small_cfg(1), &quiet()).unwrap_err().to_string();
    assert!(err.contains("metadata.csv"), "{err}");
}

#[test]
fn same_seed_gives_the_same_weights_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::make_dataset(&data, 24, 8, 6);
    let cfg = TrainConfig {
        augment: corridor_trainer::Augment { hflip: true, jitter: 0.1, ..corridor_trainer::Augment::NONE },
        lr: 0.003,
        ..small_cfg(2)
    };
    let mut weights = Vec::new();
    for threads in [1, 2, 3] {
        let run = dir.path().join(format!("t{threads}"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| train(&data, &run, &cfg, &quiet())).unwrap();
        weights.push(weights_of(&corridor_trainer::training::last_checkpoint(&run).unwrap()));
    }
    assert_eq!(weights[0], weights[1], "1 vs 2 threads");
    assert_eq!(weights[0], weights[2], "1 vs 3 threads");
    // And the files, byte for byte: best.bpk and the last checkpoint's model and optimizer
    // state (burn's random parameter ids once made them differ; across processes, see
    // tests/cli_train.rs).
    let files = |threads: usize| {
        let run = dir.path().join(format!("t{threads}"));
        let mut names: Vec<_> = std::fs::read_dir(run.join("checkpoint"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "bpk"))
            .collect();
        names.push(run.join("best.bpk"));
        names.sort();
        names.iter().map(|p| (p.file_name().unwrap().to_owned(), std::fs::read(p).unwrap())).collect::<Vec<_>>()
    };
    let one = files(1);
    assert_eq!(one.len(), 3, "best.bpk + one checkpoint's model and optimizer files");
    for threads in [2, 3] {
        for ((name, a), (_, b)) in one.iter().zip(files(threads)) {
            assert!(*a == b, "{name:?} differs between 1 and {threads} threads");
        }
    }
}
