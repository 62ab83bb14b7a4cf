//! Throughput of training and inference on this machine (`corridor bench train|infer`): ResNet-18
//! at 224×224 with random weights and random inputs, images per second.

use crate::infer::Predictor;
use crate::model::{ModelKind, Regressor};
use burn::module::Module;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{GradientsParams, SgdConfig};
use burn::tensor::{Device, Distribution, Tensor};
use std::time::Instant;

/// Training img/s at batch `batch` (SGD step included), after one warm-up step.
pub fn train_throughput(kind: ModelKind, size: usize, batch: usize, steps: usize) -> f64 {
    let device = Device::flex().autodiff();
    let mut model = Regressor::new(kind, 0, &device);
    let mut optim = SgdConfig::new()
        .with_momentum(Some(MomentumConfig { momentum: 0.9, dampening: 0.0, nesterov: false }))
        .with_weight_decay(Some(WeightDecayConfig { penalty: 0.005 }))
        .init();
    let mut run = |model: Regressor| {
        let x = Tensor::<4>::random([batch, 3, size, size], Distribution::Normal(0.0, 1.0), &device);
        let y = Tensor::<2>::random([batch, 1], Distribution::Normal(0.0, 1.0), &device);
        let loss = (model.forward(x) - y).powi_scalar(2).mean();
        let _ = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        optim.step(0.005, model, grads)
    };
    model = run(model);
    let t0 = Instant::now();
    for _ in 0..steps {
        model = run(model);
    }
    let _ = model.num_params();
    (steps * batch) as f64 / t0.elapsed().as_secs_f64()
}

/// Inference img/s at batch `batch` through [`Predictor`] (BN folded, NHWC engine, no autodiff).
pub fn infer_throughput(kind: ModelKind, size: usize, batch: usize, iters: usize) -> f64 {
    let model = Regressor::new(kind, 0, &Device::flex());
    let p = Predictor::from_model(&model, size as u32);
    let x = crate::engine::Act { data: vec![0.1; batch * size * size * 3], n: batch, h: size, w: size, c: 3 };
    let _ = p.forward_nhwc(x.clone());
    let t0 = Instant::now();
    for _ in 0..iters {
        let _ = p.forward_nhwc(x.clone());
    }
    (iters * batch) as f64 / t0.elapsed().as_secs_f64()
}
