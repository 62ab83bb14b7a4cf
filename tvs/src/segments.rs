//! Stage 1 of TVS: line segments from the grey image (LSD, via `lsdetect`), then the filters that
//! keep only segments that can belong to the corridor's direction.
//!
//! Why these filters: in a corridor photograph the lines parallel to the corridor (floor–wall,
//! ceiling–wall edges, door tops, skirting, ceiling-light sides) are oblique in the image, while
//! door frames, wall corners and people are (near-)vertical and the lateral edges (door thresholds,
//! ceiling tiles, the end wall, JPEG block borders) are (near-)horizontal. Dropping both families
//! before any VP voting removes the two strongest distractor vanishing points of real images
//! (the vertical one at infinity and the lateral ones far outside the frame) at almost no cost.

use super::TvsConfig;
use image::RgbImage;

/// A filtered segment with the quantities the VP stage needs precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seg {
    /// Endpoints `[u1, v1, u2, v2]` in input-image pixels.
    pub ends: [f64; 4],
    /// Length in pixels.
    pub len: f64,
    /// Midpoint (u, v).
    pub mid: [f64; 2],
    /// Unit direction (u, v), from the first endpoint to the second.
    pub dir: [f64; 2],
}

impl Seg {
    /// `None` for a zero-length or non-finite segment.
    pub fn new(ends: [f64; 4]) -> Option<Self> {
        if !ends.iter().all(|c| c.is_finite()) {
            return None;
        }
        let (du, dv) = (ends[2] - ends[0], ends[3] - ends[1]);
        let len = du.hypot(dv);
        (len > 0.0).then(|| Seg {
            ends,
            len,
            mid: [(ends[0] + ends[2]) / 2.0, (ends[1] + ends[3]) / 2.0],
            dir: [du / len, dv / len],
        })
    }

    /// Homogeneous line (a, b, c) with a·u + b·v + c = 0 and (a, b) a unit normal.
    pub fn line(&self) -> [f64; 3] {
        let n = [-self.dir[1], self.dir[0]];
        [n[0], n[1], -(n[0] * self.mid[0] + n[1] * self.mid[1])]
    }

    /// Angle from the horizontal in degrees, in [0, 90] (orientation only, no sign).
    pub fn tilt_deg(&self) -> f64 {
        self.dir[1].abs().atan2(self.dir[0].abs()).to_degrees()
    }
}

/// Rec. 601 luma weights in 1/256 (they sum to 256): integer luma without a float in the loop.
pub(crate) const REC601_256: [u32; 3] = [77, 150, 29];

/// One pixel's Rec. 601 luma, rounded, from [`REC601_256`].
pub(crate) fn luma_u8(p: [u8; 3]) -> u8 {
    let [r, g, b] = REC601_256;
    ((r * u32::from(p[0]) + g * u32::from(p[1]) + b * u32::from(p[2]) + 128) >> 8) as u8
}

/// Rec. 601 luma, averaged over k×k blocks (k = 1: every pixel), row-major, as the f64
/// samples LSD works on (lsdetect takes an f64 slice without another copy). Pixels past the
/// last whole block are dropped.
fn grey_f64(img: &RgbImage, k: u32) -> (Vec<f64>, usize, usize) {
    if k <= 1 {
        // Over the raw bytes, the three products from 256-entry tables (the same f64 values,
        // added in the same order): no integer-to-float conversion left in the loop, which
        // was 11 % of TVS's samples.
        let (w, h) = img.dimensions();
        let table = |c: f64| -> [f64; 256] { std::array::from_fn(|i| c * i as f64) };
        let (tr, tg, tb) = (table(0.299), table(0.587), table(0.114));
        let grey = img.as_raw().chunks_exact(3).map(|p| tr[p[0] as usize] + tg[p[1] as usize] + tb[p[2] as usize]);
        return (grey.collect(), w as usize, h as usize);
    }
    // Integer luma (Rec. 601 weights in 1/256: 77, 150, 29) summed per block in u32, one pass
    // over the rows; one division per output sample.
    let (w, h) = ((img.width() / k) as usize, (img.height() / k) as usize);
    let ku = k as usize;
    let raw = img.as_raw();
    let stride = img.width() as usize * 3;
    let mut acc = vec![0u32; w];
    let mut out = vec![0.0; w * h];
    let norm = 1.0 / (256.0 * f64::from(k * k));
    let [wr, wg, wb] = REC601_256;
    for oy in 0..h {
        acc.fill(0);
        for y in oy * ku..(oy + 1) * ku {
            let row = &raw[y * stride..y * stride + w * ku * 3];
            for (ox, block) in row.chunks_exact(ku * 3).enumerate() {
                let mut s = 0u32;
                for p in block.chunks_exact(3) {
                    s += wr * u32::from(p[0]) + wg * u32::from(p[1]) + wb * u32::from(p[2]);
                }
                acc[ox] += s;
            }
        }
        for (o, a) in out[oy * w..(oy + 1) * w].iter_mut().zip(&acc) {
            *o = f64::from(*a) * norm;
        }
    }
    (out, w, h)
}

/// The working scale LSD runs at: the article's 0.8 (its anti-aliasing and noise guard) for
/// small images, smaller for wide ones so a 640- or 1920-px photograph costs about what a
/// `detect_width`-px one does. Coordinates always come back in input pixels.
pub fn detect_scale(width: u32, cfg: &TvsConfig) -> f64 {
    let w = f64::from(width.max(1));
    (f64::from(cfg.detect_width.max(16)) / w).min(lsdetect::SCALE)
}

/// LSD's anti-aliased resampling (the article's: Gaussian σ = 0.6/scale, radius σ·√(2 ln 1000),
/// edge samples replicated, output pixel x taken at input pixel ⌊x/scale⌋), computing only the
/// samples the output needs: the vertical pass at the kept rows, then the horizontal pass at
/// the kept columns. The same numbers as `lsdetect`'s own (to rounding), which blurs the whole
/// image in both directions first and took four fifths of TVS's time at 640×480.
pub fn gaussian_downscale(image: &[f64], width: usize, height: usize, scale: f64) -> (Vec<f64>, usize, usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above). AVX2 without FMA: every sum is
        // rounded exactly as on the portable path, so both give the same bits.
        return unsafe { gaussian_downscale_avx2(image, width, height, scale) };
    }
    gaussian_downscale_portable(image, width, height, scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gaussian_downscale_avx2(image: &[f64], width: usize, height: usize, scale: f64) -> (Vec<f64>, usize, usize) {
    gaussian_downscale_portable(image, width, height, scale)
}

/// Outputs summed per block: 32 f64 accumulators stay in registers (eight AVX2 registers,
/// enough independent chains of adds to hide the adder's latency). A dot product per output is
/// one long dependent chain; a sweep of the row per tap spends its time storing and reloading
/// the partial sums.
const BLOCK: usize = 32;

/// `out[x] = Σᵢ kernel[i] · tap(i)[x]`, the terms added in tap order (so any block size gives
/// the same bits), `BLOCK` outputs at a time.
#[inline(always)]
fn tap_sums<'a>(out: &mut [f64], kernel: &[f64], tap: impl Fn(usize) -> &'a [f64]) {
    let whole = out.len() - out.len() % BLOCK;
    for x in (0..whole).step_by(BLOCK) {
        let mut acc = [0.0f64; BLOCK];
        for (i, &k) in kernel.iter().enumerate() {
            let r = &tap(i)[x..x + BLOCK];
            for j in 0..BLOCK {
                acc[j] += k * r[j];
            }
        }
        out[x..x + BLOCK].copy_from_slice(&acc);
    }
    for (x, o) in out.iter_mut().enumerate().skip(whole) {
        *o = kernel.iter().enumerate().fold(0.0, |a, (i, &k)| a + k * tap(i)[x]);
    }
}

#[inline(always)]
fn gaussian_downscale_portable(image: &[f64], width: usize, height: usize, scale: f64) -> (Vec<f64>, usize, usize) {
    let sigma = 0.6 / scale;
    let radius = (sigma * (2.0 * 1000f64.ln()).sqrt()).ceil() as usize;
    let mut kernel: Vec<f64> =
        (0..=2 * radius).map(|i| (-0.5 * ((i as f64 - radius as f64) / sigma).powi(2)).exp()).collect();
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    let new_w = ((width as f64 * scale).floor() as usize).max(2);
    let new_h = ((height as f64 * scale).floor() as usize).max(2);
    let cols: Vec<usize> = (0..new_w).map(|x| ((x as f64 / scale) as usize).min(width - 1)).collect();
    // The kept columns' stride when it is a whole number (640 → 320 px: 2): the horizontal pass
    // then reads the row's `step` phases (tap i of output x is phase i mod step at x + i / step)
    // with contiguous loads, as the vertical pass reads rows.
    let step = (cols[1] > 0 && cols.iter().enumerate().all(|(x, &c)| c == x * cols[1])).then_some(cols[1]);
    let mut phases: Vec<Vec<f64>> = step.map_or(Vec::new(), |s| vec![vec![0.0; (width + 2 * radius).div_ceil(s)]; s]);
    // One input row, blurred vertically, with `radius` replicated edge samples either side.
    let mut padded = vec![0.0; width + 2 * radius];
    let mut small = vec![0.0; new_w * new_h];
    for (y, out) in small.chunks_mut(new_w).enumerate() {
        let sy = ((y as f64 / scale) as usize).min(height - 1);
        let row = |i: usize| {
            let src = (sy as isize + i as isize - radius as isize).clamp(0, height as isize - 1) as usize;
            &image[src * width..(src + 1) * width]
        };
        tap_sums(&mut padded[radius..radius + width], &kernel, row);
        let (first, last) = (padded[radius], padded[radius + width - 1]);
        padded[..radius].fill(first);
        padded[radius + width..].fill(last);
        match step {
            Some(step) => {
                for (m, chunk) in padded.chunks(step).enumerate() {
                    for (phase, &v) in phases.iter_mut().zip(chunk) {
                        phase[m] = v;
                    }
                }
                tap_sums(out, &kernel, |i| &phases[i % step][i / step..]);
            }
            None => {
                for (o, &c) in out.iter_mut().zip(&cols) {
                    *o = kernel.iter().zip(&padded[c..]).fold(0.0, |a, (&k, &v)| a + k * v);
                }
            }
        }
    }
    (small, new_w, new_h)
}

/// Every LSD segment of the image, longest first, in input-image pixels.
///
/// A photograph many times wider than `detect_width` is first box-averaged by an integer
/// factor (to at least twice `detect_width`): LSD's own Gaussian pre-filter then works on a
/// small image, so a 12-megapixel photo costs little more than a VGA one. The Gaussian
/// resampling itself is [`gaussian_downscale`] (LSD then runs at scale 1 on its output).
pub fn detect(img: &RgbImage, cfg: &TvsConfig) -> Vec<[f64; 4]> {
    let k = (img.width() / (2 * cfg.detect_width.max(16))).max(1);
    let (grey, w, h) = grey_f64(img, k);
    let kf = f64::from(k);
    let scale = detect_scale(w as u32, cfg);
    let (mut small, sw, sh, back) = if scale < 1.0 && w >= 3 && h >= 3 {
        let (s, sw, sh) = gaussian_downscale(&grey, w, h, scale);
        (s, sw, sh, kf / scale)
    } else {
        (grey, w, h, kf)
    };
    if cfg.grey_gain != 1.0 {
        small.iter_mut().for_each(|v| *v = (*v * cfg.grey_gain).min(255.0));
    }
    // The buffer length always matches w·h here, so the size error cannot happen.
    match lsdetect::detect(&small, sw, sh, 1.0) {
        Ok(segs) => segs.iter().map(|s| [s.x1 * back, s.y1 * back, s.x2 * back, s.y2 * back]).collect(),
        Err(_) => Vec::new(),
    }
}

/// Keep the segments that can vote for the corridor direction: long enough (relative to the
/// image diagonal, so the rule is resolution-free) and neither near-vertical nor
/// near-horizontal. At most `cfg.max_segments`, longest first.
pub fn filter(raw: &[[f64; 4]], width: u32, height: u32, cfg: &TvsConfig) -> Vec<Seg> {
    let diag = f64::from(width).hypot(f64::from(height));
    let min_len = cfg.min_length_frac * diag;
    let mut out: Vec<Seg> = raw
        .iter()
        .filter_map(|&e| Seg::new(e))
        .filter(|s| s.len >= min_len)
        .filter(|s| {
            let t = s.tilt_deg();
            t >= cfg.horizontal_reject_deg && t <= 90.0 - cfg.vertical_reject_deg
        })
        .collect();
    out.sort_by(|a, b| b.len.total_cmp(&a.len));
    out.truncate(cfg.max_segments);
    out
}

/// The segments of every orientation long enough to count (the Manhattan search needs the
/// vertical and lateral families the voting filter drops), at most `cfg.manhattan_segments`,
/// longest first.
pub fn filter_any(raw: &[[f64; 4]], width: u32, height: u32, cfg: &TvsConfig) -> Vec<Seg> {
    let min_len = cfg.min_length_frac * f64::from(width).hypot(f64::from(height));
    let mut out: Vec<Seg> = raw.iter().filter_map(|&e| Seg::new(e)).filter(|s| s.len >= min_len).collect();
    out.sort_by(|a, b| b.len.total_cmp(&a.len));
    out.truncate(cfg.manhattan_segments);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn filter_drops_short_vertical_and_horizontal_segments() {
        let cfg = TvsConfig::default();
        // 320×240: diagonal 400, so the default minimum length is 0.02·400 = 8 px.
        let raw = [
            [0.0, 0.0, 100.0, 60.0],    // oblique, 31°: kept
            [0.0, 0.0, 6.0, 4.0],       // oblique but 7.2 px: dropped
            [10.0, 0.0, 12.0, 100.0],   // 88.9°: near-vertical, dropped
            [0.0, 50.0, 100.0, 51.0],   // 0.6°: near-horizontal, dropped
            [50.0, 200.0, 20.0, 150.0], // 59°, 58 px: kept
        ];
        let kept = filter(&raw, 320, 240, &cfg);
        assert_eq!(kept.len(), 2);
        // Longest first.
        assert_eq!(kept[0].ends, raw[0]);
        assert_eq!(kept[1].ends, raw[4]);
        assert!((kept[0].tilt_deg() - (60.0_f64 / 100.0).atan().to_degrees()).abs() < 1e-12);
    }

    /// The separable, sample-only resampling against the 2-D sum written out directly: every
    /// output is Σᵢⱼ kᵢ kⱼ · image[clamp(⌊y/s⌋ + i − r)][clamp(⌊x/s⌋ + j − r)].
    /// Sizes and scales that take every path: 150 px at 0.5 (whole stride 2, whole blocks of
    /// outputs and a remainder), 0.25 (stride 4), 0.8 and 0.37 (no whole stride: the per-sample
    /// sums), and 37 px (fewer outputs than one block).
    #[test]
    fn gaussian_downscale_matches_the_direct_two_dimensional_sum() {
        for (w, h, scales) in [(37usize, 23usize, &[0.5, 0.8, 0.37][..]), (150, 21, &[0.5, 0.25, 0.8])] {
            check_downscale(w, h, scales);
        }
    }

    fn check_downscale(w: usize, h: usize, scales: &[f64]) {
        let img: Vec<f64> = (0..w * h).map(|i| ((i * 7919) % 251) as f64).collect();
        for &scale in scales {
            let (got, nw, nh) = gaussian_downscale(&img, w, h, scale);
            let sigma = 0.6 / scale;
            let r = (sigma * (2.0 * 1000f64.ln()).sqrt()).ceil() as isize;
            let k: Vec<f64> = (-r..=r).map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp()).collect();
            let tot: f64 = k.iter().sum();
            assert_eq!((nw, nh), ((w as f64 * scale) as usize, (h as f64 * scale) as usize));
            for y in 0..nh {
                for x in 0..nw {
                    let (cy, cx) = ((y as f64 / scale) as isize, (x as f64 / scale) as isize);
                    let mut want = 0.0;
                    for (i, ki) in k.iter().enumerate() {
                        for (j, kj) in k.iter().enumerate() {
                            let yy = (cy + i as isize - r).clamp(0, h as isize - 1) as usize;
                            let xx = (cx + j as isize - r).clamp(0, w as isize - 1) as usize;
                            want += ki * kj * img[yy * w + xx];
                        }
                    }
                    want /= tot * tot;
                    assert!((got[y * nw + x] - want).abs() < 1e-9, "{w}×{h} scale {scale} ({x}, {y})");
                }
            }
            // The AVX2 build of the loops (taken on this CPU when it has AVX2) gives the portable
            // build's bits: no FMA, the same order of adds.
            let portable = gaussian_downscale_portable(&img, w, h, scale).0;
            assert!(got.iter().zip(&portable).all(|(a, b)| a.to_bits() == b.to_bits()), "{w}×{h} scale {scale}");
        }
    }

    /// The table-driven luma is the Rec. 601 formula, to the bit.
    #[test]
    fn grey_is_rec601_luma_to_the_bit() {
        let img = RgbImage::from_fn(23, 7, |u, v| Rgb([(u * 11 + v) as u8, (v * 37 + u * 3) as u8, (u * v * 5) as u8]));
        let (g, w, h) = grey_f64(&img, 1);
        assert_eq!((w, h), (23, 7));
        for (p, got) in img.pixels().zip(&g) {
            let want = 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]);
            assert_eq!(got.to_bits(), want.to_bits(), "{p:?}");
        }
    }

    #[test]
    fn line_contains_both_endpoints() {
        let s = Seg::new([3.0, 4.0, 40.0, -7.0]).unwrap();
        let l = s.line();
        for (u, v) in [(3.0, 4.0), (40.0, -7.0)] {
            assert!((l[0] * u + l[1] * v + l[2]).abs() < 1e-12);
        }
        assert!((l[0].hypot(l[1]) - 1.0).abs() < 1e-15);
        assert!(Seg::new([1.0, 1.0, 1.0, 1.0]).is_none());
        assert!(Seg::new([f64::NAN, 1.0, 2.0, 1.0]).is_none());
    }

    #[test]
    fn lsd_finds_a_drawn_oblique_edge_in_input_pixels() {
        // A half-plane below the line v = 40 + 0.5·u on a 200×150 image: one step edge at 26.6°.
        let img = RgbImage::from_fn(200, 150, |u, v| {
            if f64::from(v) + 0.5 > 40.0 + 0.5 * (f64::from(u) + 0.5) {
                Rgb([200, 200, 200])
            } else {
                Rgb([40, 40, 40])
            }
        });
        let segs = filter(&detect(&img, &TvsConfig::default()), 200, 150, &TvsConfig::default());
        let s = segs.first().expect("the edge is found");
        assert!(s.len > 150.0, "{s:?}");
        assert!((s.tilt_deg() - 0.5_f64.atan().to_degrees()).abs() < 1.0, "{s:?}");
        // Its midpoint lies on the drawn edge (within a pixel).
        assert!((s.mid[1] - (40.0 + 0.5 * s.mid[0])).abs() < 1.0, "{s:?}");

        // The same edge on a 1600×1200 image (box-averaged by 2 before LSD): still in input
        // pixels, within a few input pixels of the drawn line.
        let big = RgbImage::from_fn(1600, 1200, |u, v| {
            if f64::from(v) + 0.5 > 320.0 + 0.5 * (f64::from(u) + 0.5) {
                Rgb([200, 200, 200])
            } else {
                Rgb([40, 40, 40])
            }
        });
        let segs = filter(&detect(&big, &TvsConfig::default()), 1600, 1200, &TvsConfig::default());
        let s = segs.first().expect("the edge is found");
        assert!(s.len > 1200.0, "{s:?}");
        assert!((s.mid[1] - (320.0 + 0.5 * s.mid[0])).abs() < 3.0, "{s:?}");
    }
}
