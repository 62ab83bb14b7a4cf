//! A small CPU inference engine for the folded networks: activations stay channels-last (NHWC)
//! from the first layer to the last, every convolution is one im2col + one multithreaded GEMM
//! (the `gemm` crate burn's flex backend also uses; its AVX-512 kernels where the CPU has them,
//! chosen at run time, else AVX2) followed by one fused pass that adds the folded bias — and, in
//! residual blocks, the shortcut — and applies ReLU. Weights are re-laid-out once, at load; the
//! im2col buffer is reused between layers and never cleared; outputs are never zero-filled.
//!
//! Why not burn's conv at inference: at batch 1 its convolution converts NCHW → NHWC and
//! re-flattens the weights on every call, and it parallelises over 512-pixel output tiles, so
//! layer3/layer4 (196 and 49 pixels) run on one thread. burn stays the reference: the tests
//! check this engine against the unfolded burn model.

use rayon::prelude::*;

/// A convolution with BN folded in, weights as `[k·k·c_in, c_out]` (rows ordered ky, kx, c).
#[derive(Debug, Clone)]
pub struct Conv {
    w: Vec<f32>,
    bias: Vec<f32>,
    c_in: usize,
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
}

/// An NHWC activation.
#[derive(Debug, Clone)]
pub struct Act {
    pub data: Vec<f32>,
    pub n: usize,
    pub h: usize,
    pub w: usize,
    pub c: usize,
}

impl Conv {
    /// From PyTorch/burn layout `[c_out, c_in, k, k]` weights and a bias.
    pub fn new(w_oihw: &[f32], bias: Vec<f32>, c_out: usize, c_in: usize, k: usize, stride: usize, pad: usize) -> Self {
        let kk = k * k * c_in;
        let mut w = vec![0f32; kk * c_out];
        for o in 0..c_out {
            for i in 0..c_in {
                for ky in 0..k {
                    for kx in 0..k {
                        w[((ky * k + kx) * c_in + i) * c_out + o] = w_oihw[((o * c_in + i) * k + ky) * k + kx];
                    }
                }
            }
        }
        Conv { w, bias, c_in, c_out, k, stride, pad }
    }

    fn out_size(&self, s: usize) -> usize {
        (s + 2 * self.pad - self.k) / self.stride + 1
    }

    /// conv(x) + bias (+ `residual`), then ReLU if `relu`. `col` is scratch, reused.
    ///
    /// GEMM writes the output without reading it (no zero-fill, no pre-load pass), then one
    /// fused epilogue pass adds the folded bias and the shortcut and applies ReLU: one pass over
    /// the output instead of three (pre-load, GEMM read-back, ReLU).
    pub fn forward(&self, x: &Act, residual: Option<&Act>, relu: bool, col: &mut Vec<f32>) -> Act {
        assert_eq!(x.c, self.c_in, "conv input channels");
        let (oh, ow) = (self.out_size(x.h), self.out_size(x.w));
        let m = x.n * oh * ow;
        let kk = self.k * self.k * self.c_in;
        let co = self.c_out;
        if let Some(r) = residual {
            assert_eq!(r.data.len(), m * co, "residual shape");
        }
        let pointwise = self.k == 1 && self.stride == 1 && self.pad == 0;
        let lhs: &[f32] = if pointwise {
            &x.data
        } else {
            // im2col writes every element, so the buffer only grows (zeroed once), never cleared.
            if col.len() < m * kk {
                col.resize(m * kk, 0.0);
            }
            self.im2col(x, oh, ow, &mut col[..m * kk]);
            &col[..m * kk]
        };
        let mut out: Vec<f32> = Vec::with_capacity(m * co);
        // SAFETY: lhs is [m, kk], w is [kk, co], out's allocation holds [m, co], all row-major.
        // With read_dst = false GEMM only writes dst, every one of its m·co elements, so the
        // length is set after it has written them.
        unsafe {
            gemm::gemm(
                m,
                co,
                kk,
                out.as_mut_ptr(),
                1,
                co as isize,
                false,
                lhs.as_ptr(),
                1,
                kk as isize,
                self.w.as_ptr(),
                1,
                co as isize,
                0.0,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::Rayon(rayon::current_num_threads()),
            );
            out.set_len(m * co);
        }
        // Rows per task: enough work to amortise the task, at least one task per thread.
        let rows = (m / (4 * rayon::current_num_threads()).max(1)).clamp(1, 256);
        let bias = &self.bias;
        match residual {
            Some(r) => out.par_chunks_mut(rows * co).zip(r.data.par_chunks(rows * co)).for_each(|(o, r)| {
                for (o, r) in o.chunks_exact_mut(co).zip(r.chunks_exact(co)) {
                    epilogue(o, bias, Some(r), relu);
                }
            }),
            None => out.par_chunks_mut(rows * co).for_each(|o| {
                for o in o.chunks_exact_mut(co) {
                    epilogue(o, bias, None, relu);
                }
            }),
        }
        Act { data: out, n: x.n, h: oh, w: ow, c: co }
    }

    fn im2col(&self, x: &Act, oh: usize, ow: usize, col: &mut [f32]) {
        let (k, s, p, c) = (self.k, self.stride, self.pad as isize, x.c);
        let kk = k * k * c;
        col.par_chunks_mut(kk).enumerate().for_each(|(row, dst)| {
            let b = row / (oh * ow);
            let oy = (row / ow) % oh;
            let ox = row % ow;
            for ky in 0..k {
                let iy = (oy * s + ky) as isize - p;
                for kx in 0..k {
                    let ix = (ox * s + kx) as isize - p;
                    let d = &mut dst[(ky * k + kx) * c..(ky * k + kx + 1) * c];
                    if iy < 0 || ix < 0 || iy >= x.h as isize || ix >= x.w as isize {
                        d.fill(0.0);
                    } else {
                        let src = ((b * x.h + iy as usize) * x.w + ix as usize) * c;
                        d.copy_from_slice(&x.data[src..src + c]);
                    }
                }
            }
        });
    }
}

/// One output row: `o = o + bias (+ r)`, then `max(o, 0)` when `relu` (a loop the compiler
/// vectorises; branches hoisted out of it).
#[inline]
fn epilogue(o: &mut [f32], bias: &[f32], r: Option<&[f32]>, relu: bool) {
    match (r, relu) {
        (Some(r), true) => o.iter_mut().zip(bias).zip(r).for_each(|((o, b), r)| *o = (*o + b + r).max(0.0)),
        (Some(r), false) => o.iter_mut().zip(bias).zip(r).for_each(|((o, b), r)| *o += b + r),
        (None, true) => o.iter_mut().zip(bias).for_each(|(o, b)| *o = (*o + b).max(0.0)),
        (None, false) => o.iter_mut().zip(bias).for_each(|(o, b)| *o += b),
    }
}

/// 3×3 max pooling, stride 2, padding 1 (ResNet's stem); padding never wins (−∞).
pub fn max_pool_3x3_s2(x: &Act) -> Act {
    let (oh, ow) = ((x.h + 2 - 3) / 2 + 1, (x.w + 2 - 3) / 2 + 1);
    let c = x.c;
    let mut out = vec![f32::NEG_INFINITY; x.n * oh * ow * c];
    out.par_chunks_mut(c).enumerate().for_each(|(row, dst)| {
        let b = row / (oh * ow);
        let oy = (row / ow) % oh;
        let ox = row % ow;
        for ky in 0..3 {
            let iy = (oy * 2 + ky) as isize - 1;
            if iy < 0 || iy >= x.h as isize {
                continue;
            }
            for kx in 0..3 {
                let ix = (ox * 2 + kx) as isize - 1;
                if ix < 0 || ix >= x.w as isize {
                    continue;
                }
                let src = ((b * x.h + iy as usize) * x.w + ix as usize) * c;
                for (d, v) in dst.iter_mut().zip(&x.data[src..src + c]) {
                    *d = d.max(*v);
                }
            }
        }
    });
    Act { data: out, n: x.n, h: oh, w: ow, c }
}

/// Adaptive average pooling to `g × g` (PyTorch's bins: ⌊i·H/g⌋ .. ⌈(i+1)·H/g⌉), flattened in
/// NCHW order (c, y, x) — the order burn's and PyTorch's `flatten` feed the linear head.
pub fn adaptive_avg_pool_flat(x: &Act, g: usize) -> Vec<f32> {
    let c = x.c;
    let mut out = vec![0f32; x.n * c * g * g];
    for b in 0..x.n {
        for gy in 0..g {
            let (y0, y1) = (gy * x.h / g, ((gy + 1) * x.h).div_ceil(g));
            for gx in 0..g {
                let (x0, x1) = (gx * x.w / g, ((gx + 1) * x.w).div_ceil(g));
                let count = ((y1 - y0) * (x1 - x0)) as f32;
                let mut acc = vec![0f32; c];
                for iy in y0..y1 {
                    for ix in x0..x1 {
                        let src = ((b * x.h + iy) * x.w + ix) * c;
                        for (a, v) in acc.iter_mut().zip(&x.data[src..src + c]) {
                            *a += v;
                        }
                    }
                }
                for (ch, a) in acc.iter().enumerate() {
                    out[b * c * g * g + ch * g * g + gy * g + gx] = a / count;
                }
            }
        }
    }
    out
}

/// `[n, d]` features × `[d, o]` weight (burn's Linear layout) + bias.
pub fn linear(x: &[f32], n: usize, w: &[f32], bias: &[f32]) -> Vec<f32> {
    let o = bias.len();
    let d = w.len() / o;
    let mut out = Vec::with_capacity(n * o);
    for b in 0..n {
        for j in 0..o {
            let mut acc = f64::from(bias[j]);
            for i in 0..d {
                acc += f64::from(x[b * d + i]) * f64::from(w[i * o + j]);
            }
            out.push(acc as f32);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conv_by_hand() {
        // 1 image 3×3×1, values 1..9; 3×3 kernel of ones, pad 1, stride 2, bias 0.5:
        // outputs at (0,0): 1+2+4+5 = 12, (0,1): 2+3+5+6 = 16, (1,0): 4+5+7+8 = 24,
        // (1,1): 5+6+8+9 = 28, each + 0.5.
        let x = Act { data: (1..=9).map(|v| v as f32).collect(), n: 1, h: 3, w: 3, c: 1 };
        let conv = Conv::new(&[1.0; 9], vec![0.5], 1, 1, 3, 2, 1);
        let y = conv.forward(&x, None, true, &mut Vec::new());
        assert_eq!((y.h, y.w, y.c), (2, 2, 1));
        assert_eq!(y.data, vec![12.5, 16.5, 24.5, 28.5]);
    }

    #[test]
    fn pools_by_hand() {
        let x = Act { data: (1..=16).map(|v| v as f32).collect(), n: 1, h: 4, w: 4, c: 1 };
        // 3×3/2/1 max pool of a 4×4 ramp: windows end at rows/cols {1, 3} → 6, 8, 14, 16.
        assert_eq!(max_pool_3x3_s2(&x).data, vec![6.0, 8.0, 14.0, 16.0]);
        // Adaptive 3×3 over 4 rows: bins [0,2), [1,3), [2,4).
        let p = adaptive_avg_pool_flat(&x, 3);
        assert_eq!(p[0], (1.0 + 2.0 + 5.0 + 6.0) / 4.0);
        assert_eq!(p[8], (11.0 + 12.0 + 15.0 + 16.0) / 4.0);
    }
}
