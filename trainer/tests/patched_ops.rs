//! The operations of the patched burn-flex (vendor/README.md) as training uses them (burn
//! autodiff), against a second method:
//! - the convolution and its gradients against the definition summed by direct loops: for
//!   L = Σ R ⊙ conv(x, W),
//!   ∂L/∂W[o, c, i, j] = Σ R[b, o, y, x] · x[b, c, y·s + i·d − p, x·s + j·d − p] and ∂L/∂x the same
//!   products summed onto each input pixel;
//! - training-mode batch norm: its output and statistics against a direct f64 computation, its
//!   gradients against central finite differences of that computation.

use burn::tensor::module::{batch_norm_train, conv2d};
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Case {
    batch: usize,
    c_in: usize,
    c_out: usize,
    size: [usize; 2],
    kernel: [usize; 2],
    stride: [usize; 2],
    pad: [usize; 2],
    dilation: [usize; 2],
    groups: usize,
}

fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

/// (conv(x, W) + bias, ∂L/∂x, ∂L/∂W) by direct summation in f64.
fn direct(c: &Case, x: &[f32], w: &[f32], bias: &[f32], r: &[f32], out: [usize; 2]) -> [Vec<f64>; 3] {
    let [h, wd] = c.size;
    let [kh, kw] = c.kernel;
    let (cpg, opg) = (c.c_in / c.groups, c.c_out / c.groups);
    let mut dx = vec![0.0f64; c.batch * c.c_in * h * wd];
    let mut dw = vec![0.0f64; c.c_out * cpg * kh * kw];
    let mut y: Vec<f64> =
        (0..c.batch * c.c_out * out[0] * out[1]).map(|i| bias[(i / (out[0] * out[1])) % c.c_out] as f64).collect();
    for b in 0..c.batch {
        for o in 0..c.c_out {
            let g = o / opg;
            for oy in 0..out[0] {
                for ox in 0..out[1] {
                    let yi = ((b * c.c_out + o) * out[0] + oy) * out[1] + ox;
                    let rv = r[yi] as f64;
                    for cl in 0..cpg {
                        let ci = g * cpg + cl;
                        for i in 0..kh {
                            for j in 0..kw {
                                let iy = (oy * c.stride[0] + i * c.dilation[0]) as isize - c.pad[0] as isize;
                                let xx = (ox * c.stride[1] + j * c.dilation[1]) as isize - c.pad[1] as isize;
                                if iy < 0 || xx < 0 || iy >= h as isize || xx >= wd as isize {
                                    continue;
                                }
                                let xi = ((b * c.c_in + ci) * h + iy as usize) * wd + xx as usize;
                                let wi = ((o * cpg + cl) * kh + i) * kw + j;
                                y[yi] += x[xi] as f64 * w[wi] as f64;
                                dw[wi] += rv * x[xi] as f64;
                                dx[xi] += rv * w[wi] as f64;
                            }
                        }
                    }
                }
            }
        }
    }
    [y, dx, dw]
}

/// The inputs drawn from `seed` for case `c` and what burn-flex makes of them:
/// (x, W, bias, R, output size, [conv(x, W) + bias, ∂L/∂x, ∂L/∂W]).
#[allow(clippy::type_complexity)]
fn through_burn(c: &Case, seed: u64) -> ([Vec<f32>; 4], [usize; 2], [Vec<f32>; 3]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [h, wd] = c.size;
    let [kh, kw] = c.kernel;
    let x = random(c.batch * c.c_in * h * wd, &mut rng);
    let w = random(c.c_out * c.c_in / c.groups * kh * kw, &mut rng);
    let device = Device::flex().autodiff();
    let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [c.batch, c.c_in, h, wd]), &device).require_grad();
    let wt = Tensor::<4>::from_data(TensorData::new(w.clone(), [c.c_out, c.c_in / c.groups, kh, kw]), &device)
        .require_grad();
    let bias = random(c.c_out, &mut rng);
    let bt = Tensor::<1>::from_data(TensorData::new(bias.clone(), [c.c_out]), &device);
    let y = conv2d(xt.clone(), wt.clone(), Some(bt), ConvOptions::new(c.stride, c.pad, c.dilation, c.groups));
    let [_, _, oh, ow] = y.dims();
    let r = random(c.batch * c.c_out * oh * ow, &mut rng);
    let rt = Tensor::<4>::from_data(TensorData::new(r.clone(), [c.batch, c.c_out, oh, ow]), &device);
    let got_y: Vec<f32> = y.clone().into_data().try_to_vec::<f32>().expect("f32");
    let grads = (y * rt).sum().backward();
    let got_dx: Vec<f32> = xt.grad(&grads).expect("x grad").into_data().try_to_vec::<f32>().expect("f32");
    let got_dw: Vec<f32> = wt.grad(&grads).expect("w grad").into_data().try_to_vec::<f32>().expect("f32");
    ([x, w, bias, r], [oh, ow], [got_y, got_dx, got_dw])
}

fn check(c: Case, seed: u64) {
    let ([x, w, bias, r], out, [got_y, got_dx, got_dw]) = through_burn(&c, seed);
    let [want_y, want_dx, want_dw] = direct(&c, &x, &w, &bias, &r, out);
    for (name, got, want) in [("y", &got_y, &want_y), ("dx", &got_dx, &want_dx), ("dW", &got_dw, &want_dw)] {
        assert_eq!(got.len(), want.len(), "{name} length");
        for (k, (g, e)) in got.iter().zip(want.iter()).enumerate() {
            assert!(
                (*g as f64 - e).abs() <= 1e-4 * (1.0 + e.abs()),
                "{name}[{k}]: {g} vs direct {e} (stride {:?} pad {:?} dilation {:?} groups {})",
                c.stride,
                c.pad,
                c.dilation,
                c.groups
            );
        }
    }
}

/// A convolution with unit stride and dilation, no padding, one group: what the cases vary from.
const PLAIN: Case = Case {
    batch: 1,
    c_in: 1,
    c_out: 1,
    size: [1, 1],
    kernel: [1, 1],
    stride: [1, 1],
    pad: [0, 0],
    dilation: [1, 1],
    groups: 1,
};

#[test]
#[rustfmt::skip]
fn resnet_shapes_match_the_definition() {
    // The stem (7×7, stride 2, pad 3), a 3×3 block, a 3×3 stride-2 block, the 1×1 stride-2 shortcut.
    for (seed, case) in [
        (1, Case { batch: 2, c_in: 3, c_out: 4, size: [15, 13], kernel: [7, 7], stride: [2, 2], pad: [3, 3], ..PLAIN }),
        (2, Case { batch: 3, c_in: 5, c_out: 6, size: [9, 8], kernel: [3, 3], pad: [1, 1], ..PLAIN }),
        (3, Case { batch: 2, c_in: 4, c_out: 8, size: [9, 10], kernel: [3, 3], stride: [2, 2], pad: [1, 1], ..PLAIN }),
        (4, Case { batch: 2, c_in: 4, c_out: 8, size: [9, 10], stride: [2, 2], ..PLAIN }),
    ] {
        check(case, seed);
    }
}

#[test]
#[rustfmt::skip]
fn unusual_options_match_the_definition() {
    // Rectangular kernel and strides, dilation, groups, no padding, padding wider than the kernel reach.
    for (seed, case) in [
        (5, Case { batch: 2, c_in: 4, c_out: 6, size: [11, 9], kernel: [3, 2], stride: [2, 3], pad: [2, 0], dilation: [2, 1], groups: 2 }),
        (6, Case { batch: 1, c_in: 6, c_out: 3, size: [7, 7], kernel: [3, 3], stride: [1, 2], pad: [0, 4], dilation: [1, 3], groups: 3 }),
        (7, Case { batch: 4, c_in: 2, c_out: 2, size: [5, 6], kernel: [5, 5], stride: [3, 1], pad: [2, 2], ..PLAIN }),
    ] {
        check(case, seed);
    }
}

/// Wide enough that the convolution's GEMMs take their split paths (vendor/burn-flex's
/// `gemm_into`): the forward product, 6 × 16 384 at 2 groups, is cut into column blocks and the
/// weight gradient's inner dimension, 16 384 = 5 × 3136 + 704, into chunks added in order.
const WIDE: Case =
    Case { batch: 4, c_in: 4, c_out: 12, size: [64, 64], kernel: [3, 3], pad: [1, 1], groups: 2, ..PLAIN };

/// One group: the forward product cut into column blocks, the weight gradient's inner
/// dimension into chunks of 3136 that straddle images (P = 2208; 1500 for the strided, dilated,
/// unevenly padded second case).
#[rustfmt::skip]
const WIDE_ONE_GROUP: [Case; 2] = [
    Case { batch: 6, c_in: 3, c_out: 8, size: [48, 46], kernel: [3, 3], pad: [1, 1], ..PLAIN },
    Case { batch: 9, c_in: 2, c_out: 4, size: [100, 90], kernel: [3, 2], stride: [2, 3], pad: [2, 0], dilation: [2, 1], ..PLAIN },
];

#[test]
fn split_gemms_match_the_definition() {
    check(WIDE, 8);
    for (seed, case) in WIDE_ONE_GROUP.into_iter().enumerate() {
        check(case, 10 + seed as u64);
    }
}

/// The same bits on 1, 2 and 3 threads: the column blocks' widths follow the thread count but
/// cannot change a sum, and the inner-dimension chunks do not follow it.
#[test]
fn split_gemms_do_not_depend_on_the_thread_count() {
    for (seed, case) in [(9, &WIDE), (20, &WIDE_ONE_GROUP[0]), (21, &WIDE_ONE_GROUP[1])] {
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            pool.install(|| through_burn(case, seed).2)
        };
        let one = on(1);
        for threads in [2, 3] {
            let many = on(threads);
            for (name, a, b) in [("y", &one[0], &many[0]), ("dx", &one[1], &many[1]), ("dW", &one[2], &many[2])] {
                let differ = a.iter().zip(b).filter(|(p, q)| p.to_bits() != q.to_bits()).count();
                assert_eq!(differ, 0, "seed {seed} {name}: {differ} values differ between 1 and {threads} threads");
            }
        }
    }
}

/// Max pooling with indices (the ResNet stem's 3×3, stride 2, padding 1, and an uneven case)
/// against the definition: each output the largest value of its window inside the image, the
/// gradient routed to the first position holding it; NaN wins wherever it appears.
#[test]
fn max_pool_matches_the_definition() {
    use burn::tensor::module::max_pool2d;
    use burn::tensor::ops::MaxPoolOptions;
    for (seed, (size, kernel, stride, pad)) in
        [([13, 11], [3, 3], [2, 2], [1, 1]), ([9, 10], [2, 3], [3, 1], [0, 1])].into_iter().enumerate()
    {
        let mut rng = ChaCha8Rng::seed_from_u64(30 + seed as u64);
        let (n, c, [h, w]) = (2, 3, size);
        // Coarse values, so that ties occur; one NaN per plane.
        let mut x: Vec<f32> = (0..n * c * h * w).map(|_| rng.random_range(0..6) as f32).collect();
        for plane in x.chunks_mut(h * w) {
            plane[rng.random_range(0..h * w)] = f32::NAN;
        }
        let device = Device::flex().autodiff();
        let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, c, h, w]), &device).require_grad();
        let y = max_pool2d(xt.clone(), MaxPoolOptions::new(kernel).with_stride(stride).with_padding(pad));
        let [_, _, oh, ow] = y.dims();
        let r = random(n * c * oh * ow, &mut rng);
        let rt = Tensor::<4>::from_data(TensorData::new(r.clone(), [n, c, oh, ow]), &device);
        let got_y: Vec<f32> = y.clone().into_data().try_to_vec::<f32>().expect("f32");
        let grads = (y * rt).sum().backward();
        let got_dx: Vec<f32> = xt.grad(&grads).expect("x grad").into_data().try_to_vec::<f32>().expect("f32");
        let mut want_dx = vec![0.0f32; x.len()];
        for plane in 0..n * c {
            for (oy, ox) in (0..oh).flat_map(|oy| (0..ow).map(move |ox| (oy, ox))) {
                let mut best: Option<(f32, usize)> = None;
                for (i, j) in (0..kernel[0]).flat_map(|i| (0..kernel[1]).map(move |j| (i, j))) {
                    let (iy, ix) = (
                        (oy * stride[0] + i) as isize - pad[0] as isize,
                        (ox * stride[1] + j) as isize - pad[1] as isize,
                    );
                    if iy < 0 || ix < 0 || iy >= h as isize || ix >= w as isize {
                        continue;
                    }
                    let at = plane * h * w + iy as usize * w + ix as usize;
                    let v = x[at];
                    best = match best {
                        Some((b, _)) if b.is_nan() && !v.is_nan() => best,
                        Some((b, _)) if !v.is_nan() && v <= b => best,
                        _ => Some((v, at)),
                    };
                }
                let (v, at) = best.expect("every window holds a pixel");
                let o = (plane * oh + oy) * ow + ox;
                let g = got_y[o];
                assert!(g == v || (g.is_nan() && v.is_nan()), "y[{o}] = {g}, want {v}");
                want_dx[at] += r[o];
            }
        }
        for (k, (g, e)) in got_dx.iter().zip(&want_dx).enumerate() {
            assert!((g - e).abs() <= 1e-5 * (1.0 + e.abs()), "dx[{k}] = {g}, want {e}");
        }
    }
}

/// Channel `ch`'s mean and biased variance over (batch, spatial), in f64.
fn channel_stats(x: &[f64], [n, c, s]: [usize; 3], ch: usize) -> (f64, f64) {
    let vals: Vec<f64> = (0..n).flat_map(|b| (0..s).map(move |k| (b * c + ch) * s + k)).map(|i| x[i]).collect();
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    let var = vals.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / vals.len() as f64;
    (mean, var)
}

/// Σ R ⊙ batchnorm(x) in f64, statistics over (batch, spatial) per channel.
fn bn_loss(x: &[f64], gamma: &[f64], beta: &[f64], r: &[f64], [n, c, s]: [usize; 3], eps: f64) -> f64 {
    let mut loss = 0.0;
    for ch in 0..c {
        let (mean, var) = channel_stats(x, [n, c, s], ch);
        for b in 0..n {
            for k in 0..s {
                let i = (b * c + ch) * s + k;
                loss += r[i] * ((x[i] - mean) / (var + eps).sqrt() * gamma[ch] + beta[ch]);
            }
        }
    }
    loss
}

#[test]
fn batch_norm_train_matches_finite_differences() {
    let (n, c, h, w, eps) = (3, 4, 5, 3, 1e-5);
    let s = h * w;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    // Channels with their own offset and spread, as activations have.
    let x: Vec<f32> = (0..n * c * s)
        .map(|i| 0.5 * ((i / s) % c) as f32 + rng.random_range(-1.0f32..1.0) * (1 + (i / s) % c) as f32)
        .collect();
    let gamma = random(c, &mut rng);
    let beta = random(c, &mut rng);
    let r = random(n * c * s, &mut rng);
    let device = Device::flex().autodiff();
    let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, c, h, w]), &device).require_grad();
    let gt = Tensor::<1>::from_data(TensorData::new(gamma.clone(), [c]), &device).require_grad();
    let bt = Tensor::<1>::from_data(TensorData::new(beta.clone(), [c]), &device).require_grad();
    let out = batch_norm_train(xt.clone(), gt.clone(), bt.clone(), eps);
    let rt = Tensor::<4>::from_data(TensorData::new(r.clone(), [n, c, h, w]), &device);
    let mean: Vec<f32> = out.mean.clone().into_data().try_to_vec::<f32>().expect("f32");
    let var: Vec<f32> = out.variance.clone().into_data().try_to_vec::<f32>().expect("f32");
    let grads = (out.output * rt).sum().backward();
    let dx: Vec<f32> = xt.grad(&grads).expect("x grad").into_data().try_to_vec::<f32>().expect("f32");
    let dg: Vec<f32> = gt.grad(&grads).expect("gamma grad").into_data().try_to_vec::<f32>().expect("f32");
    let db: Vec<f32> = bt.grad(&grads).expect("beta grad").into_data().try_to_vec::<f32>().expect("f32");

    let f64s = |v: &[f32]| v.iter().map(|&a| a as f64).collect::<Vec<f64>>();
    let (x64, g64, b64, r64) = (f64s(&x), f64s(&gamma), f64s(&beta), f64s(&r));
    for ch in 0..c {
        let (m, v) = channel_stats(&x64, [n, c, s], ch);
        assert!((mean[ch] as f64 - m).abs() < 1e-5 * (1.0 + m.abs()), "mean[{ch}] {} vs {m}", mean[ch]);
        assert!((var[ch] as f64 - v).abs() < 1e-5 * (1.0 + v), "variance[{ch}] {} vs {v}", var[ch]);
    }
    let central = |which: usize, i: usize| {
        let hstep = 1e-5;
        let bump = |sign: f64| {
            let (mut a, mut g, mut b) = (x64.clone(), g64.clone(), b64.clone());
            match which {
                0 => a[i] += sign * hstep,
                1 => g[i] += sign * hstep,
                _ => b[i] += sign * hstep,
            }
            bn_loss(&a, &g, &b, &r64, [n, c, s], eps)
        };
        (bump(1.0) - bump(-1.0)) / (2.0 * hstep)
    };
    for (which, name, got) in [(0, "dx", &dx), (1, "dgamma", &dg), (2, "dbeta", &db)] {
        for (i, &g) in got.iter().enumerate() {
            let want = central(which, i);
            assert!(
                (g as f64 - want).abs() < 1e-3 * (1.0 + want.abs()),
                "{name}[{i}]: {g} vs finite difference {want}"
            );
        }
    }
}
