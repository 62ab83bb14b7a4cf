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

/// Rec. 601 luma, averaged over k×k blocks (k = 1: every pixel), row-major, as the f64
/// samples LSD works on (lsdetect takes an f64 slice without another copy). Pixels past the
/// last whole block are dropped.
fn grey_f64(img: &RgbImage, k: u32) -> (Vec<f64>, usize, usize) {
    let luma = |p: &image::Rgb<u8>| 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]);
    if k <= 1 {
        let (w, h) = img.dimensions();
        return (img.pixels().map(luma).collect(), w as usize, h as usize);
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
    for oy in 0..h {
        acc.fill(0);
        for y in oy * ku..(oy + 1) * ku {
            let row = &raw[y * stride..y * stride + w * ku * 3];
            for (ox, block) in row.chunks_exact(ku * 3).enumerate() {
                let mut s = 0u32;
                for p in block.chunks_exact(3) {
                    s += 77 * u32::from(p[0]) + 150 * u32::from(p[1]) + 29 * u32::from(p[2]);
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

/// Every LSD segment of the image, longest first, in input-image pixels.
///
/// An image at least twice `detect_width` wide is first box-averaged by the integer factor k
/// that brings it nearest `detect_width` from above (k = 2 for a 640-px image at the default
/// 320), and LSD then runs on that at scale ≤ 1. The k×k box is the anti-aliasing filter
/// (it averages k² samples, so the sensor noise's σ drops by k as well); LSD's own Gaussian
/// resampling, in f64 over the full-resolution image, was 80 % of TVS's time, the box in one
/// pass over the bytes costs a twentieth of it. Smaller images keep the article's 0.8 scale.
pub fn detect(img: &RgbImage, cfg: &TvsConfig) -> Vec<[f64; 4]> {
    let target = cfg.detect_width.max(16);
    let (k, boxed) = if cfg.box_prefilter {
        ((img.width() / target).max(1), true)
    } else {
        // LSD's own Gaussian resampling (the coarse retries: on blur and JPEG blocks its wider
        // kernel keeps edges whole that a plain box would leave blocky).
        ((img.width() / (2 * target)).max(1), false)
    };
    let (grey, w, h) = grey_f64(img, k);
    let kf = f64::from(k);
    let scale =
        if k == 1 || !boxed { detect_scale(w as u32, cfg) } else { (f64::from(target) / w as f64).min(1.0) };
    // The buffer length always matches w·h here, so the size error cannot happen.
    match lsdetect::detect(&grey, w, h, scale) {
        Ok(segs) => segs.iter().map(|s| [s.x1 * kf, s.y1 * kf, s.x2 * kf, s.y2 * kf]).collect(),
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
