//! Stage 2 of TVS: the corridor's vanishing point from the filtered segments.
//!
//! 1. **Hypotheses**: every pair of the `hypothesis_segments` longest remaining segments
//!    (exhaustive RANSAC: deterministic, and a superset of what random sampling would draw from
//!    the segments that matter), intersected in homogeneous coordinates so a VP at infinity is an
//!    ordinary value.
//! 2. **Score** of a hypothesis p: Σ length·(1 − (sin α / sin α_max)²) over the segments whose
//!    angle α to the line joining their midpoint to p is below `inlier_deg` (length-weighted,
//!    angle-based, Tukey-shaped so near-misses count little), and only segments that end before
//!    p: the image of a finite 3-D segment never contains its own vanishing point.
//! 3. **Refinement**: least squares on the inliers ([`vp_from_segments`]), re-gathering inliers
//!    at the refined point, three rounds.
//! 4. **Candidates**: sequential RANSAC — remove the winner's inliers, repeat — gives up to
//!    `max_candidates` VPs, each needing `min_lines` distinct lines and `min_support_frac` of the
//!    image diagonal in summed inlier length.
//! 5. **Choice** ([`choose`]): the corridor's direction is not simply the most populated VP. It
//!    is the one whose lines come from both the ceiling–wall edges (above it) and the floor–wall
//!    edges (below it), and it lies near the horizon band (camera roughly level). A floor-tile
//!    or stair VP has lines on one side only; a clutter VP lies anywhere. The score is support ×
//!    above/below balance × a weak horizon prior on v. No term depends on u, so a corridor whose
//!    VP is outside the frame left or right still wins over clutter inside it, and the image is
//!    then (correctly) NIL rather than answered with a wrong VP.

use super::TvsConfig;
use super::segments::Seg;
use corridor_core::camera::Pixel;
use corridor_core::geometry::vp_from_segments;

/// The balance term of a candidate whose lines all lie on one side of it, before normalisation.
const BALANCE_FLOOR: f64 = 0.2;

/// A candidate vanishing point and the segments that support it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Homogeneous (x, y, w); the pixel is (x/w, y/w), at infinity when w = 0.
    pub h: [f64; 3],
    /// Indices (into the filtered segments) of the inliers.
    pub inliers: Vec<usize>,
    /// Σ length · weight over the inliers.
    pub support: f64,
    /// Support from inliers whose midpoint lies above / below the VP.
    pub above: f64,
    pub below: f64,
    /// Number of distinct lines among the inliers (collinear fragments count once).
    pub lines: usize,
    /// The choice score (see module docs).
    pub score: f64,
}

impl Candidate {
    /// The VP in pixels, `None` at (or numerically near) infinity.
    pub fn pixel(&self) -> Option<Pixel> {
        to_pixel(self.h)
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Pixel of a homogeneous point; `None` when it is farther than 10⁹ px (a VP at infinity).
pub fn to_pixel(h: [f64; 3]) -> Option<Pixel> {
    let scale = h[0].abs().max(h[1].abs());
    if h[2] == 0.0 || scale > 1e9 * h[2].abs() {
        return None;
    }
    let p = Pixel::new(h[0] / h[2], h[1] / h[2]);
    p.is_finite().then_some(p)
}

/// Inlier weight of segment `s` for the homogeneous point `h`, in [0, 1]; 0 for an outlier.
pub fn weight(s: &Seg, h: [f64; 3], sin_max: f64) -> f64 {
    // Direction from the midpoint towards h (valid for points at infinity too).
    let d = [h[0] - s.mid[0] * h[2], h[1] - s.mid[1] * h[2]];
    let dn = d[0].hypot(d[1]);
    if dn == 0.0 {
        return 0.0;
    }
    let sin_a = (d[0] * s.dir[1] - d[1] * s.dir[0]).abs() / dn;
    if sin_a >= sin_max {
        return 0.0;
    }
    // The VP must lie beyond the segment's ends (a small tolerance for LSD's ragged ends).
    if let Some(p) = to_pixel(h) {
        let t = (p.u - s.mid[0]) * s.dir[0] + (p.v - s.mid[1]) * s.dir[1];
        if t.abs() < s.len / 2.0 - (0.1 * s.len).max(2.0) {
            return 0.0;
        }
    }
    let r = sin_a / sin_max;
    1.0 - r * r
}

fn support_of(segs: &[Seg], pool: &[usize], h: [f64; 3], sin_max: f64) -> f64 {
    pool.iter().map(|&i| segs[i].len * weight(&segs[i], h, sin_max)).sum()
}

fn inliers_of(segs: &[Seg], pool: &[usize], h: [f64; 3], sin_max: f64) -> Vec<usize> {
    pool.iter().copied().filter(|&i| weight(&segs[i], h, sin_max) > 0.0).collect()
}

/// Least-squares refinement on the inliers, re-gathering them each round. Keeps the previous
/// point when the inliers are (numerically) parallel: their VP is at infinity.
pub fn refine(segs: &[Seg], pool: &[usize], mut h: [f64; 3], sin_max: f64) -> ([f64; 3], Vec<usize>) {
    let mut inl = inliers_of(segs, pool, h, sin_max);
    for _ in 0..3 {
        let ends: Vec<[f64; 4]> = inl.iter().map(|&i| segs[i].ends).collect();
        let Ok(p) = vp_from_segments(&ends) else { break };
        let next = [p.u, p.v, 1.0];
        let next_inl = inliers_of(segs, pool, next, sin_max);
        if next_inl.len() < 2 {
            break;
        }
        let done = next_inl == inl;
        h = next;
        inl = next_inl;
        if done {
            break;
        }
    }
    (h, inl)
}

/// Distinct lines among `idx`: inliers of one VP lie on lines through it, so lines closer than
/// 0.5° (finite VP; modulo 180°: fragments on both sides of the VP are one line) or closer than
/// 2 px (VP at infinity) are one line cut in fragments.
pub(crate) fn distinct_lines(segs: &[Seg], idx: &[usize], h: [f64; 3]) -> usize {
    let finite = to_pixel(h);
    let mut keys: Vec<f64> = match finite {
        Some(p) => idx.iter().map(|&i| bearing_deg(&segs[i], p).rem_euclid(180.0)).collect(),
        None => {
            let n = [-h[1], h[0]];
            let nn = n[0].hypot(n[1]).max(f64::MIN_POSITIVE);
            idx.iter().map(|&i| (segs[i].mid[0] * n[0] + segs[i].mid[1] * n[1]) / nn).collect()
        }
    };
    let gap = if finite.is_some() { 0.5 } else { 2.0 };
    keys.sort_by(f64::total_cmp);
    if keys.is_empty() {
        return 0;
    }
    let mut n = 1 + keys.windows(2).filter(|w| w[1] - w[0] > gap).count();
    // Orientations wrap at 180°: the first and last may be one line.
    if finite.is_some() && n > 1 && keys[0] + 180.0 - keys[keys.len() - 1] <= gap {
        n -= 1;
    }
    n
}

/// The direction (degrees, −180 to 180, v down) from `p` to segment `s`'s midpoint.
fn bearing_deg(s: &Seg, p: Pixel) -> f64 {
    (s.mid[1] - p.v).atan2(s.mid[0] - p.u).to_degrees()
}

/// The smallest angle (degrees, 0–360) of a sector around `p` that holds the direction from `p`
/// to every segment's midpoint in `idx`: how widely the lines meeting at `p` come from around
/// it (0 for none or one).
pub(crate) fn spread_deg(segs: &[Seg], idx: &[usize], p: Pixel) -> f64 {
    let mut ang: Vec<f64> = idx.iter().map(|&i| bearing_deg(&segs[i], p)).collect();
    ang.sort_by(f64::total_cmp);
    let (Some(first), Some(last)) = (ang.first(), ang.last()) else { return 0.0 };
    // The largest empty sector between neighbouring directions, across the ±180° wrap too.
    let widest_gap = ang.windows(2).map(|w| w[1] - w[0]).fold(360.0 - (last - first), f64::max);
    360.0 - widest_gap
}

/// The best pair hypothesis over `pool`, by support.
fn best_hypothesis(segs: &[Seg], pool: &[usize], cfg: &TvsConfig, sin_max: f64) -> Option<[f64; 3]> {
    // `pool` is in the segments' order, longest first.
    let top: Vec<usize> = pool.iter().copied().take(cfg.hypothesis_segments).collect();
    let lines: Vec<[f64; 3]> = top.iter().map(|&i| segs[i].line()).collect();
    let mut best: Option<([f64; 3], f64)> = None;
    for a in 0..top.len() {
        for b in a + 1..top.len() {
            let h = cross(lines[a], lines[b]);
            if h.iter().all(|c| c.abs() < 1e-12) {
                continue;
            }
            // The pair itself must be consistent with the point (it lies beyond both).
            if weight(&segs[top[a]], h, sin_max) == 0.0 || weight(&segs[top[b]], h, sin_max) == 0.0 {
                continue;
            }
            let s = support_of(segs, pool, h, sin_max);
            if best.is_none_or(|(_, bs)| s > bs) {
                best = Some((h, s));
            }
        }
    }
    best.map(|(h, _)| h)
}

/// Measure a candidate at `h` with inliers `inl`: support, above/below split, lines, score.
pub fn measure(segs: &[Seg], inl: Vec<usize>, h: [f64; 3], height: u32, cfg: &TvsConfig) -> Candidate {
    let sin_max = cfg.inlier_deg.to_radians().sin();
    let (mut support, mut long_support, mut above, mut below) = (0.0, 0.0, 0.0, 0.0);
    let pixel = to_pixel(h);
    for &i in &inl {
        let s = &segs[i];
        let w = s.len * weight(s, h, sin_max);
        support += w;
        long_support += w * s.len;
        match pixel {
            Some(p) if s.mid[1] < p.v => above += w,
            Some(_) => below += w,
            None => {}
        }
    }
    let lines = distinct_lines(segs, &inl, h);
    // Above/below balance in [1/6, 1]: 1 when ceiling–wall and floor–wall edges weigh the same,
    // 1/6 for lines on one side only (a floor pattern, a staircase) — strong enough that such a
    // family needs 6× the support to beat a two-sided corridor, weak enough that a corridor
    // with an unlit, edgeless ceiling is still found.
    let balance =
        if support > 0.0 { (BALANCE_FLOOR + 2.0 * above.min(below) / support) / (1.0 + BALANCE_FLOOR) } else { 0.0 };
    // Horizon prior on v only. A VP at infinity counts as on the horizon when its direction is
    // within 20° of horizontal (a corridor seen from a strong yaw), otherwise it is no corridor.
    let horizon = match pixel {
        Some(p) => {
            let z = (p.v - f64::from(height) / 2.0) / (cfg.horizon_sigma_frac * f64::from(height));
            (-0.5 * z * z).exp()
        }
        None => {
            if h[1].abs() <= h[0].abs() * 20f64.to_radians().tan() {
                1.0
            } else {
                0.0
            }
        }
    };
    let one_sided = BALANCE_FLOOR / (1.0 + BALANCE_FLOOR);
    // Σ length²·weight: the corridor's own edges (floor–wall, ceiling–wall, skirting, light rows)
    // run across the whole image, while lateral families (tile joints, ceiling panels, door
    // thresholds) are many short lines whose lateral VP, on the horizon too, would otherwise
    // outvote it by count.
    let diag = segs.iter().map(|s| s.len).fold(1.0, f64::max);
    let score = long_support / diag * if pixel.is_some() { balance } else { one_sided } * horizon;
    Candidate { h, inliers: inl, support, above, below, lines, score }
}

/// The candidate at the point `h` (found by another search): its inliers among `segs`, measured.
pub fn candidate_at(segs: &[Seg], h: [f64; 3], height: u32, cfg: &TvsConfig) -> Candidate {
    let sin_max = cfg.inlier_deg.to_radians().sin();
    let all: Vec<usize> = (0..segs.len()).collect();
    measure(segs, inliers_of(segs, &all, h, sin_max), h, height, cfg)
}

/// A corridor seen with its VP near a side of the frame shows one wall only: its ceiling–wall
/// and floor–wall edges, long, one above and one below the VP, may be all there is. Two such
/// lines (each at least a fifth of the diagonal) are accepted as a VP without a third.
fn two_long_bracketing_lines(segs: &[Seg], c: &Candidate, width: u32, height: u32) -> bool {
    let Some(p) = c.pixel() else { return false };
    let long = 0.2 * f64::from(width).hypot(f64::from(height));
    let (mut above, mut below) = (0.0_f64, 0.0_f64);
    for &i in &c.inliers {
        let s = &segs[i];
        if s.mid[1] < p.v {
            above = above.max(s.len);
        } else {
            below = below.max(s.len);
        }
    }
    c.lines >= 2 && above >= long && below >= long
}

/// Up to `cfg.max_candidates` vanishing points by sequential RANSAC, each refined and measured.
/// Only candidates with `cfg.min_lines` distinct lines and enough support are returned.
pub fn candidates(segs: &[Seg], width: u32, height: u32, cfg: &TvsConfig) -> Vec<Candidate> {
    let sin_max = cfg.inlier_deg.to_radians().sin();
    let min_support = cfg.min_support_frac * f64::from(width).hypot(f64::from(height));
    let mut pool: Vec<usize> = (0..segs.len()).collect();
    let mut out = Vec::new();
    while out.len() < cfg.max_candidates && pool.len() >= 2 {
        let Some(h0) = best_hypothesis(segs, &pool, cfg, sin_max) else { break };
        let (h, inl) = refine(segs, &pool, h0, sin_max);
        if inl.is_empty() {
            break;
        }
        pool.retain(|i| !inl.contains(i));
        let c = measure(segs, inl, h, height, cfg);
        if c.support >= min_support && (c.lines >= cfg.min_lines || two_long_bracketing_lines(segs, &c, width, height))
        {
            out.push(c);
        } else if c.support < min_support {
            // The best remaining hypothesis is already too weak: no later one can be stronger.
            break;
        }
    }
    out
}

/// The corridor's VP among the candidates: highest score (support × balance × horizon), then
/// re-gathered and refined over *all* segments (an earlier candidate may have taken a line that
/// passes through both points).
pub fn choose(segs: &[Seg], cands: &[Candidate], height: u32, cfg: &TvsConfig) -> Option<Candidate> {
    let best = cands.iter().max_by(|a, b| a.score.total_cmp(&b.score))?;
    let sin_max = cfg.inlier_deg.to_radians().sin();
    let all: Vec<usize> = (0..segs.len()).collect();
    let (h, inl) = refine(segs, &all, best.h, sin_max);
    Some(measure(segs, inl, h, height, cfg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A segment on the ray from `vp` at angle `deg` (image convention, v down), from distance
    /// r0 to r1, perturbed in angle by `jitter_deg`.
    fn ray(vp: Pixel, deg: f64, r0: f64, r1: f64, jitter_deg: f64) -> Seg {
        let a = deg.to_radians();
        let p0 = [vp.u + r0 * a.cos(), vp.v + r0 * a.sin()];
        let b = a + jitter_deg.to_radians();
        let p1 = [p0[0] + (r1 - r0) * b.cos(), p0[1] + (r1 - r0) * b.sin()];
        Seg::new([p0[0], p0[1], p1[0], p1[1]]).unwrap()
    }

    fn sorted(mut v: Vec<Seg>) -> Vec<Seg> {
        v.sort_by(|a, b| b.len.total_cmp(&a.len));
        v
    }

    #[test]
    fn fragments_of_one_line_on_both_sides_of_the_vp_count_once() {
        let vp = Pixel::new(200.0, 100.0);
        let h = [vp.u, vp.v, 1.0];
        // One line through the VP at 20°, cut into a piece on each side (20° and 200°): one line.
        let segs = vec![ray(vp, 20.0, 10.0, 80.0, 0.0), ray(vp, 200.0, 10.0, 80.0, 0.0)];
        assert_eq!(distinct_lines(&segs, &[0, 1], h), 1);
        // Across the wrap: 179.8° and 0.1° (= 180.1°) are 0.3° apart, one line; a third at 90°.
        let segs = vec![ray(vp, 179.8, 10.0, 80.0, 0.0), ray(vp, 0.1, 10.0, 80.0, 0.0), ray(vp, 90.0, 10.0, 80.0, 0.0)];
        assert_eq!(distinct_lines(&segs, &[0, 1, 2], h), 2);
        // Two rays 30° apart on the same side: two lines.
        let segs = vec![ray(vp, 20.0, 10.0, 80.0, 0.0), ray(vp, 50.0, 10.0, 80.0, 0.0)];
        assert_eq!(distinct_lines(&segs, &[0, 1], h), 2);
    }

    #[test]
    fn spread_is_the_smallest_sector_holding_every_direction() {
        let vp = Pixel::new(200.0, 100.0);
        let at = |degs: &[f64]| {
            let segs: Vec<Seg> = degs.iter().map(|&d| ray(vp, d, 20.0, 60.0, 0.0)).collect();
            spread_deg(&segs, &(0..segs.len()).collect::<Vec<_>>(), vp)
        };
        // Worked by hand: 10°, 50° and −10° fill the sector from −10° to 50°, across 0°.
        assert!((at(&[10.0, 50.0, -10.0]) - 60.0).abs() < 1e-9);
        // Across the ±180° wrap: 170° and −170° (= 190°) are 20° apart, not 340°.
        assert!((at(&[170.0, -170.0]) - 20.0).abs() < 1e-9);
        // Three directions 120° apart: the widest gap is 120°, so 240° of the circle.
        assert!((at(&[0.0, 120.0, -120.0]) - 240.0).abs() < 1e-9);
        assert_eq!(at(&[30.0]), 0.0);
        assert_eq!(at(&[]), 0.0);
    }

    fn corridor_rays(vp: Pixel, rng: &mut ChaCha8Rng) -> Vec<Seg> {
        // Floor–wall (below, 30°..60° each side), ceiling–wall (above), door tops: 12 lines.
        let angles = [35.0, 50.0, 145.0, 128.0, -30.0, -48.0, -150.0, -135.0, 20.0, 160.0, -20.0, -160.0];
        angles
            .iter()
            .map(|&d| {
                ray(vp, d, rng.random_range(15.0..40.0), rng.random_range(90.0..160.0), rng.random_range(-0.3..0.3))
            })
            .collect()
    }

    fn clutter(n: usize, rng: &mut ChaCha8Rng) -> Vec<Seg> {
        (0..n)
            .map(|_| {
                let (u, v) = (rng.random_range(0.0..320.0), rng.random_range(0.0..240.0));
                let a: f64 = rng.random_range(0.0..std::f64::consts::PI);
                let l = rng.random_range(12.0..60.0);
                Seg::new([u, v, u + l * a.cos(), v + l * a.sin()]).unwrap()
            })
            .collect()
    }

    #[test]
    fn exact_rays_give_the_vp_to_numerical_precision() {
        let vp = Pixel::new(171.3, 104.6);
        let segs = sorted(vec![
            ray(vp, 40.0, 20.0, 150.0, 0.0),
            ray(vp, 135.0, 25.0, 140.0, 0.0),
            ray(vp, -35.0, 20.0, 120.0, 0.0),
            // Not −140°: that is the 40° ray's own line continued through the VP, one line.
            ray(vp, -150.0, 30.0, 130.0, 0.0),
        ]);
        let cfg = TvsConfig::default();
        let c = choose(&segs, &candidates(&segs, 320, 240, &cfg), 240, &cfg).unwrap();
        let p = c.pixel().unwrap();
        assert!((p.u - vp.u).abs() < 1e-6 && (p.v - vp.v).abs() < 1e-6, "{p:?}");
        assert_eq!(c.inliers.len(), 4);
        assert_eq!(c.lines, 4);
        // Two lines above, two below, equal lengths: almost perfectly balanced.
        assert!(c.above > 0.0 && c.below > 0.0);
    }

    #[test]
    fn vp_survives_many_outliers_and_jitter() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for trial in 0..20 {
            let vp = Pixel::new(rng.random_range(60.0..260.0), rng.random_range(70.0..170.0));
            // 12 inliers with ±0.3° jitter, 40 random outliers (77 % outliers by count).
            let mut segs = corridor_rays(vp, &mut rng);
            segs.extend(clutter(40, &mut rng));
            let segs = sorted(segs);
            let cfg = TvsConfig::default();
            let c = choose(&segs, &candidates(&segs, 320, 240, &cfg), 240, &cfg).expect("a VP");
            let p = c.pixel().unwrap();
            let err = (p.u - vp.u).hypot(p.v - vp.v);
            assert!(err < 2.0, "trial {trial}: vp {vp:?} got {p:?}");
            worst = worst.max(err);
        }
        assert!(worst > 0.0, "jitter must perturb the estimate");
    }

    #[test]
    fn corridor_vp_beats_a_more_populated_one_sided_floor_pattern() {
        // The corridor: 6 lines, above and below its VP. A tile pattern converging to a point
        // on the horizon far right: 9 shorter lines, all below it (more total length).
        let vp = Pixel::new(150.0, 110.0);
        let tiles = Pixel::new(900.0, 110.0);
        let mut segs = vec![
            ray(vp, 40.0, 30.0, 130.0, 0.0),
            ray(vp, 140.0, 30.0, 130.0, 0.0),
            ray(vp, -35.0, 30.0, 120.0, 0.0),
            ray(vp, -145.0, 30.0, 120.0, 0.0),
            ray(vp, 25.0, 30.0, 100.0, 0.0),
            ray(vp, 155.0, 30.0, 100.0, 0.0),
        ];
        for k in 0..9 {
            // Rays from the far point into the lower image, long enough to be in frame.
            segs.push(ray(tiles, 180.0 - 10.0 - 1.6 * f64::from(k), 700.0, 780.0, 0.0));
        }
        let segs = sorted(segs);
        let cfg = TvsConfig::default();
        let cands = candidates(&segs, 320, 240, &cfg);
        assert!(cands.len() >= 2, "{cands:?}");
        let most_populated = cands.iter().max_by(|a, b| a.support.total_cmp(&b.support)).unwrap();
        let mp = most_populated.pixel().unwrap();
        assert!((mp.u - tiles.u).abs() < 1.0, "the tile VP has the most support: {mp:?}");
        let c = choose(&segs, &cands, 240, &cfg).unwrap();
        let p = c.pixel().unwrap();
        assert!((p.u - vp.u).abs() < 1e-6 && (p.v - vp.v).abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn the_vp_may_not_lie_inside_a_supporting_segment() {
        let s = Seg::new([0.0, 0.0, 100.0, 50.0]).unwrap();
        let sin_max = 2f64.to_radians().sin();
        // On the segment's line, inside it: not a VP of it.
        assert_eq!(weight(&s, [50.0, 25.0, 1.0], sin_max), 0.0);
        // Beyond its end, and at infinity along it: full weight.
        assert!((weight(&s, [200.0, 100.0, 1.0], sin_max) - 1.0).abs() < 1e-12);
        assert!((weight(&s, [2.0, 1.0, 0.0], sin_max) - 1.0).abs() < 1e-12);
        // 1° off the line (as seen from the midpoint): 1 − (sin1°/sin2°)² ≈ 0.75.
        let a = (0.5f64).atan() + 1f64.to_radians();
        let far = [50.0 + 300.0 * a.cos(), 25.0 + 300.0 * a.sin(), 1.0];
        let w = weight(&s, far, sin_max);
        let want = 1.0 - (1f64.to_radians().sin() / sin_max).powi(2);
        assert!((w - want).abs() < 1e-9, "{w} vs {want}");
    }

    /// 25 random segments (12–60 px, any orientation) in a 320×240 frame: three or more of
    /// them pass within 2° of some point by chance now and then; the support floor
    /// (0.45 × diagonal = 180 px) must reject that in the large majority of sets.
    #[test]
    fn random_clutter_has_no_consistent_vp() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let cfg = TvsConfig::default();
        let mut found = 0;
        for _ in 0..20 {
            let segs = sorted(clutter(25, &mut rng));
            if !candidates(&segs, 320, 240, &cfg).is_empty() {
                found += 1;
            }
        }
        assert!(found <= 3, "{found}/20 clutter sets produced a VP");
    }
}
