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
    /// The `flex` CPU backend with its 2-D convolutions on oneDNN, PyTorch's CPU kernels
    /// (issue 18: about 1.4× the default's training speed). Needs `libdnnl.so.2` at run time
    /// (`apt install libdnnl2`); deterministic for a given thread count, not across thread
    /// counts (onednn/src/lib.rs says why), so not the default.
    Onednn,
}

impl DeviceChoice {
    /// The burn device, or an error saying which cargo feature the build lacks.
    pub fn device(self) -> Result<Device, TrainerError> {
        match self {
            DeviceChoice::Cpu => {
                // A process may train on oneDNN and then on the default path (tests do).
                corridor_onednn::disable();
                Ok(Device::flex())
            }
            DeviceChoice::Onednn => {
                corridor_onednn::enable().map_err(|e| TrainerError::Device(e.to_string()))?;
                Ok(Device::flex())
            }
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

/// The hyperparameters of a run: everything that decides the weights it ends with, and nothing
/// about how one call runs (that is [`RunControl`]). burn-examples style: one serialisable
/// config with the paper's values as defaults (§IV), saved as config.json's `train`. A resumed
/// run must match its run in every field but `epochs`. Missing fields read as their default,
/// so a config.json written before a field existed still loads (as a run without it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
    /// Start from the best weights of another run (`--init RUN`): same model, and same input
    /// size unless the model is the (fully convolutional) heatmap CNN.
    pub init: Option<PathBuf>,
    pub augment: Augment,
    /// CLAHE of every image's lightness before it is resized, in training and (as config.json's
    /// `predict_clahe`) in `predict`, `eval` and `drive` (`--clahe`): the network learns on what
    /// it will be shown. Images whose tiles would be under [`crate::contrast::MIN_TILE_PX`] are
    /// left as they are (`train` says how many).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clahe: Option<crate::contrast::Clahe>,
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
            init: None,
            augment: Augment::NONE,
            clahe: None,
        }
    }
}

impl burn::config::Config for TrainConfig {}

/// How one call runs, not what it learns: may differ between a run and its resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunControl {
    /// Continue the run in `run_dir` from its last checkpoint.
    pub resume: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    pub device: DeviceChoice,
}

impl Default for RunControl {
    fn default() -> Self {
        RunControl { resume: false, progress: true, device: DeviceChoice::Cpu }
    }
}

/// Hyperparameters a resume may change: more epochs continue the same run.
const MAY_CHANGE_ON_RESUME: &[&str] = &["epochs"];
/// Fields of [`TrainConfig`] that have no flag of their own on `corridor train`.
const NO_FLAG: &[&str] = &["dampening"];

impl TrainConfig {
    /// Every hyperparameter in its range (what `train` checks before it writes anything; `cv`
    /// checks it before its build).
    pub fn validate(&self) -> Result<(), TrainerError> {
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
        if let Err(m) = input_size_fits(self.model, self.input_size) {
            return bad(format!("--input-size {m}"));
        }
        if self.weights.is_some() && self.model != ModelKind::Resnet18 {
            return bad("--weights loads ImageNet ResNet-18 weights: use it with --model resnet18".into());
        }
        if self.weights.is_some() && self.init.is_some() {
            return bad("--weights and --init both choose the starting weights: pass one".into());
        }
        if let Some(c) = &self.clahe {
            c.check().map_err(|m| TrainerError::Config(format!("--clahe: {m}")))?;
        }
        self.augment.validate().map_err(TrainerError::Config)
    }

    /// The batch must fit the training set: a larger one would silently train on fewer images
    /// per step than asked (every step the whole set).
    fn check_fits(&self, n_train: usize, metadata: &Path) -> Result<(), TrainerError> {
        if self.batch > n_train {
            return Err(TrainerError::Config(format!(
                "--batch {} is larger than the training set ({n_train} train images in {}): use --batch {n_train} or less",
                self.batch,
                metadata.display()
            )));
        }
        Ok(())
    }

    /// The first hyperparameter in which `asked` differs from `run` (the config of the run being
    /// resumed), as "--lr differs: the run has 0.01, this call asks 0.02"; `None` when they
    /// agree on all but [`MAY_CHANGE_ON_RESUME`]. Compared field by field on the JSON both
    /// serialise to — the form config.json keeps — so a field added later is compared too.
    pub fn first_difference(run: &TrainConfig, asked: &TrainConfig) -> Option<String> {
        // Through text both ways, so a float read back from config.json compares equal to the
        // same float in memory.
        let as_json = |c: &TrainConfig| -> serde_json::Value {
            serde_json::to_string(c).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default()
        };
        let (a, b) = (leaves(&as_json(run)), leaves(&as_json(asked)));
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        let null = serde_json::Value::Null;
        for key in keys {
            let field = key.rsplit('.').next().unwrap_or(key);
            if MAY_CHANGE_ON_RESUME.contains(&field) {
                continue;
            }
            let (x, y) = (a.get(key).unwrap_or(&null), b.get(key).unwrap_or(&null));
            if x != y {
                let name =
                    if NO_FLAG.contains(&field) { field.to_string() } else { format!("--{}", field.replace('_', "-")) };
                return Some(format!("{name} differs: the run has {}, this call asks {}", show(x), show(y)));
            }
        }
        None
    }
}

/// Whether `model` can run on `size`×`size` images: `Err("must be …, got N")` when not. One
/// rule for the `--input-size` of a new run and the `input_size` of a run's config.json read
/// back (predict, eval, drive, `--init`, `--resume`), so a hand-edited or damaged config.json
/// is refused with the range `train` would have told, not a panic or a 30 GB allocation later.
fn input_size_fits(model: ModelKind, size: u32) -> Result<(), String> {
    let min = match model {
        ModelKind::Resnet18 => 32,
        ModelKind::Small => 8,
        // Five stride-2 stages: 32 px leaves one pixel for the head.
        ModelKind::Medium => 32,
        // The heatmap's grid is S/8 and stage 5 is S/32: a multiple of 32.
        ModelKind::Heatmap | ModelKind::HeatmapContext => 32,
    };
    if size < min || size > 1024 {
        return Err(format!("must be in {min}..=1024 for {}, got {size}", model.as_str()));
    }
    if model.is_heatmap() && !size.is_multiple_of(32) {
        return Err(format!(
            "must be a multiple of 32 for {} (its stages 3–5 are S/8, S/16, S/32), got {size}",
            model.as_str()
        ));
    }
    Ok(())
}

/// The leaves of a JSON object by dotted path (`augment.hflip`), in key order; `clahe` is one
/// leaf (one flag, `--clahe`, sets all of it).
fn leaves(v: &serde_json::Value) -> std::collections::BTreeMap<String, serde_json::Value> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut std::collections::BTreeMap<String, serde_json::Value>) {
        match v {
            serde_json::Value::Object(m) if prefix != "clahe" => {
                for (k, v) in m {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.clone());
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk("", v, &mut out);
    out
}

/// A JSON value as a user typed it: strings without quotes, null as "none".
fn show(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "none".into(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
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
    /// sha256 of the `--init` run's best.bpk, when the run started from another run.
    #[serde(default)]
    pub init_sha256: Option<String>,
    /// The size `predict`, `eval` and `drive` resize images to, where it is not the training
    /// `input_size` (the heatmap CNN only: its weights are size-free, see [`init_source`]), or
    /// a list of sizes whose answers they average. Absent = the training size. models/synth
    /// sets [160, 192, 224, 256] for its 160-px weights: on 1,840 held-out 640×480 renders R²
    /// 0.823 → 0.847 at 192 alone (v7), 0.856 → 0.866 averaged over 160–224 (v8), and v10 drove
    /// 247 of 280 runs at 160–256 against 240 at 160–224 (its README).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predict_input_size: Option<PredictSizes>,
    /// CLAHE of each image's lightness before `predict`, `eval` and `drive` resize it
    /// ([`crate::contrast`]); absent = none. The network never saw it in training: it is a
    /// measured choice for a run's answers on photographs of any exposure (models/synth sets
    /// clip 2, 8 × 8 tiles: its README).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predict_clahe: Option<crate::contrast::Clahe>,
    pub train: RunSettings,
}

impl RunConfig {
    /// A run's config.json, refused (naming the file) when its model cannot run at its
    /// `input_size` by the rule `train` applies to `--input-size`: every reader of a run
    /// folder goes through here.
    pub fn read(path: &Path) -> Result<RunConfig, TrainerError> {
        let cfg: RunConfig = read_json(path)?;
        let hyper = &cfg.train.hyper;
        input_size_fits(hyper.model, hyper.input_size)
            .map_err(|m| TrainerError::file(path, format!("input_size {m}")))?;
        if let Some(sizes) = &cfg.predict_input_size {
            predict_sizes_fit(hyper.model, hyper.input_size, sizes.sizes())
                .map_err(|m| TrainerError::file(path, format!("predict_input_size {m}")))?;
        }
        if let Some(c) = &cfg.predict_clahe {
            c.check().map_err(|m| TrainerError::file(path, format!("predict_clahe: {m}")))?;
        }
        Ok(cfg)
    }
}

/// config.json's `predict_input_size`: one size (`192`), or several whose answers are averaged
/// (`[160, 192, 224]`: a scale ensemble of the size-free heatmap CNN, at the cost of one
/// forward pass per size).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PredictSizes {
    One(u32),
    Many(Vec<u32>),
}

impl PredictSizes {
    pub fn sizes(&self) -> &[u32] {
        match self {
            PredictSizes::One(s) => std::slice::from_ref(s),
            PredictSizes::Many(v) => v,
        }
    }
}

/// Whether a run of `model` trained at `trained` px can answer at `size` px: any size the model
/// runs at for the size-free heatmap CNN, only its own size for the others (their pooled heads
/// read a fixed grid of cells, [`init_source`]).
pub(crate) fn predict_size_fits(model: ModelKind, trained: u32, size: u32) -> Result<(), String> {
    if size != trained && !model.is_heatmap() {
        return Err(format!(
            "must be the training size {trained} for {} (only the heatmap CNN answers at other sizes), got {size}",
            model.as_str()
        ));
    }
    input_size_fits(model, size)
}

/// [`predict_size_fits`] for each of one or more sizes (config.json's `predict_input_size` and
/// `predict --input-size` alike).
pub(crate) fn predict_sizes_fit(model: ModelKind, trained: u32, sizes: &[u32]) -> Result<(), String> {
    if sizes.is_empty() {
        return Err("must list one size or more, got []".into());
    }
    sizes.iter().try_for_each(|&size| predict_size_fits(model, trained, size))
}

/// config.json's `train`: the hyperparameters and, beside them in the same object, the run
/// control of the call that last wrote it (the layout config.json had before the two were
/// split, so older readers find every key where it was).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSettings {
    #[serde(flatten)]
    pub hyper: TrainConfig,
    #[serde(flatten)]
    pub control: RunControl,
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
const BEST_JSON: &str = "best.json";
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

/// The same burnpack with its tensors in name order. burn's optimizer writes its per-parameter
/// states in the order of a hash map seeded at random, so two identical runs wrote optimizer
/// checkpoints that differed (in order, and so in padding and length); the reader finds tensors
/// by name, so the order is free.
fn in_name_order(bytes: burn::tensor::Bytes) -> Result<burn::tensor::Bytes, burn::store::burn_pack::Error> {
    use burn::store::burn_pack::{Reader, Writer};
    let reader = Reader::from_bytes(bytes)?;
    let (scalars, metadata) = (reader.scalars().clone(), reader.metadata().clone());
    let mut tensors = reader.into_tensors()?;
    tensors.sort_by(|a, b| a.name.cmp(&b.name));
    let mut writer = Writer::new(tensors);
    for (key, value) in &scalars {
        writer = writer.with_scalar(key, *value);
    }
    for (key, value) in &metadata {
        writer = writer.with_metadata(key, value);
    }
    writer.into_bytes()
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

/// Called after each epoch's checkpoint with the run folder and the log so far (e.g. to draw
/// `loss.png`); an error names what failed and stops the run.
pub type EpochHook<'a> = &'a dyn Fn(&Path, &[EpochLog]) -> Result<(), String>;

/// [`train_with`] without an epoch hook.
pub fn train(
    dataset_dir: &Path,
    run_dir: &Path,
    cfg: &TrainConfig,
    ctl: &RunControl,
) -> Result<TrainSummary, TrainerError> {
    train_with(dataset_dir, run_dir, cfg, ctl, &|_, _| Ok(()))
}

/// Train a model on `dataset_dir`'s train split, validating on its val split, into `run_dir`
/// (or resume it), calling `on_epoch` after each epoch.
///
/// The stages, each its own function below: open the dataset (metadata, checksum) → check the
/// run folder (a fresh run never overwrites one; a resume must continue the same settings) →
/// write config.json and decode the images → start the model and optimizer → per epoch:
/// steps, validation, checkpoint.
pub fn train_with(
    dataset_dir: &Path,
    run_dir: &Path,
    cfg: &TrainConfig,
    ctl: &RunControl,
    on_epoch: EpochHook<'_>,
) -> Result<TrainSummary, TrainerError> {
    let started = Instant::now();
    cfg.validate()?;
    let device = ctl.device.device()?;
    let train_device = device.clone().autodiff();
    let data = DatasetInfo::open(dataset_dir)?;
    cfg.check_fits(data.n_train, &data.metadata_path)?;
    let run = RunFiles(run_dir.to_path_buf());
    let resumed = check_run(&run, cfg, ctl, &data)?;
    if let Some(done) = resumed.as_ref().filter(|s| s.epoch >= cfg.epochs) {
        // `--epochs` as many as the run has (check_run refused fewer): nothing to train, and
        // config.json stays as it is.
        let last_img_per_s = done.log.last().map_or(0.0, |l| l.img_per_s);
        return Ok(summary(done, 0, started, &data, last_img_per_s, cfg));
    }
    let kept = if ctl.resume { RunConfig::read(&run.config()).ok() } else { None };
    let run_config = RunConfig {
        tool_version: TOOL_VERSION.into(),
        burn_version: "0.22.1".into(),
        dataset: dataset_dir.to_path_buf(),
        dataset_sha256: data.sha256.clone(),
        train_images: data.n_train,
        val_images: data.n_val,
        weights_sha256: cfg.weights.as_deref().map(weights_sha256).transpose()?,
        init_sha256: cfg
            .init
            .as_deref()
            .map(|r| init_source(r, cfg).and_then(|(best, _)| weights_sha256(&best)))
            .transpose()?,
        // A resumed run keeps the answer settings it was given (check_run has read this file).
        predict_input_size: kept.as_ref().and_then(|c| c.predict_input_size.clone()),
        // A run trained on equalized images is answered on equalized images.
        predict_clahe: cfg.clahe.or(kept.as_ref().and_then(|c| c.predict_clahe)),
        train: RunSettings { hyper: cfg.clone(), control: ctl.clone() },
    };
    // From here on the run folder is written to: a failure before an epoch is saved removes
    // what this call wrote (RunFiles::after_failure), so the corrected command can start afresh.
    let before = run.before();
    let mut finished = resumed.as_ref().map_or(0, |s| s.epoch);
    let epochs = Epochs { cfg, ctl, run: &run, data: &data, device: &device, on_epoch };
    let trained = run.create(&run_config).and_then(|()| epochs.run(resumed, &train_device, &mut finished));
    let (learner, remaining, last_img_per_s) = trained.map_err(|e| run.after_failure(e, &before, finished))?;
    let state = &learner.state;
    if state.best_epoch == 0 {
        return Err(TrainerError::file(
            run.state(),
            format!("no epoch finished (the run already has {} epochs)", state.epoch),
        ));
    }
    Ok(summary(state, remaining, started, &data, last_img_per_s, cfg))
}

/// What `train` reports for a run in `state`, `epochs_run` of its epochs run by this call.
fn summary(
    state: &State,
    epochs_run: usize,
    started: Instant,
    data: &DatasetInfo,
    train_img_per_s: f64,
    cfg: &TrainConfig,
) -> TrainSummary {
    TrainSummary {
        best_val_loss: state.best_val_loss,
        best_val_r2: state.best_val_r2,
        best_epoch: state.best_epoch,
        epochs_run,
        epochs_total: state.epoch,
        seconds: started.elapsed().as_secs_f64(),
        train_images: data.n_train,
        val_images: data.n_val,
        train_img_per_s,
        pretrained: cfg.weights.is_some(),
    }
}

/// The part of a run after config.json is written: decode, start the model, the epochs.
struct Epochs<'a> {
    cfg: &'a TrainConfig,
    ctl: &'a RunControl,
    run: &'a RunFiles,
    data: &'a DatasetInfo,
    /// The plain device validation runs on.
    device: &'a Device,
    on_epoch: EpochHook<'a>,
}

impl Epochs<'_> {
    /// The learner after the last epoch, the epochs this call ran and the last one's img/s.
    /// `finished` follows the last epoch saved (state.json written), for the caller's cleanup.
    fn run(
        &self,
        resumed: Option<State>,
        train_device: &Device,
        finished: &mut usize,
    ) -> Result<(Learner, usize, f64), TrainerError> {
        let (cfg, ctl, run, data) = (self.cfg, self.ctl, self.run, self.data);
        let (train_set, val_set) = data.decode(cfg.input_size, cfg.clahe, ctl.progress)?;
        let mut learner = Learner::start(cfg, run, resumed, train_device)?;

        let steps_per_epoch = data.n_train.div_ceil(cfg.batch);
        let first_epoch = learner.state.epoch + 1;
        let remaining = cfg.epochs.saturating_sub(learner.state.epoch);
        let bar = progress_bar(
            ctl.progress,
            (remaining * steps_per_epoch) as u64,
            "{msg} [{bar:30}] {pos}/{len} steps, {elapsed_precise} elapsed, ETA {eta_precise}",
        );
        let fail = |e: TrainerError| {
            bar.finish_and_clear();
            e
        };
        let mut last_img_per_s = f64::NAN;
        for epoch in first_epoch..=cfg.epochs {
            let t0 = Instant::now();
            let train_loss;
            (learner, train_loss) = learner.train_epoch(cfg, &train_set, epoch, &bar).map_err(fail)?;
            last_img_per_s = data.n_train as f64 / t0.elapsed().as_secs_f64();
            let (val_loss, val_r2) = validate(&learner.model, &val_set, cfg, ctl.device, self.device);
            learner.state.log.push(EpochLog {
                epoch,
                train_loss,
                val_loss,
                val_r2,
                lr: cfg.lr,
                img_per_s: last_img_per_s,
                seconds: t0.elapsed().as_secs_f64(),
            });
            learner.checkpoint(run, epoch, val_loss, val_r2).map_err(fail)?;
            *finished = epoch;
            (self.on_epoch)(&run.0, &learner.state.log).map_err(|m| fail(TrainerError::file(&run.0, m)))?;
            bar.println(format!(
                "epoch {epoch:>3}: train loss {train_loss:.5}  val loss {val_loss:.5}  val R² {val_r2:.4}  {last_img_per_s:.1} img/s"
            ));
        }
        bar.finish_and_clear();
        Ok((learner, remaining, last_img_per_s))
    }
}

/// A dataset folder before its images are decoded: metadata rows, split sizes, checksum.
struct DatasetInfo {
    dir: PathBuf,
    metadata_path: PathBuf,
    manifest_path: PathBuf,
    rows: Vec<corridor_schema::MetadataRow>,
    sha256: String,
    n_train: usize,
    n_val: usize,
}

impl DatasetInfo {
    fn open(dir: &Path) -> Result<DatasetInfo, TrainerError> {
        let metadata_path = dir.join("metadata.csv");
        let manifest_path = dir.join("dataset.json");
        let rows = corridor_schema::dataset::read_metadata(&metadata_path)?;
        let sha256 = corridor_schema::image_io::sha256_file(&manifest_path)?;
        let n_train = rows.iter().filter(|r| r.split == Split::Train).count();
        let n_val = rows.iter().filter(|r| r.split == Split::Val).count();
        if n_train == 0 || n_val == 0 {
            return Err(TrainerError::file(
                &metadata_path,
                format!("needs train and val rows, has {n_train} train and {n_val} val"),
            ));
        }
        Ok(DatasetInfo { dir: dir.to_path_buf(), metadata_path, manifest_path, rows, sha256, n_train, n_val })
    }

    /// Decode, equalize (`clahe`) and resize the train and val images (in parallel, in metadata
    /// order).
    fn decode(
        &self,
        size: u32,
        clahe: Option<crate::contrast::Clahe>,
        progress: bool,
    ) -> Result<(Vec<Sample>, Vec<Sample>), TrainerError> {
        let loading =
            progress_bar(progress, (self.n_train + self.n_val) as u64, "decoding {pos}/{len} images [{bar:30}] {eta}");
        let (train_set, small_train) = load_split(&self.dir, &self.rows, Split::Train, size, clahe, &loading)?;
        let (val_set, small_val) = load_split(&self.dir, &self.rows, Split::Val, size, clahe, &loading)?;
        loading.finish_and_clear();
        if let Some(c) = clahe.filter(|_| small_train + small_val > 0) {
            eprintln!(
                "warning: --clahe left {} of {} images as they are: under {} px on a side, {} × {} tiles would be under {} px",
                small_train + small_val,
                train_set.len() + val_set.len(),
                c.tiles * crate::contrast::MIN_TILE_PX,
                c.tiles,
                c.tiles,
                crate::contrast::MIN_TILE_PX
            );
        }
        Ok((train_set, val_set))
    }
}

/// The files of one run folder.
struct RunFiles(PathBuf);

impl RunFiles {
    fn config(&self) -> PathBuf {
        self.0.join(CONFIG_FILE)
    }
    fn state(&self) -> PathBuf {
        self.0.join(CKPT_DIR).join(STATE_FILE)
    }
    fn checkpoint_dir(&self) -> PathBuf {
        self.0.join(CKPT_DIR)
    }

    /// The folders, and config.json (rewritten on resume: the same hyperparameters, this
    /// call's control).
    fn create(&self, cfg: &RunConfig) -> Result<(), TrainerError> {
        std::fs::create_dir_all(self.checkpoint_dir()).map_err(|e| TrainerError::io(self.checkpoint_dir(), e))?;
        write_json(&self.config(), cfg)
    }

    /// What the folder holds before this call writes to it: the cleanup after a failure
    /// removes only what this call made.
    fn before(&self) -> Before {
        Before {
            dir: self.0.exists(),
            checkpoint_dir: self.checkpoint_dir().exists(),
            best: self.0.join(BEST_FILE).exists(),
            best_json: self.0.join(BEST_JSON).exists(),
        }
    }

    /// After a failure once config.json is written (a divergence, weights or an image that do
    /// not load, a failed write): when the run has no finished epoch, remove what the trainer
    /// wrote (config.json, the first epoch's files, the checkpoint folder and the run folder if
    /// this call made them and that leaves them empty), so a stub does not block the corrected
    /// command; a run with a finished epoch keeps everything. Never removes anything but these
    /// (`remove_dir` refuses a folder that holds files), nor a folder that existed before.
    fn after_failure(&self, e: TrainerError, before: &Before, finished_epochs: usize) -> TrainerError {
        if finished_epochs > 0 || self.state().exists() {
            return match e {
                TrainerError::Diverged { .. } => e.with_note(format!(
                    "{} keeps its {finished_epochs} finished epoch(s) (best.bpk); start the retry in another --out",
                    self.0.display()
                )),
                other => other,
            };
        }
        let _ = std::fs::remove_file(self.config());
        let _ = std::fs::remove_file(model_ckpt(&self.0, 1));
        let _ = std::fs::remove_file(optim_ckpt(&self.0, 1));
        if !before.best {
            let _ = std::fs::remove_file(self.0.join(BEST_FILE));
        }
        if !before.best_json {
            let _ = std::fs::remove_file(self.0.join(BEST_JSON));
        }
        if !before.checkpoint_dir {
            let _ = std::fs::remove_dir(self.checkpoint_dir());
        }
        let note = if !before.dir && std::fs::remove_dir(&self.0).is_ok() {
            format!("{} held no finished epoch and was removed", self.0.display())
        } else {
            format!(
                "{} held no finished epoch: its config.json was removed, so `train` without --resume starts afresh there",
                self.0.display()
            )
        };
        e.with_note(note)
    }
}

/// What a run folder held before a call of `train` wrote to it ([`RunFiles::before`]).
struct Before {
    dir: bool,
    checkpoint_dir: bool,
    best: bool,
    best_json: bool,
}

/// The resume check: a fresh run never overwrites a run; a resumed one must continue the same
/// dataset and hyperparameters (the error names the first that differs) and ask at least the
/// epochs it has. Returns the last finished epoch's state to continue from, if any.
fn check_run(
    run: &RunFiles,
    cfg: &TrainConfig,
    ctl: &RunControl,
    data: &DatasetInfo,
) -> Result<Option<State>, TrainerError> {
    let config_path = run.config();
    if !ctl.resume {
        if config_path.exists() {
            return Err(TrainerError::file(
                &config_path,
                "already holds a run: pass --resume to continue it, or choose another --out",
            ));
        }
        return Ok(None);
    }
    let old = RunConfig::read(&config_path)?;
    if old.dataset_sha256 != data.sha256 {
        return Err(TrainerError::file(
            &config_path,
            format!(
                "was trained on a dataset with sha256 {} but {} has {}",
                old.dataset_sha256,
                data.manifest_path.display(),
                data.sha256
            ),
        ));
    }
    if let Some(diff) = TrainConfig::first_difference(&old.train.hyper, cfg) {
        return Err(TrainerError::file(
            &config_path,
            format!("--resume needs the same settings (only --epochs may change): {diff}"),
        ));
    }
    let state_path = run.state();
    if !state_path.exists() {
        return Ok(None);
    }
    let state: State = read_json(&state_path)?;
    // Fewer epochs than the run holds would rewrite config.json to disagree with its weights.
    if state.epoch > cfg.epochs {
        return Err(TrainerError::Config(format!(
            "{} already has {} epochs; --epochs must be at least {} to resume",
            run.0.display(),
            state.epoch,
            state.epoch
        )));
    }
    Ok(Some(state))
}

fn weights_sha256(path: &Path) -> Result<String, TrainerError> {
    if !path.is_file() {
        return Err(TrainerError::file(path, "no such weights file"));
    }
    Ok(corridor_schema::image_io::sha256_file(path)?)
}

/// `dir` must be a run folder (`corridor train --out`'s, with its config.json). Where it is not,
/// say what it is instead: the first argument of `corridor predict models/synth photo.jpg` is
/// the one a new user gets wrong (an image, the source folder, the dataset, a typo), and
/// "photo.jpg/config.json: Not a directory" told them nothing.
pub fn check_run_folder(dir: &Path) -> Result<(), TrainerError> {
    if dir.join(CONFIG_FILE).is_file() {
        return Ok(());
    }
    let is_image = dir
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| corridor_schema::folder::IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
    let what = if !dir.exists() {
        "no such run folder (a run folder is what `corridor train --out` writes; models/synth is the \
         bundled one)"
            .to_string()
    } else if dir.is_file() && is_image {
        format!(
            "an image, not a run folder: the run comes first, then the images (`corridor predict models/synth \
             {}` with the bundled model)",
            dir.display()
        )
    } else if dir.is_file() {
        "a file, not a run folder (the folder `corridor train --out` wrote)".to_string()
    } else if dir.join("dataset.json").is_file() {
        "a dataset (`corridor build`'s output), not a run folder: `corridor train DATASET --out RUN` \
         trains one on it"
            .to_string()
    } else if dir.join("annotations.jsonl").is_file() {
        "a source folder (images and annotations.jsonl), not a run folder: `corridor build` makes a \
         dataset of it, `corridor train` a run of that"
            .to_string()
    } else {
        format!("no {CONFIG_FILE} in it: not a run folder (the folder `corridor train --out` writes)")
    };
    Err(TrainerError::file(dir, what))
}

/// The `--init` run's best weights and its model kind, after checking that they fit this run:
/// same model kind, and the same input size unless the network is fully convolutional. The
/// heatmap CNN's parameters are convolutions, a soft-argmax over whatever S/8 grid the input
/// gives and a head over (x̂, ŷ, x̂³, a global mean), all in image-relative units, so weights
/// from 128 px mean the same at 160 px (fine-tuning at a larger size: more of each pixel).
/// The other models' pooled heads read a fixed grid of cells whose content changes with S.
fn init_source(init_run: &Path, cfg: &TrainConfig) -> Result<(PathBuf, ModelKind), TrainerError> {
    check_run_folder(init_run)?;
    let src = RunConfig::read(&init_run.join(CONFIG_FILE))?;
    let (kind, size) = (src.train.hyper.model, src.train.hyper.input_size);
    // A heatmap run's weights also start a heatmap-context run (its context branch fresh).
    let same = kind == cfg.model || (kind == ModelKind::Heatmap && cfg.model == ModelKind::HeatmapContext);
    if !same || (size != cfg.input_size && !kind.is_heatmap()) {
        return Err(TrainerError::file(
            init_run.join(CONFIG_FILE),
            format!(
                "--init needs a run of the same model and input size: it is {} at {size} px, this run asks {} at {} px",
                kind.as_str(),
                cfg.model.as_str(),
                cfg.input_size
            ),
        ));
    }
    let best = init_run.join(BEST_FILE);
    if !best.is_file() {
        return Err(TrainerError::file(&best, "missing: the --init run has not finished an epoch"));
    }
    Ok((best, kind))
}

/// The weights a fresh run starts from: `--init`'s run, `--weights`' ImageNet file, or the
/// seeded initialisation (model.rs).
pub fn initial_model(cfg: &TrainConfig, device: &Device) -> Result<Regressor, TrainerError> {
    if let Some(init_run) = &cfg.init {
        let (best, from) = init_source(init_run, cfg)?;
        return match (load_model(&best, from, device)?, cfg.model) {
            (Regressor::Heatmap(m), ModelKind::HeatmapContext) if m.context.is_none() => {
                Ok(Regressor::Heatmap(m.with_context(cfg.seed, device)).with_stable_ids())
            }
            (model, _) => Ok(model),
        };
    }
    let mut model = Regressor::new(cfg.model, cfg.seed, device);
    if let (Some(path), Regressor::Resnet18(net)) = (&cfg.weights, &mut model) {
        crate::weights::load_torchvision_resnet18(net, path, device)?;
        return Ok(model.with_stable_ids());
    }
    Ok(model)
}

/// The model, its optimizer and the run's progress, carried from epoch to epoch.
struct Learner {
    model: Regressor,
    optim: ModuleOptimizer,
    state: State,
    /// The autodiff device the model trains on.
    device: Device,
}

impl Learner {
    /// Fresh (see [`initial_model`]) or from the last checkpoint of a resumed run.
    fn start(
        cfg: &TrainConfig,
        run: &RunFiles,
        resumed: Option<State>,
        device: &Device,
    ) -> Result<Learner, TrainerError> {
        let sgd = SgdConfig::new()
            .with_momentum(Some(MomentumConfig { momentum: cfg.momentum, dampening: cfg.dampening, nesterov: false }))
            .with_weight_decay(
                (cfg.weight_decay > 0.0).then_some(WeightDecayConfig { penalty: cfg.weight_decay as f32 }),
            );
        let optim: ModuleOptimizer = sgd.init();
        Ok(match resumed {
            Some(state) => {
                let model = load_model(&model_ckpt(&run.0, state.epoch), cfg.model, device)?;
                let optim_path = optim_ckpt(&run.0, state.epoch);
                let optim = optim.load(&optim_path).map_err(|e| TrainerError::file(&optim_path, e.to_string()))?;
                Learner { model, optim, state, device: device.clone() }
            }
            None => Learner {
                model: initial_model(cfg, device)?,
                optim,
                state: State {
                    epoch: 0,
                    best_epoch: 0,
                    best_val_loss: f64::INFINITY,
                    best_val_r2: f64::NAN,
                    log: Vec::new(),
                },
                device: device.clone(),
            },
        })
    }

    /// One epoch of SGD steps in the epoch's seeded order; returns the learner after it and the
    /// mean train loss. (By value: burn's optimizer step takes the model by value.)
    fn train_epoch(
        mut self,
        cfg: &TrainConfig,
        train_set: &[Sample],
        epoch: usize,
        bar: &indicatif::ProgressBar,
    ) -> Result<(Learner, f64), TrainerError> {
        let order = epoch_order(train_set.len(), cfg.seed, epoch);
        let mut loss_sum = 0.0f64;
        for (step, idx) in order.chunks(cfg.batch).enumerate() {
            let items: Vec<&Sample> = idx.iter().map(|&i| &train_set[i]).collect();
            let batch =
                make_batch(&items, cfg.input_size as usize, Some((&cfg.augment, cfg.seed, epoch, idx)), &self.device);
            let loss;
            (self.model, loss) =
                sgd_step(&mut self.optim, self.model, batch, cfg.lr).map_err(|loss| TrainerError::Diverged {
                    message: format!("training diverged at epoch {epoch}, step {} (loss {loss}): lower --lr", step + 1),
                })?;
            loss_sum += loss * idx.len() as f64;
            bar.set_message(format!("epoch {epoch}/{} loss {loss:.4}", cfg.epochs));
            bar.inc(1);
        }
        Ok((self, loss_sum / train_set.len() as f64))
    }

    /// The new epoch's files first, then the state that points at them (a crash leaves the
    /// previous consistent checkpoint); `best` when validation improved; then log.csv.
    fn checkpoint(&mut self, run: &RunFiles, epoch: usize, val_loss: f64, val_r2: f64) -> Result<(), TrainerError> {
        let mpath = model_ckpt(&run.0, epoch);
        corridor_schema::io::write_atomic(&mpath, &model_bytes(&self.model, &mpath)?)?;
        let opath = optim_ckpt(&run.0, epoch);
        let obytes = self
            .optim
            .into_bytes()
            .and_then(|b| Ok(in_name_order(b)?))
            .map_err(|e| TrainerError::file(&opath, e.to_string()))?;
        corridor_schema::io::write_atomic(&opath, &obytes)?;
        let state = &mut self.state;
        if val_loss < state.best_val_loss || state.best_epoch == 0 {
            state.best_val_loss = val_loss;
            state.best_val_r2 = val_r2;
            state.best_epoch = epoch;
            let bpath = run.0.join(BEST_FILE);
            corridor_schema::io::write_atomic(&bpath, &model_bytes(&self.model, &bpath)?)?;
            write_json(
                &run.0.join(BEST_JSON),
                &serde_json::json!({"epoch": epoch, "val_loss": val_loss, "val_r2": val_r2}),
            )?;
        }
        let previous = state.epoch;
        state.epoch = epoch;
        write_json(&run.state(), &*state)?;
        if previous > 0 {
            let _ = std::fs::remove_file(model_ckpt(&run.0, previous));
            let _ = std::fs::remove_file(optim_ckpt(&run.0, previous));
        }
        corridor_schema::io::write_csv_atomic(&run.0.join("log.csv"), &state.log)?;
        Ok(())
    }
}

/// One SGD step on the batch's MSE: the updated model and the loss, or `Err(loss)` when the
/// loss is not finite. By value, as burn's optimizer takes the model: no second reference keeps
/// the old parameters alive while they are updated.
fn sgd_step(
    optim: &mut ModuleOptimizer,
    model: Regressor,
    batch: crate::data::Batch,
    lr: f64,
) -> Result<(Regressor, f64), f64> {
    let pred = model.forward(batch.images);
    let loss = (pred - batch.targets).powi_scalar(2).mean();
    let value = f64::from(loss.clone().into_scalar::<f32>());
    if !value.is_finite() {
        return Err(value);
    }
    let grads = GradientsParams::from_grads(loss.backward(), &model);
    Ok((optim.step(lr, model, grads), value))
}

/// Validation loss (MSE) and R² of `model` in inference mode on the val set. On the CPU it goes
/// through the inference engine (BN folded, NHWC) — the same numbers `predict` will give, at
/// inference speed; elsewhere through burn.
fn validate(
    model: &Regressor,
    val_set: &[Sample],
    cfg: &TrainConfig,
    device_choice: DeviceChoice,
    device: &Device,
) -> (f64, f64) {
    let eval = model.valid();
    let pred = if matches!(device_choice, DeviceChoice::Cpu | DeviceChoice::Onednn) {
        let p = crate::infer::Predictor::from_model(&eval, cfg.input_size);
        let refs: Vec<&[u8]> = val_set.iter().map(|s| s.pixels.as_slice()).collect();
        p.predict_resized(&refs)
    } else {
        predict_samples(&eval, val_set, cfg.input_size as usize, cfg.batch.max(8), device)
    };
    let truth: Vec<f64> = val_set.iter().map(|s| f64::from(s.omega)).collect();
    let val_loss = pred.iter().zip(&truth).map(|(p, t)| (p - t).powi(2)).sum::<f64>() / truth.len() as f64;
    // corridor-core's R² (sklearn's definition); NaN in the log when undefined (constant truth).
    let val_r2 = corridor_core::metrics::r2_score(&truth, &pred).unwrap_or(f64::NAN);
    (val_loss, val_r2)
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
        assert!(c.weights.is_none() && c.init.is_none() && c.augment.is_none());
        let r = RunControl::default();
        assert!(!r.resume && r.progress && r.device == DeviceChoice::Cpu);
    }

    #[test]
    fn bad_settings_are_named() {
        let c = TrainConfig { batch: 0, ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--batch"));
        let c =
            TrainConfig { model: ModelKind::Small, weights: Some("w.safetensors".into()), ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--model resnet18"));
        let c = TrainConfig { weights: Some("w".into()), init: Some("run".into()), ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--weights and --init"));
        let c = TrainConfig { augment: Augment { hue: 0.7, ..Augment::NONE }, ..TrainConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--hue must be in [0, 0.5]"));
        let c = TrainConfig { batch: 16, ..TrainConfig::default() };
        let err = c.check_fits(12, Path::new("d/metadata.csv")).unwrap_err().to_string();
        assert!(err.contains("--batch 16") && err.contains("12 train images"), "{err}");
        assert!(TrainConfig { batch: 12, ..c }.check_fits(12, Path::new("m")).is_ok());
    }

    #[test]
    fn a_resume_mismatch_names_the_field() {
        let run = TrainConfig { lr: 0.01, ..TrainConfig::default() };
        assert_eq!(TrainConfig::first_difference(&run, &TrainConfig { epochs: 99, ..run.clone() }), None);
        assert_eq!(
            TrainConfig::first_difference(&run, &TrainConfig { lr: 0.02, ..run.clone() }).unwrap(),
            "--lr differs: the run has 0.01, this call asks 0.02"
        );
        let asked = TrainConfig { input_size: 64, ..run.clone() };
        assert_eq!(
            TrainConfig::first_difference(&run, &asked).unwrap(),
            "--input-size differs: the run has 224, this call asks 64"
        );
        let asked = TrainConfig { augment: Augment { hflip: true, ..Augment::NONE }, ..run.clone() };
        assert_eq!(
            TrainConfig::first_difference(&run, &asked).unwrap(),
            "--hflip differs: the run has false, this call asks true"
        );
        let asked = TrainConfig { clahe: Some(crate::contrast::Clahe::USUAL), ..run.clone() };
        assert_eq!(
            TrainConfig::first_difference(&asked, &run).unwrap(),
            r#"--clahe differs: the run has {"clip_limit":2.0,"tiles":8}, this call asks none"#
        );
        let asked = TrainConfig { init: Some("runs/a".into()), ..run.clone() };
        assert_eq!(
            TrainConfig::first_difference(&run, &asked).unwrap(),
            "--init differs: the run has none, this call asks runs/a"
        );
        let asked = TrainConfig { dampening: 0.1, ..run.clone() };
        assert!(TrainConfig::first_difference(&run, &asked).unwrap().starts_with("dampening differs"));
    }

    #[test]
    fn config_json_of_an_older_run_still_reads() {
        // The `train` object as written before the hyperparameter/run-control split and before
        // the photometric augmentations and --init existed.
        let old = r#"{"model":"small","epochs":3,"batch":8,"lr":0.003,"momentum":0.9,"dampening":0.0,
            "weight_decay":0.005,"input_size":32,"seed":3,"weights":null,"resume":true,"progress":false,
            "device":"cpu","augment":{"hflip":true,"jitter":0.2}}"#;
        let s: RunSettings = serde_json::from_str(old).unwrap();
        assert_eq!(s.hyper.lr, 0.003);
        assert_eq!((s.hyper.model, s.hyper.input_size), (ModelKind::Small, 32));
        assert_eq!(s.hyper.augment, Augment { hflip: true, jitter: 0.2, ..Augment::NONE });
        assert!(s.control.resume && !s.control.progress);
        // And what is written now holds every key the old file had, in the same place.
        let now: serde_json::Value = serde_json::to_value(&s).unwrap();
        let before: serde_json::Value = serde_json::from_str(old).unwrap();
        for (k, v) in before.as_object().unwrap() {
            if k == "augment" {
                for (ak, av) in v.as_object().unwrap() {
                    let n = &now["augment"][ak];
                    match (n.as_f64(), av.as_f64()) {
                        // f32 fields: 0.2f32 widens to 0.20000000298…
                        (Some(x), Some(y)) => assert!((x - y).abs() < 1e-6, "augment.{ak}: {x} vs {y}"),
                        _ => assert_eq!(n, av, "augment.{ak}"),
                    }
                }
            } else {
                assert_eq!(&now[k], v, "{k}");
            }
        }
    }
}
