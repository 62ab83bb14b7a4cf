//! Inference: a trained run → ω per image. BatchNorm is folded into the convolution before it
//! (w' = w·γ/√(σ²+ε), b' = β − μ·γ/√(σ²+ε)), so a forward is convolutions, ReLUs and pools
//! only; tensors live on the plain (non-autodiff) device, so no graph is recorded.

pub use crate::attention::Attention;
use crate::data::{IMAGENET_MEAN, IMAGENET_STD, resize_rgb};
use crate::engine::{self, Act};
use crate::error::TrainerError;
use crate::model::{BnHost, HEATMAP_SCORED, ModelKind, Regressor, Resnet18, SmallCnn, bn_host, host};
use crate::training::{BEST_FILE, CONFIG_FILE, RunConfig, load_model};
use burn::nn::BatchNorm;
use burn::nn::conv::Conv2d;
use burn::tensor::activation::relu;
use burn::tensor::module::{adaptive_avg_pool2d, conv2d, max_pool2d};
use burn::tensor::ops::{ConvOptions, MaxPoolOptions};
use burn::tensor::{Device, Tensor, TensorData};
use rayon::prelude::*;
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

/// A conv + BN pair folded on the host: weights `[c_out, c_in, k, k]`, bias, geometry.
struct Folded {
    w: Vec<f32>,
    b: Vec<f32>,
    dims: [usize; 4],
    stride: usize,
    padding: usize,
}

fn fold(conv: &Conv2d, bn: &BatchNorm) -> Folded {
    let dims = conv.weight.dims();
    let w = host(&conv.weight.val());
    let mut bh = bn_host(bn);
    if let Some(b) = &conv.bias {
        // A conv with its own bias b: BN(conv + b) is BN with its mean shifted to μ − b.
        for (m, b) in bh.mean.iter_mut().zip(host(&b.val())) {
            *m -= b;
        }
    }
    let (w, b) = fold_host(&w, dims[0], &bh);
    let padding = match conv.padding {
        burn::nn::PaddingConfig2d::Explicit(p, ..) => p,
        _ => 0,
    };
    Folded { w, b, dims, stride: conv.stride[0], padding }
}

impl Folded {
    fn engine(self) -> engine::Conv {
        let [o, i, k, _] = self.dims;
        engine::Conv::new(&self.w, self.b, o, i, k, self.stride, self.padding)
    }
}

impl FoldedConv {
    pub fn new(conv: &Conv2d, bn: &BatchNorm, device: &Device) -> Self {
        let f = fold(conv, bn);
        FoldedConv {
            weight: Tensor::from_data(TensorData::new(f.w, f.dims), device),
            bias: Tensor::from_data(TensorData::new(f.b, [f.dims[0]]), device),
            stride: f.stride,
            padding: f.padding,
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

// One value per loaded network: the variants' size difference costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Net {
    Resnet18 {
        stem: FoldedConv,
        blocks: Vec<FoldedBlock>,
        fc: Head,
    },
    Small {
        stages: Vec<FoldedConv>,
        grid: usize,
        fc: Head,
    },
    /// Not folded on burn's side: the module itself (the engine below is the fast path).
    Heatmap(Box<crate::model::HeatmapCnn>),
}

/// A network ready for inference: BN folded, no autodiff.
#[derive(Debug, Clone)]
pub struct FoldedNet(Net);

impl FoldedNet {
    /// Fold a trained model (any device) onto `device`.
    pub fn fold(model: &Regressor, device: &Device) -> Self {
        match model {
            Regressor::Resnet18(m) => Self::fold_resnet(m, device),
            Regressor::Small(m) | Regressor::Medium(m) => Self::fold_small(m, device),
            Regressor::Heatmap(m) => {
                FoldedNet(Net::Heatmap(Box::new(burn::module::Module::to_device(m.clone(), device))))
            }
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
            Net::Heatmap(m) => m.forward(x),
        }
    }
}

/// A BasicBlock on the engine: conv1 (+ReLU), conv2 + shortcut (+ReLU), optional projection.
#[derive(Debug, Clone)]
struct EngineBlock {
    conv1: engine::Conv,
    conv2: engine::Conv,
    downsample: Option<engine::Conv>,
}

/// The folded network on the CPU engine (NHWC, im2col + GEMM).
#[derive(Debug, Clone)]
enum CpuNet {
    Resnet18 {
        stem: engine::Conv,
        blocks: Vec<EngineBlock>,
        fc_w: Vec<f32>,
        fc_b: Vec<f32>,
    },
    Small {
        stages: Vec<engine::Conv>,
        grid: usize,
        fc_w: Vec<f32>,
        fc_b: Vec<f32>,
    },
    /// [`crate::model::HeatmapCnn`]: folded stages, the 1×1 cell scores (bias, no BN).
    Heatmap {
        stages: Vec<engine::Conv>,
        score: Vec<engine::Conv>,
        /// [`crate::model::HeatmapContext`]'s two convolutions (the first with ReLU).
        context: Option<[engine::Conv; 2]>,
        fc_w: Vec<f32>,
        fc_b: Vec<f32>,
    },
}

/// A convolution with bias and no batch norm, on the engine (stride 1, "same" padding).
fn bias_conv(c: &Conv2d) -> engine::Conv {
    let [o, i, k, _] = c.weight.dims();
    let b = c.bias.as_ref().map(|b| host(&b.val())).unwrap_or_else(|| vec![0.0; o]);
    engine::Conv::new(&host(&c.weight.val()), b, o, i, k, 1, k / 2)
}

fn head_host(l: &burn::nn::Linear) -> (Vec<f32>, Vec<f32>) {
    let w = host(&l.weight.val());
    let b = match &l.bias {
        Some(b) => host(&b.val()),
        None => vec![0.0; l.weight.dims()[1]],
    };
    (w, b)
}

impl CpuNet {
    fn new(model: &Regressor) -> Self {
        match model {
            Regressor::Resnet18(m) => {
                let blocks = m
                    .layers()
                    .into_iter()
                    .flatten()
                    .map(|b| EngineBlock {
                        conv1: fold(&b.conv1, &b.bn1).engine(),
                        conv2: fold(&b.conv2, &b.bn2).engine(),
                        downsample: b.downsample.as_ref().map(|d| fold(&d.conv, &d.bn).engine()),
                    })
                    .collect();
                let (fc_w, fc_b) = head_host(&m.fc);
                CpuNet::Resnet18 { stem: fold(&m.conv1, &m.bn1).engine(), blocks, fc_w, fc_b }
            }
            Regressor::Small(m) | Regressor::Medium(m) => {
                let (fc_w, fc_b) = head_host(&m.fc);
                CpuNet::Small {
                    stages: m.stages.iter().map(|s| fold(&s.conv, &s.bn).engine()).collect(),
                    grid: crate::model::SMALL_GRID,
                    fc_w,
                    fc_b,
                }
            }
            Regressor::Heatmap(m) => {
                let (fc_w, fc_b) = head_host(&m.fc);
                CpuNet::Heatmap {
                    stages: m.stages.iter().map(|s| fold(&s.conv, &s.bn).engine()).collect(),
                    score: m.score.iter().map(bias_conv).collect(),
                    context: m.context.as_ref().map(|c| [bias_conv(&c.conv), bias_conv(&c.score)]),
                    fc_w,
                    fc_b,
                }
            }
        }
    }

    fn forward(&self, x: Act, col: &mut Vec<f32>) -> Vec<f32> {
        self.forward_seeing(x, col).0
    }

    /// ω, and for the heatmap networks where each image's answer was read from
    /// ([`Attention`]; empty for the others).
    fn forward_seeing(&self, x: Act, col: &mut Vec<f32>) -> (Vec<f32>, Vec<Attention>) {
        let n = x.n;
        let omega = match self {
            CpuNet::Resnet18 { stem, blocks, fc_w, fc_b } => {
                let mut x = engine::max_pool_3x3_s2(&stem.forward(&x, None, true, col));
                for b in blocks {
                    let shortcut = b.downsample.as_ref().map(|d| d.forward(&x, None, false, col));
                    let y = b.conv1.forward(&x, None, true, col);
                    x = b.conv2.forward(&y, Some(shortcut.as_ref().unwrap_or(&x)), true, col);
                }
                engine::linear(&engine::adaptive_avg_pool_flat(&x, 1), n, fc_w, fc_b)
            }
            CpuNet::Small { stages, grid, fc_w, fc_b } => {
                let mut x = x;
                for s in stages {
                    x = s.forward(&x, None, true, col);
                }
                engine::linear(&engine::adaptive_avg_pool_flat(&x, *grid), n, fc_w, fc_b)
            }
            CpuNet::Heatmap { stages, score, context, fc_w, fc_b } => {
                let first = stages.len() - HEATMAP_SCORED;
                let mut x = x;
                // Logits on stage `first`'s grid; coarser stages' scores repeated k×k (nearest).
                let (mut logits, mut gh, mut gw) = (Vec::new(), 0, 0);
                for (i, s) in stages.iter().enumerate() {
                    x = s.forward(&x, None, true, col);
                    if i < first {
                        continue;
                    }
                    let sc = score[i - first].forward(&x, None, false, col);
                    if logits.is_empty() {
                        (gh, gw) = (sc.h, sc.w);
                        logits = vec![0f32; n * gh * gw];
                    }
                    add_repeated(&mut logits, gh, gw, &sc, 1 << (i - first));
                }
                if let Some([conv, sc]) = context {
                    let c = sc.forward(&conv.forward(&x, None, true, col), None, false, col);
                    add_repeated(&mut logits, gh, gw, &c, 1 << (HEATMAP_SCORED - 1));
                }
                let pooled = engine::adaptive_avg_pool_flat(&x, 1);
                let mut feats = Vec::with_capacity(n * (3 + x.c));
                let mut seen = Vec::with_capacity(n);
                for (b, l) in logits.chunks_exact(gh * gw).enumerate() {
                    // The softmax (shifted by the largest logit) and its soft-argmax.
                    let max = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    let e: Vec<f64> = l.iter().map(|v| f64::from(v - max).exp()).collect();
                    let a = Attention::from_weights(gw, gh, &e);
                    let [xh, yh] = a.peak;
                    feats.extend([xh as f32, yh as f32, (xh * xh * xh) as f32]);
                    feats.extend_from_slice(&pooled[b * x.c..(b + 1) * x.c]);
                    seen.push(a);
                }
                return (engine::linear(&feats, n, fc_w, fc_b), seen);
            }
        };
        (omega, Vec::new())
    }
}

/// `logits` (n × gh × gw) += one-channel `sc`, each of its cells repeated k×k (nearest).
fn add_repeated(logits: &mut [f32], gh: usize, gw: usize, sc: &Act, k: usize) {
    for (j, l) in logits.iter_mut().enumerate() {
        let (b, r, q) = (j / (gh * gw), (j / gw) % gh, j % gw);
        *l += sc.data[(b * sc.h + r / k) * sc.w + q / k];
    }
}

/// Normalise one RGB8 image into NHWC floats (ImageNet mean/std, the engine's layout).
fn normalise_nhwc(pixels: &[u8], out: &mut [f32]) {
    for (px, dst) in pixels.chunks_exact(3).zip(out.chunks_exact_mut(3)) {
        for c in 0..3 {
            dst[c] = (f32::from(px[c]) / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        }
    }
}

/// A trained run, loaded for inference (what `corridor predict`, eval and drive use).
#[derive(Debug)]
pub struct Predictor {
    net: CpuNet,
    /// The sizes images are resized to, each answer averaged (a scale ensemble); the
    /// `trained_size` unless the run (config.json's `predict_input_size`) or the caller
    /// ([`Self::at_input_sizes`]) chose others. Never empty.
    sizes: Vec<u32>,
    trained_size: u32,
    kind: ModelKind,
    /// The im2col scratch buffer, reused across layers and calls.
    col: std::sync::Mutex<Vec<f32>>,
    /// Images per forward pass (memory stays bounded whatever the caller passes).
    pub batch: usize,
    /// Answer (ω(x) − ω(mirror x)) / 2: for a run trained with `--hflip`, which taught it that a
    /// mirrored corridor turns the other way, this makes the answer exactly mirror-symmetric and
    /// averages two looks (on held-out renders: R² 0.758 → 0.817, turn direction 92.9 → 96.5 %,
    /// models/synth/README.md). Twice the work. On by default for such runs ([`Self::load`]).
    pub mirror_average: bool,
    /// CLAHE of each image's lightness before it is resized (config.json's `predict_clahe`,
    /// [`crate::contrast`]); `None` for none.
    pub clahe: Option<crate::contrast::Clahe>,
}

impl Clone for Predictor {
    /// A copy with its own scratch buffer (so clones can run on different threads at once).
    fn clone(&self) -> Self {
        Predictor {
            net: self.net.clone(),
            sizes: self.sizes.clone(),
            trained_size: self.trained_size,
            kind: self.kind,
            col: std::sync::Mutex::new(Vec::new()),
            batch: self.batch,
            mirror_average: self.mirror_average,
            clahe: self.clahe,
        }
    }
}

impl Predictor {
    /// Load `RUN/best.bpk` with the settings of `RUN/config.json`, on the CPU.
    pub fn load(run_dir: &Path) -> Result<Predictor, TrainerError> {
        crate::training::check_run_folder(run_dir)?;
        let cfg = RunConfig::read(&run_dir.join(CONFIG_FILE))?;
        let best = run_dir.join(BEST_FILE);
        if !best.is_file() {
            return Err(TrainerError::file(&best, "missing: the run has not finished an epoch"));
        }
        let model = load_model(&best, cfg.train.hyper.model, &Device::flex())?;
        // RunConfig::read has checked that the model answers at each predict_input_size.
        let mut p = Self::from_model(&model, cfg.train.hyper.input_size);
        if let Some(sizes) = &cfg.predict_input_size {
            p.sizes = sizes.sizes().to_vec();
        }
        p.mirror_average = cfg.train.hyper.augment.hflip;
        p.clahe = cfg.predict_clahe;
        Ok(p)
    }

    /// Answer the mean of the answers at each of `sizes` instead (`corridor predict --input-size
    /// 192`, or `160,192,224`): the heatmap CNN at any multiple of 32, the other models at their
    /// training size only.
    pub fn at_input_sizes(mut self, sizes: &[u32]) -> Result<Predictor, TrainerError> {
        crate::training::predict_sizes_fit(self.kind, self.trained_size, sizes)
            .map_err(|m| TrainerError::Config(format!("--input-size {m}")))?;
        self.sizes = sizes.to_vec();
        Ok(self)
    }

    /// Wrap an in-memory model (random weights for benchmarks, or a just-trained one).
    pub fn from_model(model: &Regressor, input_size: u32) -> Predictor {
        Predictor {
            net: CpuNet::new(model),
            sizes: vec![input_size],
            trained_size: input_size,
            kind: model.kind(),
            col: std::sync::Mutex::new(Vec::new()),
            batch: 8,
            mirror_average: false,
            clahe: None,
        }
    }

    pub fn input_sizes(&self) -> &[u32] {
        &self.sizes
    }
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// ω (clockwise-positive, rad/s) for each image, in order; any sizes, any count.
    pub fn predict(&self, images: &[image::RgbImage]) -> Result<Vec<f64>, TrainerError> {
        self.predict_seeing(images).map(|(omega, _)| omega)
    }

    /// [`Self::predict`]'s ω, and for a heatmap run where each answer was read from (empty for
    /// the other models): the grid at the first of `input_sizes()`, the peak averaged over all
    /// of them, both mirror-averaged when ω is ([`Attention`]).
    pub fn predict_seeing(&self, images: &[image::RgbImage]) -> Result<(Vec<f64>, Vec<Attention>), TrainerError> {
        if images.iter().any(|img| img.width() == 0 || img.height() == 0) {
            return Err(TrainerError::Config("cannot predict on an empty (0-pixel) image".into()));
        }
        let mut out = Vec::with_capacity(images.len());
        let mut seen = Vec::new();
        for chunk in images.chunks(self.batch.max(1)) {
            // The mean over the sizes, summed in their order (the same bits whatever the threads).
            // From −0.0, the identity of IEEE addition, and ÷ 1 is exact: one size gives its
            // answers bit for bit.
            let mut sum = vec![-0.0f64; chunk.len()];
            let equalized: Option<Vec<image::RgbImage>> =
                self.clahe.map(|c| chunk.par_iter().map(|img| c.apply(img)).collect());
            let chunk = equalized.as_deref().unwrap_or(chunk);
            let mut first: Vec<Attention> = Vec::new();
            let mut peaks = vec![[-0.0f64; 2]; chunk.len()];
            for &size in &self.sizes {
                let resized: Vec<Vec<u8>> = chunk.par_iter().map(|img| resize_rgb(img, size)).collect();
                let refs: Vec<&[u8]> = resized.iter().map(|v| v.as_slice()).collect();
                let (omega, attention) = self.predict_at(size, &refs);
                for (s, w) in sum.iter_mut().zip(omega) {
                    *s += w;
                }
                for (p, a) in peaks.iter_mut().zip(&attention) {
                    p[0] += a.peak[0];
                    p[1] += a.peak[1];
                }
                if first.is_empty() {
                    first = attention;
                }
            }
            let n = self.sizes.len() as f64;
            out.extend(sum.into_iter().map(|s| s / n));
            seen.extend(first.into_iter().zip(peaks).map(|(a, p)| Attention { peak: [p[0] / n, p[1] / n], ..a }));
        }
        Ok((out, seen))
    }

    /// ω for images already resized to the first of `input_sizes()`, squared, RGB8 (the
    /// trainer's cached samples; a predictor with several sizes answers these at its first).
    pub fn predict_resized(&self, pixels: &[&[u8]]) -> Vec<f64> {
        self.predict_at(self.sizes[0], pixels).0
    }

    /// ω and attention (heatmap runs) for images already resized to `size²` RGB8.
    fn predict_at(&self, size: u32, pixels: &[&[u8]]) -> (Vec<f64>, Vec<Attention>) {
        let size = size as usize;
        let per = 3 * size * size;
        let mut out = Vec::with_capacity(pixels.len());
        let mut seen = Vec::new();
        let mut col = self.col.lock().unwrap_or_else(|e| e.into_inner());
        for chunk in pixels.chunks(self.batch.max(1)) {
            let mut data = vec![0f32; chunk.len() * per];
            data.par_chunks_mut(per).zip(chunk.par_iter()).for_each(|(dst, px)| normalise_nhwc(px, dst));
            let n = chunk.len();
            let mirrored = self.mirror_average.then(|| {
                let mut m = data.clone();
                crate::data::mirror_rows(&mut m, size, 3);
                m
            });
            let (omega, attention) = self.net.forward_seeing(Act { data, n, h: size, w: size, c: 3 }, &mut col);
            match mirrored {
                Some(m) => {
                    let (back, back_seen) =
                        self.net.forward_seeing(Act { data: m, n, h: size, w: size, c: 3 }, &mut col);
                    out.extend(omega.iter().zip(&back).map(|(a, b)| (f64::from(*a) - f64::from(*b)) / 2.0));
                    seen.extend(attention.iter().zip(&back_seen).map(|(a, b)| a.mean_with_mirror_of(b)));
                }
                None => {
                    out.extend(omega.into_iter().map(f64::from));
                    seen.extend(attention);
                }
            }
        }
        (out, seen)
    }

    /// ω for already-normalised NHWC data (benchmarks; skips resizing).
    pub fn forward_nhwc(&self, x: Act) -> Vec<f32> {
        let mut col = self.col.lock().unwrap_or_else(|e| e.into_inner());
        self.net.forward(x, &mut col)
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

    /// Random BN statistics so folding has something to fold.
    fn trained_like(kind: ModelKind, size: usize) -> Regressor {
        let ad = Device::flex().autodiff();
        let m = Regressor::new(kind, 5, &ad);
        let x = Tensor::<4>::random([2, 3, size, size], burn::tensor::Distribution::Normal(0.3, 1.5), &ad);
        let _ = m.forward(x);
        m.valid()
    }

    #[test]
    fn mirror_averaging_is_exactly_antisymmetric_and_the_mean_of_two_looks() {
        let m = trained_like(ModelKind::Small, 24);
        let plain = Predictor::from_model(&m, 24);
        let tta = Predictor { mirror_average: true, ..plain.clone() };
        let img =
            image::RgbImage::from_fn(24, 24, |x, y| image::Rgb([(x * 10) as u8, (y * 7) as u8, ((x * y) % 251) as u8]));
        let flipped = image::imageops::flip_horizontal(&img);
        let (a, b) = (
            plain.predict(std::slice::from_ref(&img)).unwrap()[0],
            plain.predict(std::slice::from_ref(&flipped)).unwrap()[0],
        );
        assert!((a + b).abs() > 1e-4, "a random model is not mirror-symmetric already: {a} {b}");
        let t = tta.predict(&[img, flipped]).unwrap();
        assert!((t[0] - (a - b) / 2.0).abs() < 1e-5, "{t:?} vs ({a} − {b}) / 2");
        assert_eq!(t[0], -t[1], "mirrored image, negated ω");
    }

    #[test]
    fn engine_matches_the_unfolded_burn_model() {
        for (kind, size) in [
            (ModelKind::Small, 40),
            (ModelKind::Medium, 64),
            (ModelKind::Heatmap, 64),
            (ModelKind::HeatmapContext, 96),
            (ModelKind::Resnet18, 64),
        ] {
            let m = trained_like(kind, size);
            let d = Device::flex();
            let x = Tensor::<4>::random([2, 3, size, size], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
            let reference = host(&m.forward(x.clone()));
            let nhwc = host(&x.permute([0, 2, 3, 1]));
            let p = Predictor::from_model(&m, size as u32);
            let ours = p.forward_nhwc(Act { data: nhwc, n: 2, h: size, w: size, c: 3 });
            for (a, b) in reference.iter().zip(&ours) {
                assert!((a - b).abs() < 1e-3 * (1.0 + a.abs()), "{kind:?}: {reference:?} vs {ours:?}");
            }
        }
    }

    /// The context branch live (its last layer random, not the zero it starts at): the engine
    /// adds its score onto the grid as burn does, and it changes the answer.
    #[test]
    fn engine_matches_burn_with_the_context_branch_live() {
        let Regressor::Heatmap(mut m) = trained_like(ModelKind::HeatmapContext, 128) else { unreachable!() };
        let d = Device::flex();
        let silent = Predictor::from_model(&Regressor::Heatmap(m.clone()), 128);
        let c = m.context.as_mut().unwrap();
        c.score.weight = burn::module::Param::from_tensor(Tensor::random(
            [1, crate::model::CONTEXT_WIDTH, 3, 3],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &d,
        ));
        let x = Tensor::<4>::random([2, 3, 128, 128], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
        let reference = host(&m.forward(x.clone()));
        let nhwc = || Act { data: host(&x.clone().permute([0, 2, 3, 1])), n: 2, h: 128, w: 128, c: 3 };
        let ours = Predictor::from_model(&Regressor::Heatmap(m), 128).forward_nhwc(nhwc());
        for (a, b) in reference.iter().zip(&ours) {
            assert!((a - b).abs() < 1e-3 * (1.0 + a.abs()), "{reference:?} vs {ours:?}");
        }
        let before = silent.forward_nhwc(nhwc());
        assert!(before.iter().zip(&ours).all(|(a, b)| (a - b).abs() > 1e-4), "{before:?} vs {ours:?}");
    }

    /// The attention the engine reports is burn's: the softmax of the unfolded model's cell
    /// logits, and their soft-argmax, for both heatmap networks (context branch live).
    #[test]
    fn attention_is_the_softmax_and_soft_argmax_of_burns_logits() {
        for kind in [ModelKind::Heatmap, ModelKind::HeatmapContext] {
            let Regressor::Heatmap(mut m) = trained_like(kind, 96) else { unreachable!() };
            let d = Device::flex();
            // Cell scores far from their small start, so the heat has peaks to get right.
            for sc in m.score.iter_mut() {
                let dims = sc.weight.dims();
                sc.weight = burn::module::Param::from_tensor(Tensor::random(
                    dims,
                    burn::tensor::Distribution::Normal(0.0, 1.0),
                    &d,
                ));
            }
            if let Some(c) = m.context.as_mut() {
                c.score.weight = burn::module::Param::from_tensor(Tensor::random(
                    [1, crate::model::CONTEXT_WIDTH, 3, 3],
                    burn::tensor::Distribution::Normal(0.0, 1.0),
                    &d,
                ));
            }
            let x = Tensor::<4>::random([2, 3, 96, 96], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
            let (logits, _) = m.logits(x.clone());
            let probs = host(&burn::tensor::activation::softmax(logits.clone().reshape([2, 144]), 1));
            let xy = host(&crate::model::soft_argmax(logits));
            let nhwc = Act { data: host(&x.permute([0, 2, 3, 1])), n: 2, h: 96, w: 96, c: 3 };
            let p = Predictor::from_model(&Regressor::Heatmap(m), 96);
            let (_, seen) = p.net.forward_seeing(nhwc, &mut Vec::new());
            assert_eq!(seen.len(), 2);
            for (b, a) in seen.iter().enumerate() {
                assert_eq!((a.grid_w, a.grid_h), (12, 12));
                for (got, want) in a.weights.iter().zip(&probs[b * 144..(b + 1) * 144]) {
                    assert!((got - want).abs() < 1e-5, "{kind:?}: {got} vs {want}");
                }
                for k in 0..2 {
                    assert!((a.peak[k] - f64::from(xy[2 * b + k])).abs() < 1e-4, "{kind:?}: {:?} vs {xy:?}", a.peak);
                }
            }
            let spread = seen[0].weights.iter().copied().fold(0f32, f32::max);
            assert!(spread > 3.0 / 144.0, "{kind:?}: the heat is not flat ({spread})");
        }
    }

    /// With mirror averaging, a mirrored image gets exactly the mirrored attention (and ω);
    /// over several sizes the grid is the first size's and the peak the mean of each size's.
    #[test]
    fn seeing_mirrors_exactly_and_keeps_the_first_sizes_grid() {
        let m = trained_like(ModelKind::Heatmap, 64);
        let plain = Predictor::from_model(&m, 64);
        let img =
            image::RgbImage::from_fn(80, 60, |x, y| image::Rgb([(x * 3) as u8, (y * 4) as u8, ((x * y) % 251) as u8]));
        let flipped = image::imageops::flip_horizontal(&img);
        let both = [img.clone(), flipped];
        let (_, seen) = plain.predict_seeing(&both).unwrap();
        assert_eq!((seen.len(), seen[0].grid_w, seen[0].grid_h), (2, 8, 8));
        assert_ne!(seen[0].peak[0], -seen[1].peak[0], "without the mirror average, no exact symmetry");
        let tta = Predictor { mirror_average: true, ..plain.clone() };
        let (omega, seen) = tta.predict_seeing(&both).unwrap();
        assert_eq!(omega[0], -omega[1]);
        assert_eq!(seen[0].peak[0], -seen[1].peak[0]);
        assert_eq!(seen[0].peak[1], seen[1].peak[1]);
        assert_eq!(seen[1].weights, seen[1].mean_with_mirror_of(&seen[0]).weights);
        // Two sizes: the grid is the first size's, the peak the mean of each size's own.
        let at =
            |s: u32| plain.clone().at_input_sizes(&[s]).unwrap().predict_seeing(std::slice::from_ref(&img)).unwrap().1;
        let (a, b) = (at(64), at(96));
        let two =
            plain.clone().at_input_sizes(&[64, 96]).unwrap().predict_seeing(std::slice::from_ref(&img)).unwrap().1;
        assert_eq!(two[0].weights, a[0].weights);
        for k in 0..2 {
            assert!((two[0].peak[k] - (a[0].peak[k] + b[0].peak[k]) / 2.0).abs() < 1e-12);
        }
        // The small CNN has no heatmap: nothing to report.
        let small = Predictor::from_model(&trained_like(ModelKind::Small, 24), 24);
        assert!(small.predict_seeing(std::slice::from_ref(&img)).unwrap().1.is_empty());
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
