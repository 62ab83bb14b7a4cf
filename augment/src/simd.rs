//! AVX2 inner loops of the 16-bit blurs. Each is the exact integer arithmetic of its portable
//! twin in `gaussian.rs` / `motion.rs` (`pmulhuw` = `(a·w) >> 16`, wrapping `u16` adds), so both
//! paths give identical bytes; the intrinsics only spare LLVM's detour through 32-bit lanes and
//! per-byte stores. Callers check the CPU (`is_x86_feature_detected!("avx2")`); every function
//! asserts the slice bounds it relies on before touching memory.
#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

/// Gaussian horizontal pass over blocks of 16: `out[i] = mulhi(c, w0) + Σ_k mulhi(a + b, w_k)`
/// with `c = wide[3r + i]`, `a/b = wide[3r + i ∓ 3k]`. Returns how many outputs it wrote.
#[target_feature(enable = "avx2")]
pub fn gaussian_h(wide: &[u16], w: &[u16], r: usize, out: &mut [u16]) -> usize {
    let n = out.len() / 16 * 16;
    assert!(wide.len() >= n + 6 * r && w.len() == r + 1);
    let c0 = 3 * r;
    let ws: Vec<__m256i> = w.iter().map(|&v| _mm256_set1_epi16(v as i16)).collect();
    let p = wide.as_ptr();
    let mut i = 0;
    while i < n {
        // SAFETY: i + 16 ≤ n and every read index is < c0 + i + 3r + 16 ≤ n + 6r ≤ wide.len();
        // the write index i + 16 ≤ n ≤ out.len().
        unsafe {
            let c = _mm256_loadu_si256(p.add(c0 + i) as *const __m256i);
            let mut acc = _mm256_mulhi_epu16(c, ws[0]);
            for (k, wk) in ws.iter().enumerate().skip(1) {
                let a = _mm256_loadu_si256(p.add(c0 + i - 3 * k) as *const __m256i);
                let b = _mm256_loadu_si256(p.add(c0 + i + 3 * k) as *const __m256i);
                acc = _mm256_add_epi16(acc, _mm256_mulhi_epu16(_mm256_add_epi16(a, b), *wk));
            }
            _mm256_storeu_si256(out.as_mut_ptr().add(i) as *mut __m256i, acc);
        }
        i += 16;
    }
    n
}

/// Gaussian vertical pass over blocks of 32 outputs: rows `rows[0..=2r]` (offsets into `ring`,
/// each `n` long), `out = min(255, (round + mulhi(c, w0) + Σ mulhi(a + b, w_k)) >> 7)`.
#[target_feature(enable = "avx2")]
pub fn gaussian_v(ring: &[u16], rows: &[usize], n: usize, w: &[u16], r: usize, round: u16, out: &mut [u8]) -> usize {
    let m = n.min(out.len()) / 32 * 32;
    assert!(rows.len() == 2 * r + 1 && w.len() == r + 1 && rows.iter().all(|&o| o + n <= ring.len()));
    let ws: Vec<__m256i> = w.iter().map(|&v| _mm256_set1_epi16(v as i16)).collect();
    let mut i = 0;
    while i < m {
        // SAFETY: i + 32 ≤ m ≤ n, so reads end at rows[..] + n ≤ ring.len() (asserted above) and the
        // write at i + 32 ≤ out.len().
        unsafe {
            let (lo, hi) =
                (gaussian_v16(ring, rows, i, &ws, r, round), gaussian_v16(ring, rows, i + 16, &ws, r, round));
            let packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(lo, hi), 0b11_01_10_00);
            _mm256_storeu_si256(out.as_mut_ptr().add(i) as *mut __m256i, packed);
        }
        i += 32;
    }
    m
}

/// 16 lanes of [`gaussian_v`], shifted down to 0..=255 (still in u16 lanes).
///
/// # Safety
/// AVX2 present; `rows[k] + off + 16 ≤ ring.len()` for every k.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn gaussian_v16(ring: &[u16], rows: &[usize], off: usize, ws: &[__m256i], r: usize, round: u16) -> __m256i {
    let p = ring.as_ptr();
    // SAFETY: the caller guarantees the bounds.
    unsafe {
        let c = _mm256_loadu_si256(p.add(rows[r] + off) as *const __m256i);
        let mut acc = _mm256_add_epi16(_mm256_set1_epi16(round as i16), _mm256_mulhi_epu16(c, ws[0]));
        for (k, wk) in ws.iter().enumerate().skip(1) {
            let a = _mm256_loadu_si256(p.add(rows[r - k] + off) as *const __m256i);
            let b = _mm256_loadu_si256(p.add(rows[r + k] + off) as *const __m256i);
            acc = _mm256_add_epi16(acc, _mm256_mulhi_epu16(_mm256_add_epi16(a, b), *wk));
        }
        _mm256_srli_epi16(acc, 7)
    }
}

/// Motion blur row over blocks of 32 outputs: `out = min(255, (round + Σ mulhi(ring[off + i], w)) >> 8)`.
#[target_feature(enable = "avx2")]
pub fn motion_row(ring: &[u16], taps: &[(usize, u16)], round: u16, out: &mut [u8]) -> usize {
    let m = out.len() / 32 * 32;
    assert!(taps.iter().all(|&(o, _)| o + m <= ring.len()));
    let ws: Vec<(usize, __m256i)> = taps.iter().map(|&(o, w)| (o, _mm256_set1_epi16(w as i16))).collect();
    let p = ring.as_ptr();
    let mut i = 0;
    while i < m {
        // SAFETY: every read is at off + i + 32 ≤ off + m ≤ ring.len() (asserted), the write at i + 32 ≤ m.
        unsafe {
            let mut lo = _mm256_set1_epi16(round as i16);
            let mut hi = lo;
            for &(off, wv) in &ws {
                let a = _mm256_loadu_si256(p.add(off + i) as *const __m256i);
                let b = _mm256_loadu_si256(p.add(off + i + 16) as *const __m256i);
                lo = _mm256_add_epi16(lo, _mm256_mulhi_epu16(a, wv));
                hi = _mm256_add_epi16(hi, _mm256_mulhi_epu16(b, wv));
            }
            let (lo, hi) = (_mm256_srli_epi16(lo, 8), _mm256_srli_epi16(hi, 8));
            let packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(lo, hi), 0b11_01_10_00);
            _mm256_storeu_si256(out.as_mut_ptr().add(i) as *mut __m256i, packed);
        }
        i += 32;
    }
    m
}
