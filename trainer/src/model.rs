//! The regressors: the paper's ResNet-18 (torchvision layout, last layer → one output) and a small
//! CNN for quick runs and tests. Both map a normalised `[B, 3, S, S]` batch to `[B, 1]` ω.
//!
//! Weights are initialised from a ChaCha8 stream seeded by (seed, parameter name) rather than
//! the backend's global RNG, so the same seed gives the same start at any thread count and no
//! matter which other tensors were drawn before (the trainer's "same seed ⇒ same weights").

use burn::module::{Module, ModuleMapper, Param, ParamId, ParameterValue, RunningState};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{AdaptiveAvgPool2d, AdaptiveAvgPool2dConfig, MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::{relu, softmax};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which network to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's ResNet-18 (BasicBlocks [2, 2, 2, 2], BatchNorm, fc → 1).
    Resnet18,
    /// Three conv–BN–ReLU stages and a 4×4 pooled head: fast, for tests and smoke runs.
    Small,
    /// Five conv–BN–ReLU stages (16–128 channels) and the same 4×4 head: a 63 px receptive field
    /// at 128 px, so each cell of the head sees a corridor's edges, not 15 px of texture; about
    /// 1.6× the small CNN's work. The bundled `models/synth` (issue 14).
    Medium,
    /// The medium trunk with a soft-argmax head ([`HeatmapCnn`]): it *places* the vanishing point
    /// on an S/8 grid and regresses ω from that place, instead of reading ω off a 4×4 grid.
    Heatmap,
    /// The heatmap CNN plus a whole-image context score ([`HeatmapContext`]): the cells that
    /// place a wide hall's VP see the converging edges at the image's sides.
    #[serde(rename = "heatmap-context")]
    HeatmapContext,
}

impl ModelKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Resnet18 => "resnet18",
            ModelKind::Small => "small",
            ModelKind::Medium => "medium",
            ModelKind::Heatmap => "heatmap",
            ModelKind::HeatmapContext => "heatmap-context",
        }
    }

    /// The soft-argmax networks: fully convolutional, so one set of weights answers at any
    /// multiple of 32 (`--init` across sizes, `predict_input_size`).
    pub fn is_heatmap(self) -> bool {
        matches!(self, ModelKind::Heatmap | ModelKind::HeatmapContext)
    }
}

/// A deterministic RNG for one named parameter: the seed picks the key, the name the stream.
pub(crate) fn param_rng(seed: u64, name: &str) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(fnv1a(name));
    rng
}

/// FNV-1a: stable across platforms and Rust versions (unlike `DefaultHasher`).
fn fnv1a(name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// A parameter id from the parameter's path. burn draws ids at random and every .bpk stores
/// them (the optimizer state is keyed by them), so two runs with the same inputs and seed wrote
/// best.bpk and the checkpoints with 8 differing bytes per tensor.
fn stable_id(path: &str) -> ParamId {
    ParamId::from(fnv1a(path))
}

/// Gives every parameter the [`stable_id`] of its path in the module tree (`Resnet18.layer1.0.
/// conv1.weight`). Batch norm's running statistics cannot be renamed by a mapper (burn keeps
/// their id); [`bn`] names them instead.
struct StableIds(Vec<String>);

impl StableIds {
    fn set<T: ParameterValue>(&self, mut param: Param<T>) -> Param<T> {
        param.id = stable_id(&self.0.join("."));
        param
    }
}

impl ModuleMapper for StableIds {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.0.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.0.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        self.set(param)
    }
    fn map_int<const D: usize>(&mut self, param: Param<Tensor<D, Int>>) -> Param<Tensor<D, Int>> {
        self.set(param)
    }
    fn map_bool<const D: usize>(&mut self, param: Param<Tensor<D, Bool>>) -> Param<Tensor<D, Bool>> {
        self.set(param)
    }
}

/// Standard normal by Box–Muller (rand 0.9 has no normal distribution without rand_distr).
fn normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[allow(clippy::too_many_arguments)] // the conv's seven hyper-parameters, named at each call
/// A bias-free convolution initialised like torchvision's ResNet: Kaiming normal, fan-out, ReLU
/// gain (std = √(2 / (c_out·k·k))).
fn conv(
    seed: u64,
    name: &str,
    c_in: usize,
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
    device: &Device,
) -> Conv2d {
    let mut c = Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .with_bias(false)
        .init(device);
    let std = (2.0 / (c_out * k * k) as f64).sqrt() as f32;
    let mut rng = param_rng(seed, name);
    let values: Vec<f32> = (0..c_out * c_in * k * k).map(|_| normal(&mut rng) * std).collect();
    c.weight = Param::from_tensor(Tensor::from_data(TensorData::new(values, [c_out, c_in, k, k]), device));
    c
}

/// BatchNorm with γ = 1, β = 0, running mean 0 and variance 1 (PyTorch's defaults: ε = 1e-5,
/// momentum 0.1).
/// A batch norm whose running statistics have the [`stable_id`]s of `name.running_mean` and
/// `name.running_var`.
fn bn(name: &str, channels: usize, device: &Device) -> BatchNorm {
    let mut b = BatchNormConfig::new(channels).init(device);
    let (mean, var) = (b.running_mean.value(), b.running_var.value());
    set_running(&mut b, name, mean, var);
    b
}

/// A linear layer initialised like PyTorch's `nn.Linear`: U(−1/√fan_in, 1/√fan_in) for both.
/// burn stores the weight as `[d_in, d_out]` (the transpose of PyTorch's).
fn linear(seed: u64, name: &str, d_in: usize, d_out: usize, device: &Device) -> Linear {
    let mut l = LinearConfig::new(d_in, d_out).init(device);
    let bound = 1.0 / (d_in as f32).sqrt();
    let mut rng = param_rng(seed, name);
    let w: Vec<f32> = (0..d_in * d_out).map(|_| rng.random_range(-bound..bound)).collect();
    let b: Vec<f32> = (0..d_out).map(|_| rng.random_range(-bound..bound)).collect();
    l.weight = Param::from_tensor(Tensor::from_data(TensorData::new(w, [d_in, d_out]), device));
    l.bias = Some(Param::from_tensor(Tensor::from_data(TensorData::new(b, [d_out]), device)));
    l
}

/// The 1×1 stride-2 projection of a block whose shape changes (torchvision's `downsample`).
#[derive(Module, Debug)]
pub struct Downsample {
    pub conv: Conv2d,
    pub bn: BatchNorm,
}

/// torchvision's `BasicBlock`: two 3×3 convolutions with BatchNorm and an identity (or
/// projected) shortcut.
#[derive(Module, Debug)]
pub struct BasicBlock {
    pub conv1: Conv2d,
    pub bn1: BatchNorm,
    pub conv2: Conv2d,
    pub bn2: BatchNorm,
    pub downsample: Option<Downsample>,
}

impl BasicBlock {
    fn new(seed: u64, name: &str, c_in: usize, c_out: usize, stride: usize, device: &Device) -> Self {
        let downsample = (stride != 1 || c_in != c_out).then(|| Downsample {
            conv: conv(seed, &format!("{name}.downsample.0.weight"), c_in, c_out, 1, stride, 0, device),
            bn: bn(&format!("{name}.downsample.1"), c_out, device),
        });
        BasicBlock {
            conv1: conv(seed, &format!("{name}.conv1.weight"), c_in, c_out, 3, stride, 1, device),
            bn1: bn(&format!("{name}.bn1"), c_out, device),
            conv2: conv(seed, &format!("{name}.conv2.weight"), c_out, c_out, 3, 1, 1, device),
            bn2: bn(&format!("{name}.bn2"), c_out, device),
            downsample,
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let identity = match &self.downsample {
            Some(d) => d.bn.forward(d.conv.forward(x.clone())),
            None => x.clone(),
        };
        let y = relu(self.bn1.forward(self.conv1.forward(x)));
        let y = self.bn2.forward(self.conv2.forward(y));
        relu(y + identity)
    }
}

/// Channels of ResNet-18's four stages.
pub const RESNET18_WIDTHS: [usize; 4] = [64, 128, 256, 512];

/// ResNet-18 (He et al. 2016) in torchvision's layout, so ImageNet weights map name for name.
#[derive(Module, Debug)]
pub struct Resnet18 {
    pub conv1: Conv2d,
    pub bn1: BatchNorm,
    pub maxpool: MaxPool2d,
    pub layer1: Vec<BasicBlock>,
    pub layer2: Vec<BasicBlock>,
    pub layer3: Vec<BasicBlock>,
    pub layer4: Vec<BasicBlock>,
    pub avgpool: AdaptiveAvgPool2d,
    /// The replaced last layer: 512 → 1 (ω).
    pub fc: Linear,
}

impl Resnet18 {
    pub fn new(seed: u64, device: &Device) -> Self {
        let mut c_in = 64;
        let mut layers: Vec<Vec<BasicBlock>> = Vec::new();
        for (i, &w) in RESNET18_WIDTHS.iter().enumerate() {
            let stride = if i == 0 { 1 } else { 2 };
            let name = format!("layer{}", i + 1);
            layers.push(vec![
                BasicBlock::new(seed, &format!("{name}.0"), c_in, w, stride, device),
                BasicBlock::new(seed, &format!("{name}.1"), w, w, 1, device),
            ]);
            c_in = w;
        }
        let mut layers = layers.into_iter();
        let mut next = || layers.next().unwrap_or_default();
        Resnet18 {
            conv1: conv(seed, "conv1.weight", 3, 64, 7, 2, 3, device),
            bn1: bn("bn1", 64, device),
            maxpool: MaxPool2dConfig::new([3, 3])
                .with_strides([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(),
            layer1: next(),
            layer2: next(),
            layer3: next(),
            layer4: next(),
            avgpool: AdaptiveAvgPool2dConfig::new([1, 1]).init(),
            fc: linear(seed, "fc", 512, 1, device),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let mut x = self.maxpool.forward(relu(self.bn1.forward(self.conv1.forward(x))));
        for block in self.layer1.iter().chain(&self.layer2).chain(&self.layer3).chain(&self.layer4) {
            x = block.forward(x);
        }
        let x: Tensor<2> = self.avgpool.forward(x).flatten(1, 3);
        self.fc.forward(x)
    }

    /// The four stages in order, for code that walks the network (weight import, folding).
    pub fn layers(&self) -> [&Vec<BasicBlock>; 4] {
        [&self.layer1, &self.layer2, &self.layer3, &self.layer4]
    }
}

/// Channels of the small CNN's three stride-2 stages.
pub const SMALL_WIDTHS: [usize; 3] = [16, 32, 64];
/// Channels of the medium CNN's five stride-2 stages.
pub const MEDIUM_WIDTHS: [usize; 5] = [16, 32, 64, 128, 128];
/// The small CNN pools to this grid before its linear head. Not 1×1: global pooling would throw
/// away *where* things are, and ω is about where the corridor goes.
pub const SMALL_GRID: usize = 4;

/// One conv–BN–ReLU stage of the small CNN.
#[derive(Module, Debug)]
pub struct ConvBn {
    pub conv: Conv2d,
    pub bn: BatchNorm,
}

/// A compact CNN: three 3×3 stride-2 conv–BN–ReLU stages, 4×4 average pooling, linear → 1.
#[derive(Module, Debug)]
pub struct SmallCnn {
    pub stages: Vec<ConvBn>,
    pub pool: AdaptiveAvgPool2d,
    pub fc: Linear,
}

impl SmallCnn {
    pub fn new(seed: u64, device: &Device) -> Self {
        Self::with_widths(seed, &SMALL_WIDTHS, device)
    }

    /// One 3×3 stride-2 conv–BN–ReLU stage per width, then the 4×4 head.
    pub fn with_widths(seed: u64, widths: &[usize], device: &Device) -> Self {
        let mut c_in = 3;
        let mut stages = Vec::new();
        for (i, &w) in widths.iter().enumerate() {
            stages.push(ConvBn {
                conv: conv(seed, &format!("stages.{i}.conv"), c_in, w, 3, 2, 1, device),
                bn: bn(&format!("stages.{i}.bn"), w, device),
            });
            c_in = w;
        }
        SmallCnn {
            stages,
            pool: AdaptiveAvgPool2dConfig::new([SMALL_GRID, SMALL_GRID]).init(),
            fc: linear(seed, "fc", c_in * SMALL_GRID * SMALL_GRID, 1, device),
        }
    }

    pub fn forward(&self, mut x: Tensor<4>) -> Tensor<2> {
        for s in &self.stages {
            x = relu(s.bn.forward(s.conv.forward(x)));
        }
        let x: Tensor<2> = self.pool.forward(x).flatten(1, 3);
        self.fc.forward(x)
    }
}

/// The medium CNN's five stages with a soft-argmax vanishing-point head.
///
/// ω is, to first order, λ·x_v (DESIGN §2, eq. 9): a place in the image, not a texture. A
/// linear head over a 4×4 grid (the medium CNN) can only interpolate between 32 px cells; this
/// one scores every cell of the S/8 grid as the vanishing point — a 1×1 convolution of stage 3
/// plus the nearest-upsampled 1×1 scores of stages 4 and 5 (their 63 px receptive field sees
/// the converging edges) — and takes the softmax-weighted mean of the cell centres (x̂, ŷ) ∈
/// [−1, 1]², a differentiable argmax with sub-cell precision (Nibali et al. 2018, DSNT). The
/// linear head maps [x̂, ŷ, x̂³] and stage 5's global mean (the median line's tilt, eq. 1–4's
/// θ_v terms) to ω. A VP outside the frame pushes the mass to the border, where ω saturates,
/// as the synthetic unreliable labels do. Trained on ω alone: no VP supervision needed.
#[derive(Module, Debug)]
pub struct HeatmapCnn {
    pub stages: Vec<ConvBn>,
    /// Cell scores from stages 3, 4 and 5 (1×1, one output, with bias).
    pub score: Vec<Conv2d>,
    /// `--model heatmap-context` only: a score from the whole image.
    pub context: Option<HeatmapContext>,
    pub fc: Linear,
}

/// Channels of [`HeatmapContext`]'s 5×5 convolution.
pub const CONTEXT_WIDTH: usize = 32;

/// A cell score that sees the whole image: a 5×5 convolution (with ReLU) and a 3×3 one to one
/// score on stage 5's S/32 grid, repeated onto the S/8 grid like stage 5's own score.
///
/// Why: stage 5's receptive field is about half the image, so the cells that could hold a wide
/// hall's VP (its far wall, a wide flat band) see neither floor–wall edge, which run near the
/// image's sides from eye height; the local scores then cannot tell where along that band the
/// edges meet (v8: R² 0.63 on broad halls and streets from eye height, 0.90 on corridors of the
/// same set). Two convolutions on the 5×5 grid of a 160-px input span 7×7 cells: every cell
/// sees the whole frame. The last one starts at zero, so a heatmap run's weights (`--init`)
/// answer exactly as before until training moves it.
#[derive(Module, Debug)]
pub struct HeatmapContext {
    pub conv: Conv2d,
    pub score: Conv2d,
}

impl HeatmapContext {
    fn new(seed: u64, c_in: usize, device: &Device) -> Self {
        let mut conv = conv(seed, "context.conv", c_in, CONTEXT_WIDTH, 5, 1, 2, device);
        conv.bias = Some(Param::from_tensor(Tensor::zeros([CONTEXT_WIDTH], device)));
        let mut score = Conv2dConfig::new([CONTEXT_WIDTH, 1], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .with_bias(true)
            .init(device);
        score.weight = Param::from_tensor(Tensor::zeros([1, CONTEXT_WIDTH, 3, 3], device));
        score.bias = Some(Param::from_tensor(Tensor::zeros([1], device)));
        HeatmapContext { conv, score }
    }

    /// Stage 5's output → the context's logits on the same grid.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.score.forward(relu(self.conv.forward(x)))
    }
}

/// Stages whose 1×1 scores make the heatmap, counted from the last (5, 4, 3 of five).
pub const HEATMAP_SCORED: usize = 3;

impl HeatmapCnn {
    pub fn new(seed: u64, device: &Device) -> Self {
        let trunk = SmallCnn::with_widths(seed, &MEDIUM_WIDTHS, device);
        let first = MEDIUM_WIDTHS.len() - HEATMAP_SCORED;
        let score = MEDIUM_WIDTHS[first..]
            .iter()
            .enumerate()
            .map(|(i, &c)| score_conv(seed, &format!("score.{i}"), c, device))
            .collect();
        let c_last = MEDIUM_WIDTHS[MEDIUM_WIDTHS.len() - 1];
        HeatmapCnn { stages: trunk.stages, score, context: None, fc: linear(seed, "fc", c_last + 3, 1, device) }
    }

    /// `self` with a fresh [`HeatmapContext`] (seeded; its last layer zero, so the answers do
    /// not change): `--model heatmap-context`, new or from a heatmap run's weights.
    pub fn with_context(self, seed: u64, device: &Device) -> Self {
        let c_last = MEDIUM_WIDTHS[MEDIUM_WIDTHS.len() - 1];
        HeatmapCnn { context: Some(HeatmapContext::new(seed, c_last, device)), ..self }
    }

    /// `[B, 3, S, S]` → the heatmap's logits `[B, 1, S/8, S/8]` and stage 5's output.
    pub(crate) fn logits(&self, mut x: Tensor<4>) -> (Tensor<4>, Tensor<4>) {
        let first = self.stages.len() - HEATMAP_SCORED;
        let mut logits: Option<Tensor<4>> = None;
        for (i, s) in self.stages.iter().enumerate() {
            x = relu(s.bn.forward(s.conv.forward(x)));
            if i >= first {
                let k = 1 << (i - first);
                let l = upsample_nearest(self.score[i - first].forward(x.clone()), k);
                logits = Some(match logits {
                    Some(acc) => acc + l,
                    None => l,
                });
            }
        }
        let logits = logits.unwrap_or_else(|| x.clone());
        let logits = match &self.context {
            Some(c) => logits + upsample_nearest(c.forward(x.clone()), 1 << (HEATMAP_SCORED - 1)),
            None => logits,
        };
        (logits, x)
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let (logits, last) = self.logits(x);
        let xy = soft_argmax(logits);
        let b = xy.dims()[0];
        let x_hat = xy.clone().slice([0..b, 0..1]);
        let pooled: Tensor<2> = last.mean_dim(3).mean_dim(2).flatten(1, 3);
        self.fc.forward(Tensor::cat(vec![xy, x_hat.clone() * x_hat.clone() * x_hat, pooled], 1))
    }
}

/// `[B, 1, h, w]` cell logits → `[B, 2]` softmax-weighted mean (x̂, ŷ) of the cell centres.
pub fn soft_argmax(logits: Tensor<4>) -> Tensor<2> {
    let [b, _, h, w] = logits.dims();
    let device = logits.device();
    let p = softmax(logits.reshape([b, h * w]), 1);
    p.matmul(Tensor::from_data(TensorData::new(cell_centres(h, w), [h * w, 2]), &device))
}

/// The (x, y) centre of each cell of an h×w grid, row-major, in [−1, 1] (image left/top = −1).
pub fn cell_centres(h: usize, w: usize) -> Vec<f32> {
    let mut c = Vec::with_capacity(2 * h * w);
    for r in 0..h {
        for q in 0..w {
            c.push((2.0 * (q as f32 + 0.5) / w as f32) - 1.0);
            c.push((2.0 * (r as f32 + 0.5) / h as f32) - 1.0);
        }
    }
    c
}

/// Repeat each pixel k×k times: `[B, C, h, w]` → `[B, C, k·h, k·w]`.
fn upsample_nearest(x: Tensor<4>, k: usize) -> Tensor<4> {
    if k == 1 {
        return x;
    }
    let [b, c, h, w] = x.dims();
    x.reshape([b * c, h, 1, w, 1]).expand([b * c, h, k, w, k]).reshape([b, c, h * k, w * k])
}

/// A 1×1 convolution to one cell score, with bias, initialised small (std 0.01, bias 0) so the
/// first softmax is near uniform and every cell gets a gradient.
fn score_conv(seed: u64, name: &str, c_in: usize, device: &Device) -> Conv2d {
    let mut c = Conv2dConfig::new([c_in, 1], [1, 1]).with_bias(true).init(device);
    let mut rng = param_rng(seed, name);
    let values: Vec<f32> = (0..c_in).map(|_| normal(&mut rng) * 0.01).collect();
    c.weight = Param::from_tensor(Tensor::from_data(TensorData::new(values, [1, c_in, 1, 1]), device));
    c.bias = Some(Param::from_tensor(Tensor::zeros([1], device)));
    c
}

/// Either network, behind one forward. (One value per run: the variants' size gap is moot.)
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum Regressor {
    Resnet18(Resnet18),
    Small(SmallCnn),
    Medium(SmallCnn),
    Heatmap(HeatmapCnn),
}

impl Regressor {
    /// The model with the seed's weights and parameter ids that depend on nothing else.
    pub fn new(kind: ModelKind, seed: u64, device: &Device) -> Self {
        let model = match kind {
            ModelKind::Resnet18 => Regressor::Resnet18(Resnet18::new(seed, device)),
            ModelKind::Small => Regressor::Small(SmallCnn::new(seed, device)),
            ModelKind::Medium => Regressor::Medium(SmallCnn::with_widths(seed, &MEDIUM_WIDTHS, device)),
            ModelKind::Heatmap => Regressor::Heatmap(HeatmapCnn::new(seed, device)),
            ModelKind::HeatmapContext => Regressor::Heatmap(HeatmapCnn::new(seed, device).with_context(seed, device)),
        };
        model.with_stable_ids()
    }

    /// Every parameter renamed to its [`stable_id`] (after new ones replaced the seed's: the
    /// pretrained-weight import).
    pub(crate) fn with_stable_ids(self) -> Self {
        self.map(&mut StableIds(Vec::new()))
    }

    pub fn kind(&self) -> ModelKind {
        match self {
            Regressor::Resnet18(_) => ModelKind::Resnet18,
            Regressor::Small(_) => ModelKind::Small,
            Regressor::Medium(_) => ModelKind::Medium,
            Regressor::Heatmap(m) if m.context.is_some() => ModelKind::HeatmapContext,
            Regressor::Heatmap(_) => ModelKind::Heatmap,
        }
    }

    /// `[B, 3, S, S]` normalised images → `[B, 1]` ω (clockwise-positive).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        match self {
            Regressor::Resnet18(m) => m.forward(x),
            Regressor::Small(m) | Regressor::Medium(m) => m.forward(x),
            Regressor::Heatmap(m) => m.forward(x),
        }
    }
}

/// The host copy of one tensor, as f32.
pub(crate) fn host<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.to_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default()
}

/// The host copy of a BatchNorm's four vectors and its ε, for folding and tests.
pub struct BnHost {
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
    pub mean: Vec<f32>,
    pub var: Vec<f32>,
    pub eps: f64,
}

pub(crate) fn bn_host(b: &BatchNorm) -> BnHost {
    BnHost {
        gamma: host(&b.gamma.val()),
        beta: host(&b.beta.val()),
        mean: host(&b.running_mean.value()),
        var: host(&b.running_var.value()),
        eps: b.epsilon,
    }
}

/// Replace the running statistics of the batch norm [`bn`] named `name` (pretrained-weight
/// import), keeping their ids.
pub(crate) fn set_running(b: &mut BatchNorm, name: &str, mean: Tensor<1>, var: Tensor<1>) {
    b.running_mean = RunningState::with_id(stable_id(&format!("{name}.running_mean")), mean);
    b.running_var = RunningState::with_id(stable_id(&format!("{name}.running_var")), var);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resnet18_has_torchvisions_parameter_count() {
        // torchvision's resnet18 has 11 689 512 parameters with a 1000-way fc (513 000 of them);
        // ours has fc 512 → 1 (513). burn may also count the BN running statistics: 2 per BN
        // channel, 4 800 channels (bn1, four BNs per stage, one downsample BN in stages 2–4).
        let m = Resnet18::new(0, &Device::flex());
        let bn_channels: usize = 64 + 4 * 64 + 5 * 128 + 5 * 256 + 5 * 512;
        let trainable = 11_689_512 - 513_000 + 513;
        let counted = m.num_params();
        assert!(
            counted == trainable || counted == trainable + 2 * bn_channels,
            "counted {counted}, trainable {trainable}, BN channels {bn_channels}"
        );
    }

    /// Two models built from one seed save to the same bytes (ids included), and no two of a
    /// model's parameters or running statistics share an id (the optimizer keys its state by id).
    #[test]
    fn weight_files_depend_on_the_seed_alone() {
        struct Ids(Vec<ParamId>);
        impl burn::module::ModuleVisitor for Ids {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                self.0.push(param.id);
            }
        }
        let d = Device::flex();
        for kind in [ModelKind::Resnet18, ModelKind::Small, ModelKind::Medium, ModelKind::Heatmap] {
            let bytes = || Regressor::new(kind, 3, &d).into_record().into_bytes().expect("burnpack").to_vec();
            assert!(bytes() == bytes(), "{kind:?}: two builds from seed 3 save different bytes");
            let mut ids = Ids(Vec::new());
            Regressor::new(kind, 3, &d).visit(&mut ids);
            let n = ids.0.len();
            ids.0.sort();
            ids.0.dedup();
            assert_eq!(ids.0.len(), n, "{kind:?}: {} of {n} ids repeat", n - ids.0.len());
            assert!(n >= 10, "{kind:?}: only {n} parameters visited");
        }
    }

    #[test]
    fn output_is_one_value_per_image_and_init_is_seeded() {
        let d = Device::flex();
        let a = SmallCnn::new(7, &d);
        let b = SmallCnn::new(7, &d);
        let c = SmallCnn::new(8, &d);
        assert_eq!(host(&a.stages[0].conv.weight.val()), host(&b.stages[0].conv.weight.val()));
        assert_ne!(host(&a.stages[0].conv.weight.val()), host(&c.stages[0].conv.weight.val()));
        let x = Tensor::<4>::zeros([2, 3, 32, 32], &d);
        assert_eq!(a.forward(x).dims(), [2, 1]);
    }

    #[test]
    fn cell_centres_and_nearest_upsampling_by_hand() {
        // A 2×4 grid: x at ±1/4, ±3/4; y at ±1/2; row-major (x, y) pairs.
        assert_eq!(
            cell_centres(2, 4),
            vec![-0.75, -0.5, -0.25, -0.5, 0.25, -0.5, 0.75, -0.5, -0.75, 0.5, -0.25, 0.5, 0.25, 0.5, 0.75, 0.5]
        );
        let d = Device::flex();
        let x = Tensor::<4>::from_data(TensorData::new(vec![1.0f32, 2.0, 3.0, 4.0], [1, 1, 2, 2]), &d);
        #[rustfmt::skip]
        let want = vec![
            1.0, 1.0, 2.0, 2.0,
            1.0, 1.0, 2.0, 2.0,
            3.0, 3.0, 4.0, 4.0,
            3.0, 3.0, 4.0, 4.0f32,
        ];
        assert_eq!(host(&upsample_nearest(x, 2)), want);
    }

    #[test]
    fn soft_argmax_finds_a_planted_peak_and_averages_two() {
        let d = Device::flex();
        // 4×4 logits, one cell (row 1, col 3) 40 above the rest: (x̂, ŷ) = its centre (0.75, −0.25).
        let mut l = vec![0f32; 16];
        l[4 + 3] = 40.0;
        let xy = host(&soft_argmax(Tensor::from_data(TensorData::new(l, [1, 1, 4, 4]), &d)));
        assert!((xy[0] - 0.75).abs() < 1e-6 && (xy[1] + 0.25).abs() < 1e-6, "{xy:?}");
        // Two equal peaks at (row 0, col 0) and (row 3, col 1): the mean of their centres.
        let mut l = vec![0f32; 16];
        l[0] = 40.0;
        l[12 + 1] = 40.0;
        let xy = host(&soft_argmax(Tensor::from_data(TensorData::new(l, [1, 1, 4, 4]), &d)));
        assert!((xy[0] - (-0.75 - 0.25) / 2.0).abs() < 1e-6 && xy[1].abs() < 1e-6, "{xy:?}");
        // A flat map: the grid's centre.
        let xy = host(&soft_argmax(Tensor::zeros([1, 1, 4, 4], &d)));
        assert!(xy[0].abs() < 1e-6 && xy[1].abs() < 1e-6, "{xy:?}");
    }

    #[test]
    fn heatmap_gives_one_value_per_image() {
        let d = Device::flex();
        let m = HeatmapCnn::new(3, &d);
        assert_eq!(m.forward(Tensor::zeros([2, 3, 96, 96], &d)).dims(), [2, 1]);
    }

    #[test]
    fn the_context_branch_starts_silent_and_then_moves_the_vp() {
        let d = Device::flex();
        let x = Tensor::<4>::random([2, 3, 128, 128], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
        let plain = HeatmapCnn::new(3, &d);
        let before = host(&plain.forward(x.clone()));
        let mut m = plain.with_context(7, &d);
        // Its last layer is zero: the same answers, bit for bit, as the weights it was added to.
        assert_eq!(host(&m.forward(x.clone())), before);
        let c = m.context.as_mut().unwrap();
        c.score.weight = Param::from_tensor(Tensor::random(
            [1, CONTEXT_WIDTH, 3, 3],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &d,
        ));
        let after = host(&m.forward(x));
        assert!(before.iter().zip(&after).all(|(a, b)| (a - b).abs() > 1e-6), "{before:?} {after:?}");
        assert_eq!(Regressor::Heatmap(m).kind(), ModelKind::HeatmapContext);
    }

    #[test]
    fn conv_init_has_kaiming_fan_out_spread() {
        let m = Resnet18::new(3, &Device::flex());
        let w = host(&m.layer4[1].conv2.weight.val());
        let var = w.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / w.len() as f64;
        let expected = 2.0 / (512.0 * 9.0);
        assert!((var / expected - 1.0).abs() < 0.02, "var {var}, expected {expected}");
    }
}
