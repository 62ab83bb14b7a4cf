//! Stage 3 of TVS: the two floor–wall edges through the VP, and the median line between them
//! (DESIGN §4: the locus of midpoints between the left and right edge at equal image rows).
//!
//! Among the VP's inliers that lie entirely below it, those left of the VP are candidates for the
//! left floor–wall edge, those right of it for the right one. Each inlier sits on a ray from the
//! VP; the edge of a side is the ray angle with the most inlier length within ±`edge_cluster_deg`
//! (a long, continuous, high-contrast boundary, usually split by LSD into several collinear
//! pieces and doubled by a skirting board — both gather in the one ray cluster). The clusters go
//! to [`features_from_segments`], which also gives the VP as the least-squares intersection of
//! all inliers.

use super::TvsConfig;
use super::segments::Seg;
use super::vp::weight;
use corridor_core::camera::{ImageSize, Pixel};
use corridor_core::geometry::{GeometryError, features_from_segments, vp_from_segments};

/// The floor–wall edges and the remaining supporting segments.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgePair {
    pub left: Vec<usize>,
    pub right: Vec<usize>,
    pub other: Vec<usize>,
    /// When one floor–wall edge is out of view (empty `left` or `right`), its direction inferred
    /// from the ceiling–wall edges ([`infer_slope`]): du/dv of the ray from the VP, going down.
    pub inferred: Option<f64>,
}

/// Length-weighted mean unit direction from `vp` to the midpoints of `idx`.
fn mean_ray(vp: Pixel, segs: &[Seg], idx: &[usize]) -> Option<[f64; 2]> {
    let (mut x, mut y) = (0.0, 0.0);
    for &i in idx {
        let s = &segs[i];
        let (du, dv) = (s.mid[0] - vp.u, s.mid[1] - vp.v);
        let n = du.hypot(dv);
        if n > 0.0 {
            x += s.len * du / n;
            y += s.len * dv / n;
        }
    }
    let n = f64::hypot(x, y);
    (n > 0.0).then(|| [x / n, y / n])
}

/// |dv/du| of a ray direction.
fn steepness(d: [f64; 2]) -> f64 {
    (d[1] / d[0]).abs()
}

/// The missing floor–wall edge's du/dv from the three other wall edges.
///
/// A line parallel to the corridor at lateral offset d and height y (from the camera) images,
/// for a camera yawed by ψ (no roll or pitch), to the ray through the VP of slope
/// dv/du = (y/d)·cos ψ. On one wall d is shared by the floor edge (y = −h) and the ceiling
/// edge (y = H − h), so |slope_floor / slope_ceiling| = h/(H − h) on *both* walls, whatever the
/// yaw and the camera's offset. With the VP near a side of the frame, that side's floor–wall
/// edge is often out of view while its ceiling–wall edge is not: the ratio measured on the
/// other wall gives the missing edge. Small roll and pitch make this approximate.
pub fn infer_slope(floor_other: [f64; 2], ceiling_other: [f64; 2], ceiling_same: [f64; 2], left: bool) -> Option<f64> {
    let ratio = steepness(floor_other) / steepness(ceiling_other);
    let t = steepness(ceiling_same) * ratio;
    (t.is_finite() && t > 0.0).then(|| if left { -1.0 / t } else { 1.0 / t })
}

/// Ray angle (degrees, v down: 0 = right, 90 = straight down) of a segment's midpoint from `vp`.
fn ray_deg(vp: Pixel, s: &Seg) -> f64 {
    (s.mid[1] - vp.v).atan2(s.mid[0] - vp.u).to_degrees()
}

/// The densest ray cluster (by inlier length) among `side`.
fn dominant(vp: Pixel, segs: &[Seg], side: &[usize], half_width_deg: f64) -> Vec<usize> {
    let rays: Vec<f64> = side.iter().map(|&i| ray_deg(vp, &segs[i])).collect();
    let mut best: Option<(f64, f64)> = None;
    for &centre in &rays {
        let mass: f64 = side
            .iter()
            .zip(&rays)
            .filter(|(_, r)| (*r - centre).abs() <= half_width_deg)
            .map(|(&i, _)| segs[i].len)
            .sum();
        if best.is_none_or(|(_, m)| mass > m) {
            best = Some((centre, mass));
        }
    }
    let Some((centre, _)) = best else { return Vec::new() };
    side.iter().zip(&rays).filter(|(_, r)| (*r - centre).abs() <= half_width_deg).map(|(&i, _)| i).collect()
}

/// Up to `n` ray clusters of `side`, densest first, each with its mass (summed length): the
/// densest cluster, then the densest among the rest, and so on.
fn clusters(vp: Pixel, segs: &[Seg], side: &[usize], half_width_deg: f64, n: usize) -> Vec<(Vec<usize>, f64)> {
    let mut rest = side.to_vec();
    let mut out = Vec::new();
    while out.len() < n && !rest.is_empty() {
        let c = dominant(vp, segs, &rest, half_width_deg);
        if c.is_empty() {
            break;
        }
        let mass = c.iter().map(|&i| segs[i].len).sum();
        rest.retain(|i| !c.contains(i));
        out.push((c, mass));
    }
    out
}

/// Log-ratio tolerance of the wall invariant (see [`infer_slope`]) when it picks floor edges:
/// roll and pitch of a few degrees change the measured slopes by some 10–20 %.
const INVARIANT_SIGMA: f64 = 0.25;

/// The floor–wall edge pair among the candidate ray clusters below the VP, using the ceiling–
/// wall edges when both show: on both walls |slope_floor / slope_ceiling| = h/(H − h) (see
/// [`infer_slope`]), so a dado or handrail line (too shallow) or a floor-tile seam (too steep)
/// taken for a floor–wall edge breaks the equality that the true pair keeps. Among all
/// combinations of up to three clusters per quadrant, the one maximising the product of the
/// four masses × the invariant's agreement wins. Without both ceiling edges, each side keeps its
/// densest cluster.
fn choose_floor_edges(
    vp: Pixel,
    segs: &[Seg],
    fl: &[usize],
    fr: &[usize],
    inliers: &[usize],
    half: f64,
) -> (Vec<usize>, Vec<usize>) {
    let (fl, fr) = (clusters(vp, segs, fl, half, 3), clusters(vp, segs, fr, half, 3));
    let above: Vec<usize> = inliers.iter().copied().filter(|&i| segs[i].ends[1].max(segs[i].ends[3]) < vp.v).collect();
    let (al, ar): (Vec<usize>, Vec<usize>) = above.iter().partition(|&&i| segs[i].mid[0] < vp.u);
    let (cl, cr) = (clusters(vp, segs, &al, half, 3), clusters(vp, segs, &ar, half, 3));
    let first = |c: &[(Vec<usize>, f64)]| c.first().map(|x| x.0.clone()).unwrap_or_default();
    if fl.is_empty() || fr.is_empty() || cl.is_empty() || cr.is_empty() {
        return (first(&fl), first(&fr));
    }
    let t = |idx: &[usize]| mean_ray(vp, segs, idx).map(steepness).unwrap_or(f64::NAN);
    let tq = |c: &[(Vec<usize>, f64)]| c.iter().map(|(i, m)| (t(i), *m)).collect::<Vec<_>>();
    let (tfl, tfr, tcl, tcr) = (tq(&fl), tq(&fr), tq(&cl), tq(&cr));
    let mut best = (f64::NEG_INFINITY, 0, 0);
    for (a, &(ta, ma)) in tfl.iter().enumerate() {
        for (b, &(tb, mb)) in tfr.iter().enumerate() {
            for &(tc, mc) in &tcl {
                for &(td, md) in &tcr {
                    let z = ((ta / tc) / (tb / td)).ln() / INVARIANT_SIGMA;
                    let score = (ma * mb * mc * md).ln() - 0.5 * z * z;
                    if score.is_finite() && score > best.0 {
                        best = (score, a, b);
                    }
                }
            }
        }
    }
    if best.0 == f64::NEG_INFINITY {
        return (first(&fl), first(&fr));
    }
    (fl[best.1].0.clone(), fr[best.2].0.clone())
}

/// Split the supporters of the VP into the left and right floor–wall edges and the rest; `None`
/// when one side has no segment below the VP.
///
/// Floor–wall edge candidates are the segments below the VP within *twice* the inlier angle:
/// the floor edges matter most for θ_v, and a VP refined on the other inliers can be a few
/// pixels off, enough to lose a short floor edge near it. Once chosen, the edges take part in
/// the final least-squares VP, which pulls it back onto them.
pub fn floor_wall_pair(
    vp: Pixel,
    segs: &[Seg],
    inliers: &[usize],
    size: ImageSize,
    cfg: &TvsConfig,
) -> Option<EdgePair> {
    let sin_loose = (2.0 * cfg.inlier_deg).to_radians().sin();
    let h = [vp.u, vp.v, 1.0];
    let below: Vec<usize> = (0..segs.len())
        .filter(|&i| segs[i].ends[1].min(segs[i].ends[3]) > vp.v)
        .filter(|&i| inliers.contains(&i) || weight(&segs[i], h, sin_loose) > 0.0)
        .collect();
    let (l, r): (Vec<usize>, Vec<usize>) = below.iter().partition(|&&i| segs[i].mid[0] < vp.u);
    let (left, right) = choose_floor_edges(vp, segs, &l, &r, inliers, cfg.edge_cluster_deg);
    // `left`/`right` may hold segments outside `inliers` (the looser floor-edge angle).
    let other: Vec<usize> = inliers.iter().copied().filter(|i| !left.contains(i) && !right.contains(i)).collect();
    if !left.is_empty() && !right.is_empty() {
        return Some(EdgePair { left, right, other, inferred: None });
    }
    if left.is_empty() && right.is_empty() {
        return None;
    }
    // One floor–wall edge out of view: infer it from the ceiling–wall edges, if both show.
    let above: Vec<usize> = inliers.iter().copied().filter(|&i| segs[i].ends[1].max(segs[i].ends[3]) < vp.v).collect();
    let (al, ar): (Vec<usize>, Vec<usize>) = above.iter().partition(|&&i| segs[i].mid[0] < vp.u);
    let cl = mean_ray(vp, segs, &dominant(vp, segs, &al, cfg.edge_cluster_deg))?;
    let cr = mean_ray(vp, segs, &dominant(vp, segs, &ar, cfg.edge_cluster_deg))?;
    let inferred = if left.is_empty() {
        infer_slope(mean_ray(vp, segs, &right)?, cr, cl, true)?
    } else {
        infer_slope(mean_ray(vp, segs, &left)?, cl, cr, false)?
    };
    // Only an edge that is out of view may be inferred: one whose ray would cross much of the
    // frame yet was not seen is occluded or misjudged, and the answer is NIL.
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let reach_u = if inferred > 0.0 {
        (w - vp.u) / inferred
    } else if inferred < 0.0 {
        vp.u / -inferred
    } else {
        f64::INFINITY
    };
    let dv = reach_u.min(h - vp.v).max(0.0);
    if dv * inferred.hypot(1.0) > 0.45 * w.hypot(h) {
        return None;
    }
    Some(EdgePair { left, right, other, inferred: Some(inferred) })
}

/// VP (least squares over all supporting segments) and a median-line point on the bottom row.
pub fn median(segs: &[Seg], pair: &EdgePair, height: u32) -> Result<(Pixel, Pixel), GeometryError> {
    let ends = |idx: &[usize]| idx.iter().map(|&i| segs[i].ends).collect::<Vec<_>>();
    let (left, right, other) = (ends(&pair.left), ends(&pair.right), ends(&pair.other));
    if let Some(slope) = pair.inferred {
        // One edge seen, one inferred: VP from all supporters, the seen edge's direction from
        // its segments (through the VP), the midpoint of the two rays on the bottom row.
        let all: Vec<[f64; 4]> = left.iter().chain(&right).chain(&other).copied().collect();
        let vp = vp_from_segments(&all)?;
        let seen = if pair.left.is_empty() { &pair.right } else { &pair.left };
        let d = mean_ray(vp, segs, seen).ok_or(GeometryError::TooFewSegments { needed: 1, got: 0 })?;
        if d[1] <= 0.0 {
            return Err(GeometryError::HorizontalEdge { side: "seen" });
        }
        let below = (f64::from(height) - vp.v).max(1.0);
        let mid = (d[0] / d[1] + slope) / 2.0;
        return Ok((vp, Pixel::new(vp.u + below * mid, vp.v + below)));
    }
    // First pass for the VP's row, so the median point lands on the bottom row of the image.
    let (vp, _) = features_from_segments(&left, &right, &other, 1.0)?;
    let below = (f64::from(height) - vp.v).max(1.0);
    features_from_segments(&left, &right, &other, below)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(vp: Pixel, deg: f64, r0: f64, r1: f64) -> Seg {
        let a = deg.to_radians();
        Seg::new([vp.u + r0 * a.cos(), vp.v + r0 * a.sin(), vp.u + r1 * a.cos(), vp.v + r1 * a.sin()]).unwrap()
    }

    #[test]
    fn the_longest_ray_cluster_per_side_is_the_edge_and_the_median_bisects_rows() {
        let vp = Pixel::new(150.0, 100.0);
        let segs = vec![
            seg(vp, 135.0, 20.0, 80.0),   // 0 left edge, piece 1
            seg(vp, 135.0, 90.0, 150.0),  // 1 left edge, piece 2 (collinear)
            seg(vp, 134.0, 30.0, 60.0),   // 2 skirting, 1° off: same cluster
            seg(vp, 110.0, 30.0, 100.0),  // 3 a floor seam, steeper, shorter in total
            seg(vp, 30.0, 20.0, 140.0),   // 4 right edge
            seg(vp, -40.0, 20.0, 140.0),  // 5 ceiling edge: above, never a floor edge
            seg(vp, -150.0, 20.0, 140.0), // 6 ceiling edge
        ];
        let cfg = TvsConfig::default();
        let pair = floor_wall_pair(vp, &segs, &(0..7).collect::<Vec<_>>(), ImageSize::new(320, 240), &cfg).unwrap();
        assert_eq!(pair.left, vec![0, 1, 2]);
        assert_eq!(pair.right, vec![4]);
        assert_eq!(pair.other, vec![3, 5, 6]);
        let (got_vp, m) = median(&segs, &pair, 240).unwrap();
        assert!((got_vp.u - vp.u).abs() < 1e-6 && (got_vp.v - vp.v).abs() < 1e-6, "{got_vp:?}");
        // On the bottom row (140 px below the VP) the left edge (135°) is at u = 150 − 140 and
        // the right edge (30°) at 150 + 140/tan 30°. The skirting, 1° off, pulls the left edge's
        // fitted slope slightly, so allow 1.5 px.
        let want = 150.0 + (-140.0 + 140.0 / 30f64.to_radians().tan()) / 2.0;
        assert!((m.v - 240.0).abs() < 1e-9);
        assert!((m.u - want).abs() < 1.5, "{m:?} vs {want}");
    }

    #[test]
    fn one_floor_edge_and_one_ceiling_edge_are_no_pair() {
        let vp = Pixel::new(150.0, 100.0);
        let segs = vec![seg(vp, 135.0, 20.0, 80.0), seg(vp, -40.0, 20.0, 140.0)];
        assert!(floor_wall_pair(vp, &segs, &[0, 1], ImageSize::new(320, 240), &TvsConfig::default()).is_none());
    }

    /// Point (d, y, z) in corridor axes (lateral offset, height with y down, depth) → pixel of a
    /// 320×240 pinhole camera with focal length `f` px, yawed by `psi`.
    fn yawed_project(f: f64, psi: f64, d: f64, y: f64, z: f64) -> [f64; 2] {
        let xc = d * psi.cos() - z * psi.sin();
        let zc = d * psi.sin() + z * psi.cos();
        [160.0 + f * xc / zc, 120.0 + f * y / zc]
    }

    /// The exact image segment of the corridor line (d, y) from depth z0 to z1.
    fn yawed_edge(f: f64, psi: f64, d: f64, y: f64, z0: f64, z1: f64) -> Seg {
        let (a, b) = (yawed_project(f, psi, d, y, z0), yawed_project(f, psi, d, y, z1));
        Seg::new([a[0], a[1], b[0], b[1]]).unwrap()
    }

    /// Camera 1.5 m up (a person's photo), yawed 10°, f = 250 px; the left wall carries a dado
    /// rail 0.9 m above the floor, below the camera, imaged longer than the floor–wall edge.
    /// The densest left cluster is the dado; the wall invariant must still pick the floor edge.
    #[test]
    fn the_wall_invariant_rejects_a_longer_dado_line() {
        let (f, psi, h, ceil) = (250.0, 10f64.to_radians(), 1.5, 2.6);
        let edge = |d, y, z0, z1| yawed_edge(f, psi, d, y, z0, z1);
        let vp = Pixel::new(160.0 - f * psi.tan(), 120.0);
        let segs = vec![
            edge(-0.8, h, 8.0, 14.0),        // 0 left floor–wall, short
            edge(-0.8, h - 0.9, 3.0, 30.0),  // 1 left dado rail, long
            edge(-0.8, h - ceil, 3.0, 30.0), // 2 left ceiling–wall
            edge(1.2, h, 4.0, 30.0),         // 3 right floor–wall
            edge(1.2, h - ceil, 4.0, 30.0),  // 4 right ceiling–wall
        ];
        assert!(segs[1].len > 2.0 * segs[0].len);
        let size = ImageSize::new(320, 240);
        let pair = floor_wall_pair(vp, &segs, &[0, 1, 2, 3, 4], size, &TvsConfig::default()).unwrap();
        assert_eq!((pair.left.clone(), pair.right.clone()), (vec![0], vec![3]));
        assert!(pair.other.contains(&1));
    }

    /// A box corridor 2 m wide, 2.5 m high, camera 0.5 m up and 0.3 m left of centre, yawed by
    /// 20°, f = 250 px: every edge is the exact projection, so the inferred right floor edge
    /// must match the true one, and the median point the true midpoint.
    #[test]
    fn a_missing_floor_edge_is_inferred_from_the_ceiling_edges() {
        let (f, psi, h, ceil, d_left, d_right) = (250.0, 20f64.to_radians(), 0.5, 2.5, -0.7, 1.3);
        let vp = Pixel::new(160.0 - f * psi.tan(), 120.0);
        let project = |d, y, z| yawed_project(f, psi, d, y, z);
        let edge = |d, y, z0, z1| yawed_edge(f, psi, d, y, z0, z1);
        let segs = vec![
            edge(d_left, h, 4.0, 30.0),          // left floor–wall
            edge(d_left, h - ceil, 4.0, 30.0),   // left ceiling–wall
            edge(d_right, h - ceil, 12.0, 60.0), // right ceiling–wall (right floor edge unseen)
        ];
        // A frame that ends 11 px right of the VP (u = 69): the right floor edge is out of view
        // there. In a 320-px frame it would cross the image unseen, and is not inferred.
        assert!(floor_wall_pair(vp, &segs, &[0, 1, 2], ImageSize::new(320, 240), &TvsConfig::default()).is_none());
        let pair = floor_wall_pair(vp, &segs, &[0, 1, 2], ImageSize::new(80, 240), &TvsConfig::default()).unwrap();
        assert!(pair.right.is_empty() && pair.left == vec![0]);
        // The true right floor edge's du/dv through the VP, from two of its points.
        let (a, b) = (project(d_right, h, 10.0), project(d_right, h, 20.0));
        let want = (b[0] - a[0]) / (b[1] - a[1]);
        let got = pair.inferred.unwrap();
        assert!((got - want).abs() < 1e-6 * want.abs(), "{got} vs {want}");
        // And the median point is the midpoint of the true edges on the bottom row.
        let (vp_got, m) = median(&segs, &pair, 240).unwrap();
        assert!((vp_got.u - vp.u).abs() < 1e-6 && (vp_got.v - vp.v).abs() < 1e-6, "{vp_got:?}");
        let (c, e) = (project(d_left, h, 10.0), project(d_left, h, 20.0));
        let left_slope = (e[0] - c[0]) / (e[1] - c[1]);
        let want_u = vp.u + (240.0 - vp.v) * (left_slope + want) / 2.0;
        assert!((m.u - want_u).abs() < 1e-6, "{m:?} vs {want_u}");
    }
}
