//! oneDNN's three convolution passes against the definition, summed directly in f64.
//!
//! Skipped (with a line saying so) where `libdnnl.so.2` is not installed, unless
//! `CORRIDOR_REQUIRE_ONEDNN=1` is set, as `.ci/run` does after installing it.

use std::mem::MaybeUninit;

use corridor_onednn::{Conv2d, Error, backward_data, backward_weights, enable, forward};

/// Runs `f` on an uninitialised buffer of `n` values and returns them (all written on Ok).
fn out(n: usize, f: impl FnOnce(&mut [MaybeUninit<f32>]) -> Result<(), Error>) -> Vec<f32> {
    let mut v = vec![MaybeUninit::new(f32::NAN); n];
    f(&mut v).unwrap();
    // SAFETY: initialised above (NaN), overwritten by oneDNN.
    v.into_iter().map(|v| unsafe { v.assume_init() }).collect()
}

fn available() -> bool {
    match enable() {
        Ok(()) => true,
        Err(e) if std::env::var_os("CORRIDOR_REQUIRE_ONEDNN").is_none() => {
            eprintln!("skipped: {e}");
            false
        }
        Err(e) => panic!("CORRIDOR_REQUIRE_ONEDNN is set but {e}"),
    }
}

/// Deterministic values in [−1, 1) (a 32-bit LCG), different per seed.
fn values(n: usize, seed: u32) -> Vec<f32> {
    let mut s = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1u32 << 23) as f32 - 1.0
        })
        .collect()
}

/// (b, o, y, x, i, ky, kx) → Some((input row, input column)) where the window is inside x.
fn tap(c: &Conv2d, y: usize, x: usize, ky: usize, kx: usize) -> Option<(usize, usize)> {
    let iy = (y * c.stride[0] + ky) as i64 - c.pad_begin[0] as i64;
    let ix = (x * c.stride[1] + kx) as i64 - c.pad_begin[1] as i64;
    (iy >= 0 && ix >= 0 && (iy as usize) < c.h_in && (ix as usize) < c.w_in).then_some((iy as usize, ix as usize))
}

struct Reference {
    y: Vec<f64>,
    dx: Vec<f64>,
    dw: Vec<f64>,
}

fn reference(c: &Conv2d, x: &[f32], w: &[f32], bias: Option<&[f32]>, dy: &[f32]) -> Reference {
    let xi = |b: usize, i: usize, r: usize, col: usize| ((b * c.c_in + i) * c.h_in + r) * c.w_in + col;
    let wi = |o: usize, i: usize, ky: usize, kx: usize| ((o * c.c_in + i) * c.k_h + ky) * c.k_w + kx;
    let yi = |b: usize, o: usize, r: usize, col: usize| ((b * c.c_out + o) * c.h_out + r) * c.w_out + col;
    let mut out = Reference { y: vec![0.0; dy.len()], dx: vec![0.0; x.len()], dw: vec![0.0; w.len()] };
    for b in 0..c.batch {
        for o in 0..c.c_out {
            for r in 0..c.h_out {
                for col in 0..c.w_out {
                    let mut s = bias.map_or(0.0, |bias| bias[o] as f64);
                    let g = dy[yi(b, o, r, col)] as f64;
                    for i in 0..c.c_in {
                        for ky in 0..c.k_h {
                            for kx in 0..c.k_w {
                                if let Some((iy, ix)) = tap(c, r, col, ky, kx) {
                                    let (xv, wv) = (x[xi(b, i, iy, ix)] as f64, w[wi(o, i, ky, kx)] as f64);
                                    s += xv * wv;
                                    out.dx[xi(b, i, iy, ix)] += g * wv;
                                    out.dw[wi(o, i, ky, kx)] += g * xv;
                                }
                            }
                        }
                    }
                    out.y[yi(b, o, r, col)] = s;
                }
            }
        }
    }
    out
}

fn close(what: &str, got: &[f32], want: &[f64]) {
    assert_eq!(got.len(), want.len());
    let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        assert!((g as f64 - w).abs() <= 1e-5 * scale, "{what}[{i}]: oneDNN {g}, direct sum {w}");
    }
}

/// A square-kernel convolution of (batch, c_in, h, w) inputs: (c_out, kernel, stride, padding).
fn geometry(
    (batch, c_in, h, w): (usize, usize, usize, usize),
    (c_out, k, s, p): (usize, usize, usize, usize),
    bias: bool,
) -> Conv2d {
    let out = |n: usize| (n + 2 * p - k) / s + 1;
    Conv2d {
        batch,
        c_in,
        h_in: h,
        w_in: w,
        c_out,
        k_h: k,
        k_w: k,
        h_out: out(h),
        w_out: out(w),
        stride: [s, s],
        pad_begin: [p, p],
        bias,
    }
}

#[test]
fn three_passes_match_the_direct_sum() {
    if !available() {
        return;
    }
    // ResNet-18's kinds of layer, small: the stem (7×7 / 2, three channels), a 3×3 / 1, a
    // 3×3 / 2 whose last window overhangs the padding, a 1×1 / 2 shortcut; odd sizes and
    // channel counts that are not multiples of oneDNN's 16-channel blocks; with a bias.
    let cases = [
        geometry((2, 3, 23, 19), (16, 7, 2, 3), false),
        geometry((3, 16, 9, 11), (16, 3, 1, 1), false),
        geometry((2, 20, 10, 10), (36, 3, 2, 1), true),
        geometry((2, 32, 9, 9), (48, 1, 2, 0), false),
        geometry((1, 5, 6, 7), (3, 3, 1, 0), true),
    ];
    for (n, c) in cases.iter().enumerate() {
        let x = values(c.x_len(), 1 + n as u32);
        let w = values(c.w_len(), 100 + n as u32);
        let b = values(c.c_out, 200 + n as u32);
        let dy = values(c.y_len(), 300 + n as u32);
        let bias = c.bias.then_some(b.as_slice());
        let want = reference(c, &x, &w, bias, &dy);
        // One thread, both cores, and more threads than cores (oneDNN splits differently).
        for t in [1, 2, 3] {
            let y = out(dy.len(), |y| forward(c, t, &x, &w, bias, y));
            close(&format!("case {n}, {t} threads: y"), &y, &want.y);
            let dx = out(x.len(), |dx| backward_data(c, t, &w, &dy, dx));
            close(&format!("case {n}, {t} threads: dx"), &dx, &want.dx);
            let dw = out(w.len(), |dw| backward_weights(c, t, &x, &dy, dw));
            close(&format!("case {n}, {t} threads: dw"), &dw, &want.dw);
        }
    }
}

#[test]
fn same_thread_count_same_bits_and_wrong_lengths_are_errors() {
    if !available() {
        return;
    }
    let c = geometry((4, 64, 14, 14), (64, 3, 1, 1), false);
    let x = values(c.x_len(), 7);
    let dy = values(c.y_len(), 8);
    let run = |threads| out(c.w_len(), |dw| backward_weights(&c, threads, &x, &dy, dw));
    let first = run(2);
    assert!(first.iter().any(|&v| v != 0.0));
    for _ in 0..3 {
        assert_eq!(
            run(2).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            first.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    let mut short = vec![MaybeUninit::new(0.0f32); 10];
    let err = forward(&c, 2, &x, &values(c.w_len(), 9), None, &mut short).unwrap_err();
    assert!(err.to_string().contains("y has 10 elements"), "{err}");
}
