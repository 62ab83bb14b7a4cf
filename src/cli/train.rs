//! `corridor train`: fit the steering CNN on a dataset/ folder (paper §IV).

use anyhow::{Context, Result};
use corridor_trainer::{Augment, DeviceChoice, ModelKind, RunControl, TrainConfig};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ModelArg {
    /// The paper's ResNet-18 (torchvision layout, last layer → 1 output)
    Resnet18,
    /// A compact 3-stage CNN for quick runs
    Small,
    /// A 5-stage CNN (63 px receptive field at 128 px), linear head over a 4×4 grid (models/synth v4)
    Medium,
    /// The medium CNN's stages with a soft-argmax head that places the vanishing point: the bundled models/synth (S a multiple of 32)
    Heatmap,
    /// The heatmap CNN plus a score from the whole image (a 5×5 and a 3×3 convolution on stage 5): for wide halls; `--init` takes a heatmap run
    HeatmapContext,
}

impl From<ModelArg> for ModelKind {
    fn from(m: ModelArg) -> ModelKind {
        match m {
            ModelArg::Resnet18 => ModelKind::Resnet18,
            ModelArg::Small => ModelKind::Small,
            ModelArg::Medium => ModelKind::Medium,
            ModelArg::Heatmap => ModelKind::Heatmap,
            ModelArg::HeatmapContext => ModelKind::HeatmapContext,
        }
    }
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum DeviceArg {
    /// burn's pure-Rust flex CPU backend
    Cpu,
    /// CUDA GPU 0 (build with `--features cuda`)
    Cuda,
    /// Any GPU through wgpu (build with `--features wgpu`)
    Wgpu,
    /// The CPU backend with its convolutions on oneDNN, PyTorch's CPU kernels: about 1.4× the
    /// training speed of `cpu`; needs `apt install libdnnl2`; the same bits for the same
    /// --threads, not across thread counts
    Onednn,
}

/// The hyperparameter and device flags `corridor train` and `corridor cv` share.
#[derive(Debug, clap::Args)]
pub struct TrainFlags {
    #[arg(long, value_enum, default_value = "resnet18")]
    pub model: ModelArg,
    #[arg(long, default_value_t = 40)]
    pub epochs: usize,
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// SGD learning rate (constant)
    #[arg(long, default_value_t = 0.005)]
    pub lr: f64,
    #[arg(long, default_value_t = 0.9)]
    pub momentum: f64,
    #[arg(long, default_value_t = 0.005)]
    pub weight_decay: f64,
    /// Images are resized to SIZE×SIZE
    #[arg(long, default_value_t = 224)]
    pub input_size: u32,
    /// ImageNet ResNet-18 weights in torchvision names (safetensors; see
    /// trainer/scripts/export_resnet18_safetensors.py). Without it the model starts from scratch.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceArg,
    /// Train-time augmentation: mirror half the images and negate their ω
    #[arg(long)]
    pub hflip: bool,
    /// Train-time augmentation: brightness/contrast factors from U(1−J, 1+J)
    #[arg(long, default_value_t = 0.0)]
    pub jitter: f32,
    /// Train-time augmentation: saturation factor from U(1−S, 1+S)
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub saturation: f32,
    /// Train-time augmentation: hue shift from U(−H, H) turns of the colour wheel (H ≤ 0.5)
    #[arg(long, default_value_t = 0.0, value_name = "H")]
    pub hue: f32,
    /// Train-time augmentation: gamma γ = (1+G)^U(−1,1) on the 0–1 scale
    #[arg(long, default_value_t = 0.0, value_name = "G")]
    pub gamma: f32,
    /// Train-time augmentation: probability of turning an image grey
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub grayscale: f32,
    /// Train-time augmentation: Gaussian sensor noise, σ from U(0, N) on the 0–1 scale
    #[arg(long, default_value_t = 0.0, value_name = "N")]
    pub noise: f32,
    /// Train-time augmentation: Gaussian blur, σ from U(0, B) pixels of the input size
    #[arg(long, default_value_t = 0.0, value_name = "B")]
    pub blur: f32,
    /// Train-time augmentation: probability of a JPEG round trip at quality U(8, 25), the build's JPEG noise
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub jpeg: f32,
    /// Equalize every image's lightness tile by tile before resizing it (CLAHE: OpenCV's clip 2
    /// on 8 × 8 tiles, as models/synth answers), in training and then in predict, eval and drive
    /// (config.json's predict_clahe). Images under 192 px on a side are left as they are
    #[arg(long)]
    pub clahe: bool,
}

impl TrainFlags {
    /// The hyperparameters these flags ask for (seed and `--init` are the caller's).
    pub fn config(&self, seed: u64) -> TrainConfig {
        TrainConfig {
            model: self.model.into(),
            epochs: self.epochs,
            batch: self.batch,
            lr: self.lr,
            momentum: self.momentum,
            weight_decay: self.weight_decay,
            input_size: self.input_size,
            seed,
            weights: self.weights.clone(),
            augment: Augment {
                hflip: self.hflip,
                jitter: self.jitter,
                saturation: self.saturation,
                hue: self.hue,
                gamma: self.gamma,
                grayscale: self.grayscale,
                noise: self.noise,
                blur: self.blur,
                jpeg: self.jpeg,
            },
            clahe: self.clahe.then_some(corridor_trainer::contrast::Clahe::USUAL),
            ..TrainConfig::default()
        }
    }

    pub fn device(&self) -> DeviceChoice {
        match self.device {
            DeviceArg::Cpu => DeviceChoice::Cpu,
            DeviceArg::Cuda => DeviceChoice::Cuda,
            DeviceArg::Wgpu => DeviceChoice::Wgpu,
            DeviceArg::Onednn => DeviceChoice::Onednn,
        }
    }
}

#[derive(Debug, clap::Args)]
#[command(after_help = "Defaults are the paper's: ResNet-18 at 224×224, MSE, SGD lr 0.005, momentum 0.9 \
(dampening 0), weight decay 0.005, batch 8, 40 epochs. Reads metadata.csv's train and val rows; writes \
RUN/config.json, RUN/log.csv, RUN/loss.png, a checkpoint per epoch and RUN/best.bpk (lowest val loss).\n\n\
Examples:\n  corridor train dataset --out runs/small --model small --epochs 5 --input-size 64\n  \
corridor train dataset --out runs/paper --weights resnet18_imagenet.safetensors\n  \
corridor train dataset --out runs/paper --resume          # continue after an interruption\n  \
corridor train my_photos_dataset --out runs/mine --init models/synth --model heatmap-context --input-size 160 --epochs 5\n  \
corridor train dataset --out runs/aug --hflip --jitter 0.3 --saturation 0.3 --hue 0.05 --gamma 0.3 \
--grayscale 0.1 --noise 0.03 --blur 1.5 --jpeg 0.2\n  \
cargo run --release --features cuda -- train dataset --out runs/gpu --device cuda")]
pub struct Args {
    /// The dataset folder (metadata.csv, dataset.json, images/), as `corridor build` writes it
    pub dataset: PathBuf,
    /// Skip hashing the images before training (metadata, splits and file presence are still
    /// checked): for huge datasets already verified with `corridor check`
    #[arg(long)]
    pub no_verify: bool,
    /// The run folder to create (or to continue with --resume)
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub train: TrainFlags,
    /// Seeds the initial weights, the batch order and the augmentation
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue RUN from its last checkpoint (same settings; --epochs may grow)
    #[arg(long)]
    pub resume: bool,
    /// Start from the best weights of another run (same --model; same --input-size too, except
    /// for the fully convolutional heatmap CNN), e.g. to fine-tune a synthetic model on your own
    /// annotated photos. Excludes --weights.
    #[arg(long, value_name = "RUN")]
    pub init: Option<PathBuf>,
    #[command(flatten)]
    pub threads: super::args::ThreadsArg,
    /// No progress bar
    #[arg(long)]
    pub quiet: bool,
    /// Print the summary as JSON
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    // Never train on a dataset that `corridor check` rejects (a leak, a changed file).
    if let Some(what) = corridor_dataset::check::not_a_dataset(&a.dataset) {
        anyhow::bail!(what);
    }
    let report = corridor_dataset::check::check_with(&a.dataset, !a.no_verify);
    if !report.ok() {
        let n = report.problems.len();
        let shown: Vec<&str> = report.problems.iter().take(10).map(String::as_str).collect();
        anyhow::bail!(
            "{} fails its check ({n} problem{}), not training on it:\n  {}{}\nrebuild it with `corridor build`, or see `corridor check {}`",
            a.dataset.display(),
            if n == 1 { "" } else { "s" },
            shown.join("\n  "),
            if n > 10 { "\n  …" } else { "" },
            a.dataset.display()
        );
    }
    let cfg = TrainConfig { init: a.init, ..a.train.config(a.seed) };
    let ctl = RunControl { resume: a.resume, progress: !a.quiet, device: a.train.device() };
    if cfg.weights.is_none() && cfg.init.is_none() && !ctl.resume {
        eprintln!("no --weights: {} starts from random initialisation", cfg.model.as_str());
    }
    // The weights do not depend on --threads on the CPU path (`--device onednn`: they do).
    let s = a
        .threads
        .pool()?
        .install(|| {
            corridor_trainer::train_with(
                &a.dataset,
                &a.out,
                &cfg,
                &ctl,
                &corridor_eval::report::loss_curve::loss_curve_hook,
            )
        })
        .with_context(|| format!("training on {} into {}", a.dataset.display(), a.out.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
    } else if s.epochs_run == 0 {
        // A resume of a run that already has --epochs epochs: say so, not "0 epochs in 0.9 s".
        println!(
            "{} already has its {} epochs: nothing to train (pass a larger --epochs to continue); best epoch {}: val loss {:.5}, val R² {:.4} → {}",
            a.out.display(),
            s.epochs_total,
            s.best_epoch,
            s.best_val_loss,
            s.best_val_r2,
            a.out.join("best.bpk").display()
        );
    } else {
        println!(
            "best epoch {} of {}: val loss {:.5}, val R² {:.4}; {} epochs in {:.1} s ({:.2} img/s) → {}",
            s.best_epoch,
            s.epochs_total,
            s.best_val_loss,
            s.best_val_r2,
            s.epochs_run,
            s.seconds,
            s.train_img_per_s,
            a.out.join("best.bpk").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
