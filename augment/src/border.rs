//! Border handling shared by the blurs: OpenCV's default `BORDER_REFLECT_101` (`gfedcb|abcdefgh|gfedcba`),
//! so a blurred image has no dark frame and a constant image stays constant up to its edges.

/// The source index a virtual index `i` (possibly outside `0..n`) reads under reflect-101.
/// Works for any offset, also when the kernel is wider than the image (repeated reflection).
#[inline]
pub fn reflect101(i: isize, n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let m = i.rem_euclid(period);
    if m < n as isize { m as usize } else { (period - m) as usize }
}

/// A row of RGB8 pixels with `pad` reflected pixels on each side, written into `out`
/// (resized to `3 * (width + 2 * pad)` bytes).
pub fn pad_row_rgb(row: &[u8], pad: usize, out: &mut Vec<u8>) {
    let width = row.len() / 3;
    out.clear();
    out.resize(3 * (width + 2 * pad), 0);
    out[3 * pad..3 * (pad + width)].copy_from_slice(row);
    for j in 0..pad {
        let left = reflect101(j as isize - pad as isize, width);
        let right = reflect101((width + j) as isize, width);
        out[3 * j..3 * j + 3].copy_from_slice(&row[3 * left..3 * left + 3]);
        let dst = 3 * (pad + width + j);
        out[dst..dst + 3].copy_from_slice(&row[3 * right..3 * right + 3]);
    }
}

/// Round real weights to integers that sum to exactly `total` (largest-remainder rounding), so a
/// fixed-point kernel preserves the mean of the image exactly: a constant image stays constant.
pub fn quantize_weights(weights: &[f64], total: u32) -> Vec<u32> {
    let sum: f64 = weights.iter().sum();
    let scaled: Vec<f64> = weights.iter().map(|w| w / sum * f64::from(total)).collect();
    let mut q: Vec<u32> = scaled.iter().map(|s| s.floor() as u32).collect();
    let mut missing = total as i64 - q.iter().map(|&v| i64::from(v)).sum::<i64>();
    // Hand the missing units to the largest fractional parts; ties broken by index (deterministic).
    let mut order: Vec<usize> = (0..q.len()).collect();
    order.sort_by(|&a, &b| {
        let fa = scaled[a] - scaled[a].floor();
        let fb = scaled[b] - scaled[b].floor();
        fb.total_cmp(&fa).then(a.cmp(&b))
    });
    let mut k = 0;
    while missing > 0 && !order.is_empty() {
        q[order[k % order.len()]] += 1;
        missing -= 1;
        k += 1;
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv_pattern() {
        // gfedcb|abcdefgh|gfedcba for n = 8
        let got: Vec<usize> = (-6..14).map(|i| reflect101(i, 8)).collect();
        assert_eq!(got, vec![6, 5, 4, 3, 2, 1, 0, 1, 2, 3, 4, 5, 6, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(reflect101(-5, 1), 0);
        // Kernel wider than the image: keeps bouncing.
        assert_eq!((-4..7).map(|i| reflect101(i, 3)).collect::<Vec<_>>(), vec![0, 1, 2, 1, 0, 1, 2, 1, 0, 1, 2]);
    }

    #[test]
    fn quantized_weights_sum_exactly() {
        let w = [0.1, 0.2, 0.3, 0.4, 1.0 / 3.0];
        let q = quantize_weights(&w, 1 << 16);
        assert_eq!(q.iter().sum::<u32>(), 1 << 16);
        let s: f64 = w.iter().sum();
        for (a, b) in w.iter().zip(&q) {
            assert!((a / s * 65536.0 - f64::from(*b)).abs() < 1.0);
        }
    }
}
