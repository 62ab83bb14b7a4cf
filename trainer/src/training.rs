//! The training loop (paper §IV): MSE on ω, SGD with momentum and weight decay, batches of 8,
//! 40 epochs by default; one checkpoint per epoch, `best` by validation loss, exact resume.
//!
//! RUN/ holds:
//! - `config.json` — every setting, the dataset's checksum and the tool version;
//! - `log.csv` — per epoch: train loss, val loss, val R², learning rate, img/s, seconds;
//! - `loss.png` — the loss curve, when the caller draws it (the [`EpochHook`]; corridor-eval
//!   draws it for `corridor train` and `pipeline`: this crate links no plotting library);
//! - `checkpoint/epoch-NNN.model.bpk` + `.optim.bpk` and `checkpoint/state.json` — the last
//!   finished epoch (written before `state.json` points at it, so a crash leaves the previous
//!   consistent checkpoint);
//! - `best.bpk` + `best.json` — the weights of the epoch with the lowest validation loss.

use crate::data::{Augment, Sample, epoch_order, load_split, make_batch};
use crate::error::TrainerError;
use crate::model::{ModelKind, Regressor};
use burn::module::Module;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{GradientsParams, ModuleOptimizer, SgdConfig};
use burn::store::ModuleRecord;
use burn::tensor::{Device, Tensor};
use corridor_schema::Split;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The version written into config.json.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Where the tensors live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DeviceChoice {
    /// burn's pure-Rust `flex` CPU backend (rayon threads).
    #[default]
    Cpu,
    /// CUDA GPU 0 (needs the `cuda` cargo feature).
    Cuda,
    /// Any GPU through wgpu (needs the `wgpu` cargo feature).
    Wgpu,
}

impl DeviceChoice {
    /// The burn device, or an error saying which cargo feature the build lacks.
    pub fn device(self) -> Result<Device, TrainerError> {
        match self {
            DeviceChoice::Cpu => Ok(Device::flex()),
            DeviceChoice::Cuda => {
                #[cfg(feature = "cuda")]
                {
                    Ok(Device::cuda(0))
                }
                #[cfg(not(feature = "cuda"))]
                Err(TrainerError::Device(
                    "this build has no CUDA support: rebuild with `cargo build --release --features cuda`".into(),
                ))
            }
            DeviceChoice::Wgpu => {
                #[cfg(feature = "wgpu")]
                {
                    Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice))
                }
                #[cfg(not(feature = "wgpu"))]
                Err(TrainerError::Device(
                    "this build has no wgpu support: rebuild with `cargo build --release --features wgpu`".into(),
                ))
            }
        }
    }
}

/// Every setting of a run. `Default` is the paper's configuration (§IV).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub model: ModelKind,
    pub epochs: usize,
    pub batch: usize,
    pub lr: f64,
    pub momentum: f64,
    /// Momentum dampening. PyTorch's SGD default (and the paper's) is 0; burn's is 0.1.
    pub dampening: f64,
    pub weight_decay: f64,
    /// Images are resized to `input_size × input_size`.
    pub input_size: u32,
    pub seed: u64,
    /// ImageNet-pretrained ResNet-18 in torchvision names (safetensors); `None` = from scratch.
    pub weights: Option<PathBuf>,
    /// Continue the run in `run_dir` from its last checkpoint.
    pub resume: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    pub device: DeviceChoice,
    pub augment: Augment,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            model: ModelKind::Resnet18,
            epochs: 40,
            batch: 8,
            lr: 0.005,
            momentum: 0.9,
            dampening: 0.0,
            weight_decay: 0.005,
            input_size: 224,
            seed: 0,
            weights: None,
            resume: false,
            progress: true,
            device: DeviceChoice::Cpu,
            augment: Augment::NONE,
        }
    }
}

impl TrainConfig {
    fn validate(&self) -> Result<(), TrainerError> {
        let bad = |m: String| Err(TrainerError::Config(m));
        if self.epochs == 0 {
            return bad("--epochs must be at least 1".into());
        }
        if self.batch == 0 {
            return bad("--batch must be at least 1".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("--lr must be a positive number, got {}", self.lr));
        }
        if !(0.0..1.0).contains(&self.momentum) {
            return bad(format!("--momentum must be in [0, 1), got {}", self.momentum));
        }
        if !(0.0..=1.0).contains(&self.dampening) {
            return bad(format!("dampening must be in [0, 1], got {}", self.dampening));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return bad(format!("--weight-decay must be ≥ 0, got {}", self.weight_decay));
        }
        let min = match self.model {
            ModelKind::Resnet18 => 32,
            ModelKind::Small => 8,
        };
        if self.input_size < min || self.input_size > 1024 {
            return bad(format!(
                "--input-size must be in {min}..=1024 for {}, got {}",
                self.model.as_str(),
                self.input_size
            ));
        }
        if self.weights.is_some() && self.model != ModelKind::Resnet18 {
            return bad("--weights loads ImageNet ResNet-18 weights: use it with --model resnet18".into());
        }
        if !(0.0..1.0).contains(&self.augment.jitter) {
            return bad(format!("--jitter must be in [0, 1), got {}", self.augment.jitter));
        }
        Ok(())
    }

    /// The settings a resumed run must share with the run it continues (all but epochs,
    /// resume, progress and device).
    fn identity(&self) -> TrainConfig {
        TrainConfig { epochs: 0, resume: false, progress: false, device: DeviceChoice::Cpu, ..self.clone() }
    }
}

/// `RUN/config.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunConfig {
    pub tool_version: String,
    pub burn_version: String,
    pub dataset: PathBuf,
    /// sha256 of the dataset's dataset.json (which itself holds the sha256 of every file).
    pub dataset_sha256: String,
    pub train_images: usize,
    pub val_images: usize,
    /// sha256 of the `--weights` file, when the run started from pretrained weights.
    pub weights_sha256: Option<String>,
    pub train: TrainConfig,
}

/// One row of `RUN/log.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub train_loss: f64,
    pub val_loss: f64,
    pub val_r2: f64,
    pub lr: f64,
    pub img_per_s: f64,
    pub seconds: f64,
}

/// `RUN/checkpoint/state.json`: the last finished epoch and what the log held then.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct State {
    epoch: usize,
    best_epoch: usize,
    best_val_loss: f64,
    best_val_r2: f64,
    log: Vec<EpochLog>,
}

/// What a finished `train` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainSummary {
    pub best_val_loss: f64,
    pub best_val_r2: f64,
    pub best_epoch: usize,
    /// Epochs run by this call (a resumed run counts only the new ones).
    pub epochs_run: usize,
    /// Epochs the run has finished in total.
    pub epochs_total: usize,
    pub seconds: f64,
    pub train_images: usize,
    pub val_images: usize,
    /// Training throughput of the last epoch (images per second).
    pub train_img_per_s: f64,
    pub pretrained: bool,
}

pub const CONFIG_FILE: &str = "config.json";
pub const BEST_FILE: &str = "best.bpk";
const CKPT_DIR: &str = "checkpoint";
const STATE_FILE: &str = "state.json";

fn model_ckpt(dir: &Path, epoch: usize) -> PathBuf {
    dir.join(CKPT_DIR).join(format!("epoch-{epoch:03}.model.bpk"))
}
fn optim_ckpt(dir: &Path, epoch: usize) -> PathBuf {
    dir.join(CKPT_DIR).join(format!("epoch-{epoch:03}.optim.bpk"))
}

/// The model's parameters as burnpack bytes (the format `Module::load_record` reads back).
pub(crate) fn model_bytes(model: &Regressor, path: &Path) -> Result<Vec<u8>, TrainerError> {
    let bytes = model.clone().into_record().into_bytes().map_err(|e| TrainerError::file(path, e.to_string()))?;
    Ok(bytes.to_vec())
}

/// Load burnpack weights saved by [`model_bytes`] into a freshly built model of the same kind.
pub(crate) fn load_model(path: &Path, kind: ModelKind, device: &Device) -> Result<Regressor, TrainerError> {
    let bytes = std::fs::read(path).map_err(|e| TrainerError::io(path, e))?;
    let record = ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
        .map_err(|e| TrainerError::file(path, format!("not a checkpoint of this tool: {e}")))?;
    Regressor::new(kind, 0, device)
        .try_load_record(record)
        .map_err(|e| TrainerError::file(path, format!("does not fit a {} model: {e}", kind.as_str())))
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), TrainerError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| TrainerError::file(path, e.to_string()))?;
    corridor_schema::io::write_atomic(path, format!("{text}\n").as_bytes())?;
    Ok(())
}

pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, TrainerError> {
    let bytes = std::fs::read(path).map_err(|e| TrainerError::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| TrainerError::file(path, format!("line {}: {e}", e.line())))
}

/// Predictions of `model` (in inference mode) over `samples`, in order.
pub(crate) fn predict_samples(
    model: &Regressor,
    samples: &[Sample],
    size: usize,
    batch: usize,
    device: &Device,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(samples.len());
    for chunk in samples.chunks(batch.max(1)) {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let b = make_batch(&refs, size, None, device);
        let y: Tensor<2> = model.forward(b.images);
        out.extend(crate::model::host(&y).into_iter().map(f64::from));
    }
    out
}

fn progress_bar(show: bool, len: u64, template: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb
}

/// Train a model on `dataset_dir`'s train split, validating on its val split, into `run_dir`.
/// Called after each epoch's checkpoint with the run folder and the log so far (e.g. to draw
/// `loss.png`); an error names what failed and stops the run.
pub type EpochHook<'a> = &'a dyn Fn(&Path, &[EpochLog]) -> Result<(), String>;

/// [`train_with`] without an epoch hook.
pub fn train(dataset_dir: &Path, run_dir: &Path, cfg: &TrainConfig) -> Result<TrainSummary, TrainerError> {
    train_with(dataset_dir, run_dir, cfg, &|_, _| Ok(()))
}

/// Train a run in `run_dir` on `dataset_dir` (or resume it), calling `on_epoch` after each epoch.
pub fn train_with(
    dataset_dir: &Path,
    run_dir: &Path,
    cfg: &TrainConfig,
    on_epoch: EpochHook<'_>,
) -> Result<TrainSummary, TrainerError> {
    let started = Instant::now();
    cfg.validate()?;
    let device = cfg.device.device()?;
    let train_device = device.clone().autodiff();

    // The dataset: metadata, checksum, decoded images.
    let metadata_path = dataset_dir.join("metadata.csv");
    let manifest_path = dataset_dir.join("dataset.json");
    let rows = corridor_schema::dataset::read_metadata(&metadata_path)?;
    let dataset_sha256 = corridor_schema::image_io::sha256_file(&manifest_path)?;
    let n_train = rows.iter().filter(|r| r.split == Split::Train).count();
    let n_val = rows.iter().filter(|r| r.split == Split::Val).count();
    if n_train == 0 || n_val == 0 {
        return Err(TrainerError::file(
            &metadata_path,
            format!("needs train and val rows, has {n_train} train and {n_val} val"),
        ));
    }

    let config_path = run_dir.join(CONFIG_FILE);
    let state_path = run_dir.join(CKPT_DIR).join(STATE_FILE);
    let run_config = RunConfig {
        tool_version: TOOL_VERSION.into(),
        burn_version: "0.22.1".into(),
        dataset: dataset_dir.to_path_buf(),
        dataset_sha256: dataset_sha256.clone(),
        train_images: n_train,
        val_images: n_val,
        weights_sha256: match &cfg.weights {
            Some(w) if w.is_file() => Some(corridor_schema::image_io::sha256_file(w)?),
            Some(w) => return Err(TrainerError::file(w, "no such weights file")),
            None => None,
        },
        train: cfg.clone(),
    };

    // A fresh run never overwrites a run; a resumed one must continue the same settings.
    let resumed: Option<State> = if cfg.resume {
        let old: RunConfig = read_json(&config_path)?;
        if old.dataset_sha256 != dataset_sha256 {
            return Err(TrainerError::file(
                &config_path,
                format!(
                    "was trained on a dataset with sha256 {} but {} has {dataset_sha256}",
                    old.dataset_sha256,
                    manifest_path.display()
                ),
            ));
        }
        if old.train.identity() != cfg.identity() {
            return Err(TrainerError::file(
                &config_path,
                format!(
                    "--resume needs the same settings (only --epochs may change): the run has {} and this call {}",
                    serde_json::to_string(&old.train.identity()).unwrap_or_default(),
                    serde_json::to_string(&cfg.identity()).unwrap_or_default()
                ),
            ));
        }
        if state_path.exists() { Some(read_json(&state_path)?) } else { None }
    } else {
        if config_path.exists() {
            return Err(TrainerError::file(
                &config_path,
                "already holds a run: pass --resume to continue it, or choose another --out",
            ));
        }
        None
    };
    std::fs::create_dir_all(run_dir.join(CKPT_DIR)).map_err(|e| TrainerError::io(run_dir.join(CKPT_DIR), e))?;
    write_json(&config_path, &run_config)?;

    let size = cfg.input_size as usize;
    let loading = progress_bar(cfg.progress, (n_train + n_val) as u64, "decoding {pos}/{len} images [{bar:30}] {eta}");
    let train_set = load_split(dataset_dir, &rows, Split::Train, cfg.input_size, &loading)?;
    let val_set = load_split(dataset_dir, &rows, Split::Val, cfg.input_size, &loading)?;
    loading.finish_and_clear();

    // Model and optimizer: fresh, pretrained, or from the last checkpoint.
    let sgd = SgdConfig::new()
        .with_momentum(Some(MomentumConfig { momentum: cfg.momentum, dampening: cfg.dampening, nesterov: false }))
        .with_weight_decay((cfg.weight_decay > 0.0).then_some(WeightDecayConfig { penalty: cfg.weight_decay as f32 }));
    let mut optim: ModuleOptimizer = sgd.init();
    let (mut model, mut state) = match resumed {
        Some(state) => {
            let model = load_model(&model_ckpt(run_dir, state.epoch), cfg.model, &train_device)?;
            let optim_path = optim_ckpt(run_dir, state.epoch);
            optim = optim.load(&optim_path).map_err(|e| TrainerError::file(&optim_path, e.to_string()))?;
            (model, state)
        }
        None => {
            let mut model = Regressor::new(cfg.model, cfg.seed, &train_device);
            if let (Some(path), Regressor::Resnet18(net)) = (&cfg.weights, &mut model) {
                crate::weights::load_torchvision_resnet18(net, path, &train_device)?;
            }
            let state =
                State { epoch: 0, best_epoch: 0, best_val_loss: f64::INFINITY, best_val_r2: f64::NAN, log: Vec::new() };
            (model, state)
        }
    };

    let steps_per_epoch = n_train.div_ceil(cfg.batch);
    let first_epoch = state.epoch + 1;
    let remaining = cfg.epochs.saturating_sub(state.epoch);
    let bar = progress_bar(
        cfg.progress,
        (remaining * steps_per_epoch) as u64,
        "{msg} [{bar:30}] {pos}/{len} steps, {elapsed_precise} elapsed, ETA {eta_precise}",
    );
    let mut last_img_per_s = f64::NAN;
    for epoch in first_epoch..=cfg.epochs {
        let t0 = Instant::now();
        let order = epoch_order(n_train, cfg.seed, epoch);
        let mut loss_sum = 0.0f64;
        for (step, idx) in order.chunks(cfg.batch).enumerate() {
            let items: Vec<&Sample> = idx.iter().map(|&i| &train_set[i]).collect();
            let batch = make_batch(&items, size, Some((&cfg.augment, cfg.seed, epoch, idx)), &train_device);
            let pred = model.forward(batch.images);
            let loss = (pred - batch.targets).powi_scalar(2).mean();
            let loss_value = f64::from(loss.clone().into_scalar::<f32>());
            if !loss_value.is_finite() {
                return Err(TrainerError::Config(format!(
                    "training diverged at epoch {epoch}, step {} (loss {loss_value}): lower --lr",
                    step + 1
                )));
            }
            loss_sum += loss_value * idx.len() as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(cfg.lr, model, grads);
            bar.set_message(format!("epoch {epoch}/{} loss {loss_value:.4}", cfg.epochs));
            bar.inc(1);
        }
        let train_seconds = t0.elapsed().as_secs_f64();
        let train_loss = loss_sum / n_train as f64;

        let eval = model.valid();
        // On the CPU, validate through the inference engine (BN folded, NHWC) — the same
        // numbers `predict` will give, at inference speed; elsewhere through burn.
        let pred = if cfg.device == DeviceChoice::Cpu {
            let p = crate::infer::Predictor::from_model(&eval, cfg.input_size);
            let refs: Vec<&[u8]> = val_set.iter().map(|s| s.pixels.as_slice()).collect();
            p.predict_resized(&refs)
        } else {
            predict_samples(&eval, &val_set, size, cfg.batch.max(8), &device)
        };
        let truth: Vec<f64> = val_set.iter().map(|s| f64::from(s.omega)).collect();
        let val_loss = pred.iter().zip(&truth).map(|(p, t)| (p - t).powi(2)).sum::<f64>() / truth.len() as f64;
        // corridor-core's R² (sklearn's definition); NaN in the log when undefined (constant truth).
        let val_r2 = corridor_core::metrics::r2_score(&truth, &pred).unwrap_or(f64::NAN);
        last_img_per_s = n_train as f64 / train_seconds;
        state.log.push(EpochLog {
            epoch,
            train_loss,
            val_loss,
            val_r2,
            lr: cfg.lr,
            img_per_s: last_img_per_s,
            seconds: t0.elapsed().as_secs_f64(),
        });

        // Checkpoint: the new epoch's files first, then the state that points at them.
        let mpath = model_ckpt(run_dir, epoch);
        corridor_schema::io::write_atomic(&mpath, &model_bytes(&model, &mpath)?)?;
        let opath = optim_ckpt(run_dir, epoch);
        let obytes = optim.into_bytes().map_err(|e| TrainerError::file(&opath, e.to_string()))?;
        corridor_schema::io::write_atomic(&opath, &obytes)?;
        if val_loss < state.best_val_loss || state.best_epoch == 0 {
            state.best_val_loss = val_loss;
            state.best_val_r2 = val_r2;
            state.best_epoch = epoch;
            let bpath = run_dir.join(BEST_FILE);
            corridor_schema::io::write_atomic(&bpath, &model_bytes(&model, &bpath)?)?;
            write_json(
                &run_dir.join("best.json"),
                &serde_json::json!({"epoch": epoch, "val_loss": val_loss, "val_r2": val_r2}),
            )?;
        }
        let previous = state.epoch;
        state.epoch = epoch;
        write_json(&state_path, &state)?;
        if previous > 0 {
            let _ = std::fs::remove_file(model_ckpt(run_dir, previous));
            let _ = std::fs::remove_file(optim_ckpt(run_dir, previous));
        }
        corridor_schema::io::write_csv_atomic(&run_dir.join("log.csv"), &state.log)?;
        on_epoch(run_dir, &state.log).map_err(|m| TrainerError::file(run_dir, m))?;
        bar.println(format!(
            "epoch {epoch:>3}: train loss {train_loss:.5}  val loss {val_loss:.5}  val R² {val_r2:.4}  {last_img_per_s:.1} img/s"
        ));
    }
    bar.finish_and_clear();
    if state.best_epoch == 0 {
        return Err(TrainerError::file(
            &state_path,
            format!("no epoch finished (the run already has {} epochs)", state.epoch),
        ));
    }
    Ok(TrainSummary {
        best_val_loss: state.best_val_loss,
        best_val_r2: state.best_val_r2,
        best_epoch: state.best_epoch,
        epochs_run: remaining,
        epochs_total: state.epoch,
        seconds: started.elapsed().as_secs_f64(),
        train_images: n_train,
        val_images: n_val,
        train_img_per_s: last_img_per_s,
        pretrained: cfg.weights.is_some(),
    })
}

/// The weights of the last finished epoch of a run (tests compare runs with it).
pub fn last_checkpoint(run_dir: &Path) -> Result<PathBuf, TrainerError> {
    let state: State = read_json(&run_dir.join(CKPT_DIR).join(STATE_FILE))?;
    Ok(model_ckpt(run_dir, state.epoch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = TrainConfig::default();
        assert_eq!((c.model, c.epochs, c.batch, c.input_size), (ModelKind::Resnet18, 40, 8, 224));
        assert_eq!((c.lr, c.momentum, c.dampening, c.weight_decay), (0.005, 0.9, 0.0, 0.005));
        assert!(c.weights.is_none() && !c.resume && c.augment.is_none());
    }

    #[test]
    fn bad_settings_are_named() {
        let c = TrainConfig { batch: 0, ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--batch"));
        let c =
            TrainConfig { model: ModelKind::Small, weights: Some("w.safetensors".into()), ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--model resnet18"));
    }
}
