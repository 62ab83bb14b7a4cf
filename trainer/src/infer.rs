//! Inference: a trained run → ω per image. BatchNorm is folded into the convolution before it
//! (w' = w·γ/√(σ²+ε), b' = β − μ·γ/√(σ²+ε)), so a forward is convolutions, ReLUs and pools
//! only; tensors live on the plain (non-autodiff) device, so no graph is recorded.

use crate::data::{normalise_into, resize_rgb};
use crate::error::TrainerError;
use crate::model::{BnHost, ModelKind, Regressor, Resnet18, SmallCnn, bn_host, host};
use crate::training::{BEST_FILE, CONFIG_FILE, RunConfig, load_model, read_json};
use burn::nn::BatchNorm;
use burn::nn::conv::Conv2d;
use burn::tensor::activation::relu;
use burn::tensor::module::{adaptive_avg_pool2d, conv2d, max_pool2d};
use burn::tensor::ops::{ConvOptions, MaxPoolOptions};
use burn::tensor::{Device, Tensor, TensorData};
use std::path::Path;

/// A convolution with its BatchNorm folded in (bias always present).
#[derive(Debug, Clone)]
pub struct FoldedConv {
    pub weight: Tensor<4>,
    pub bias: Tensor<1>,
    pub stride: usize,
    pub padding: usize,
}

/// Fold BN (γ, β, μ, σ², ε) into a bias-free conv `w`: per output channel o,
/// w'[o] = w[o]·s_o and b'[o] = β_o − μ_o·s_o with s_o = γ_o/√(σ²_o + ε).
pub fn fold_host(w: &[f32], c_out: usize, b: &BnHost) -> (Vec<f32>, Vec<f32>) {
    let per = w.len() / c_out;
    let mut wf = w.to_vec();
    let mut bias = vec![0f32; c_out];
    for o in 0..c_out {
        let s = f64::from(b.gamma[o]) / (f64::from(b.var[o]) + b.eps).sqrt();
        for v in &mut wf[o * per..(o + 1) * per] {
            *v = (f64::from(*v) * s) as f32;
        }
        bias[o] = (f64::from(b.beta[o]) - f64::from(b.mean[o]) * s) as f32;
    }
    (wf, bias)
}

impl FoldedConv {
    pub fn new(conv: &Conv2d, bn: &BatchNorm, device: &Device) -> Self {
        let dims = conv.weight.dims();
        let mut w = host(&conv.weight.val());
        if let Some(b) = &conv.bias {
            // A conv with its own bias: fold it into β first (β' = β + b·s is done below by
            // shifting the mean: μ' = μ − b).
            let bias = host(&b.val());
            let mut bh = bn_host(bn);
            for (m, b) in bh.mean.iter_mut().zip(bias) {
                *m -= b;
            }
            let (wf, bf) = fold_host(&w, dims[0], &bh);
            return Self::from_host(wf, bf, dims, conv, device);
        }
        let (wf, bf) = fold_host(&w, dims[0], &bn_host(bn));
        w.clear();
        Self::from_host(wf, bf, dims, conv, device)
    }

    fn from_host(w: Vec<f32>, b: Vec<f32>, dims: [usize; 4], conv: &Conv2d, device: &Device) -> Self {
        let padding = match conv.padding {
            burn::nn::PaddingConfig2d::Explicit(p, ..) => p,
            _ => 0,
        };
        FoldedConv {
            weight: Tensor::from_data(TensorData::new(w, dims), device),
            bias: Tensor::from_data(TensorData::new(b, [dims[0]]), device),
            stride: conv.stride[0],
            padding,
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let o = ConvOptions::new([self.stride; 2], [self.padding; 2], [1, 1], 1);
        conv2d(x, self.weight.clone(), Some(self.bias.clone()), o)
    }
}

#[derive(Debug, Clone)]
struct FoldedBlock {
    conv1: FoldedConv,
    conv2: FoldedConv,
    downsample: Option<FoldedConv>,
}

/// The linear head (weight `[d_in, d_out]`, burn's layout).
#[derive(Debug, Clone)]
struct Head {
    weight: Tensor<2>,
    bias: Tensor<1>,
}

impl Head {
    fn new(l: &burn::nn::Linear, device: &Device) -> Self {
        let w = l.weight.val().to_device(device);
        let b = match &l.bias {
            Some(b) => b.val().to_device(device),
            None => Tensor::zeros([w.dims()[1]], device),
        };
        Head { weight: w, bias: b }
    }
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        x.matmul(self.weight.clone()) + self.bias.clone().unsqueeze::<2>()
    }
}

#[derive(Debug, Clone)]
enum Net {
    Resnet18 { stem: FoldedConv, blocks: Vec<FoldedBlock>, fc: Head },
    Small { stages: Vec<FoldedConv>, grid: usize, fc: Head },
}

/// A network ready for inference: BN folded, no autodiff.
#[derive(Debug, Clone)]
pub struct FoldedNet(Net);

impl FoldedNet {
    /// Fold a trained model (any device) onto `device`.
    pub fn fold(model: &Regressor, device: &Device) -> Self {
        match model {
            Regressor::Resnet18(m) => Self::fold_resnet(m, device),
            Regressor::Small(m) => Self::fold_small(m, device),
        }
    }

    fn fold_resnet(m: &Resnet18, device: &Device) -> Self {
        let blocks = m
            .layers()
            .into_iter()
            .flatten()
            .map(|b| FoldedBlock {
                conv1: FoldedConv::new(&b.conv1, &b.bn1, device),
                conv2: FoldedConv::new(&b.conv2, &b.bn2, device),
                downsample: b.downsample.as_ref().map(|d| FoldedConv::new(&d.conv, &d.bn, device)),
            })
            .collect();
        FoldedNet(Net::Resnet18 {
            stem: FoldedConv::new(&m.conv1, &m.bn1, device),
            blocks,
            fc: Head::new(&m.fc, device),
        })
    }

    fn fold_small(m: &SmallCnn, device: &Device) -> Self {
        FoldedNet(Net::Small {
            stages: m.stages.iter().map(|s| FoldedConv::new(&s.conv, &s.bn, device)).collect(),
            grid: crate::model::SMALL_GRID,
            fc: Head::new(&m.fc, device),
        })
    }

    /// `[B, 3, S, S]` normalised images → `[B, 1]` ω.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        match &self.0 {
            Net::Resnet18 { stem, blocks, fc } => {
                let x = relu(stem.forward(x));
                let mut x = max_pool2d(x, MaxPoolOptions::new([3, 3]).with_stride([2, 2]).with_padding([1, 1]));
                for b in blocks {
                    let identity = match &b.downsample {
                        Some(d) => d.forward(x.clone()),
                        None => x.clone(),
                    };
                    let y = relu(b.conv1.forward(x));
                    x = relu(b.conv2.forward(y) + identity);
                }
                let x: Tensor<2> = adaptive_avg_pool2d(x, [1, 1]).flatten(1, 3);
                fc.forward(x)
            }
            Net::Small { stages, grid, fc } => {
                let mut x = x;
                for s in stages {
                    x = relu(s.forward(x));
                }
                let x: Tensor<2> = adaptive_avg_pool2d(x, [*grid, *grid]).flatten(1, 3);
                fc.forward(x)
            }
        }
    }
}

/// A trained run, loaded for inference (what `corridor predict`, eval and drive use).
#[derive(Debug, Clone)]
pub struct Predictor {
    net: FoldedNet,
    device: Device,
    input_size: u32,
    kind: ModelKind,
    /// Images per forward pass (memory stays bounded whatever the caller passes).
    pub batch: usize,
}

impl Predictor {
    /// Load `RUN/best.bpk` with the settings of `RUN/config.json`, on the CPU.
    pub fn load(run_dir: &Path) -> Result<Predictor, TrainerError> {
        let cfg: RunConfig = read_json(&run_dir.join(CONFIG_FILE))?;
        let device = Device::flex();
        let best = run_dir.join(BEST_FILE);
        if !best.is_file() {
            return Err(TrainerError::file(&best, "missing: the run has not finished an epoch"));
        }
        let model = load_model(&best, cfg.train.model, &device)?;
        Ok(Self::from_model(&model, cfg.train.input_size, device))
    }

    /// Wrap an in-memory model (random weights for benchmarks, or a just-trained one).
    pub fn from_model(model: &Regressor, input_size: u32, device: Device) -> Predictor {
        Predictor { net: FoldedNet::fold(model, &device), device, input_size, kind: model.kind(), batch: 8 }
    }

    pub fn input_size(&self) -> u32 {
        self.input_size
    }
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// ω (clockwise-positive, rad/s) for each image, in order; any sizes, any count.
    pub fn predict(&self, images: &[image::RgbImage]) -> Result<Vec<f64>, TrainerError> {
        let size = self.input_size as usize;
        let per = 3 * size * size;
        let mut out = Vec::with_capacity(images.len());
        let mut buf = Vec::new();
        for chunk in images.chunks(self.batch.max(1)) {
            buf.clear();
            buf.resize(chunk.len() * per, 0f32);
            for (img, dst) in chunk.iter().zip(buf.chunks_exact_mut(per)) {
                if img.width() == 0 || img.height() == 0 {
                    return Err(TrainerError::Config("cannot predict on an empty (0-pixel) image".into()));
                }
                normalise_into(&resize_rgb(img, self.input_size), size, dst);
            }
            let x = Tensor::<4>::from_data(TensorData::new(buf.clone(), [chunk.len(), 3, size, size]), &self.device);
            out.extend(host(&self.net.forward(x)).into_iter().map(f64::from));
        }
        Ok(out)
    }

    /// ω for already-normalised `[B, 3, S, S]` data (benchmarks; skips resizing).
    pub fn forward_normalised(&self, x: Tensor<4>) -> Vec<f32> {
        host(&self.net.forward(x))
    }

    pub fn device(&self) -> &Device {
        &self.device
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SmallCnn;
    use burn::module::Module;

    #[test]
    fn folding_matches_conv_then_batchnorm() {
        // Give the BNs non-trivial statistics by one training-mode forward, then compare the
        // unfolded model in inference mode against the folded network.
        let d = Device::flex();
        let ad = d.clone().autodiff();
        let m = SmallCnn::new(11, &ad);
        let x = Tensor::<4>::random([4, 3, 32, 32], burn::tensor::Distribution::Normal(0.5, 2.0), &ad);
        let _ = m.forward(x);
        let m = Regressor::Small(m).valid();
        let x = Tensor::<4>::random([3, 3, 32, 32], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
        let a = host(&m.forward(x.clone()));
        let b = host(&FoldedNet::fold(&m, &d).forward(x));
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() < 1e-4 * (1.0 + p.abs()), "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn fold_by_hand() {
        // One channel: w = [2], γ = 3, β = 1, μ = 0.5, σ² = 3.99, ε = 0.01 → s = 3/2 = 1.5,
        // w' = 3, b' = 1 − 0.75 = 0.25.
        let b = BnHost { gamma: vec![3.0], beta: vec![1.0], mean: vec![0.5], var: vec![3.99], eps: 0.01 };
        let (w, bias) = fold_host(&[2.0], 1, &b);
        assert!((w[0] - 3.0).abs() < 1e-6 && (bias[0] - 0.25).abs() < 1e-6);
    }
}
