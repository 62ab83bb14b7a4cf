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
use crate::camera::Pixel;
use crate::geometry::{GeometryError, features_from_segments};

/// The floor–wall edges and the remaining supporting segments.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgePair {
    pub left: Vec<usize>,
    pub right: Vec<usize>,
    pub other: Vec<usize>,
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

/// Split the supporters of the VP into the left and right floor–wall edges and the rest; `None`
/// when one side has no segment below the VP.
///
/// Floor–wall edge candidates are the segments below the VP within *twice* the inlier angle:
/// the floor edges matter most for θ_v, and a VP refined on the other inliers can be a few
/// pixels off, enough to lose a short floor edge near it. Once chosen, the edges take part in
/// the final least-squares VP, which pulls it back onto them.
pub fn floor_wall_pair(vp: Pixel, segs: &[Seg], inliers: &[usize], cfg: &TvsConfig) -> Option<EdgePair> {
    let sin_loose = (2.0 * cfg.inlier_deg).to_radians().sin();
    let h = [vp.u, vp.v, 1.0];
    let below: Vec<usize> = (0..segs.len())
        .filter(|&i| segs[i].ends[1].min(segs[i].ends[3]) > vp.v)
        .filter(|&i| inliers.contains(&i) || weight(&segs[i], h, sin_loose) > 0.0)
        .collect();
    let (l, r): (Vec<usize>, Vec<usize>) = below.iter().partition(|&&i| segs[i].mid[0] < vp.u);
    let left = dominant(vp, segs, &l, cfg.edge_cluster_deg);
    let right = dominant(vp, segs, &r, cfg.edge_cluster_deg);
    if left.is_empty() || right.is_empty() {
        return None;
    }
    let other = inliers.iter().copied().filter(|i| !left.contains(i) && !right.contains(i)).collect();
    // `left`/`right` may hold segments outside `inliers` (the looser floor-edge angle).
    Some(EdgePair { left, right, other })
}

/// VP (least squares over all supporting segments) and a median-line point on the bottom row.
pub fn median(segs: &[Seg], pair: &EdgePair, height: u32) -> Result<(Pixel, Pixel), GeometryError> {
    let ends = |idx: &[usize]| idx.iter().map(|&i| segs[i].ends).collect::<Vec<_>>();
    let (left, right, other) = (ends(&pair.left), ends(&pair.right), ends(&pair.other));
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
        let pair = floor_wall_pair(vp, &segs, &(0..7).collect::<Vec<_>>(), &cfg).unwrap();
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
    fn one_sided_floor_edges_are_no_pair() {
        let vp = Pixel::new(150.0, 100.0);
        let segs = vec![seg(vp, 135.0, 20.0, 80.0), seg(vp, -40.0, 20.0, 140.0), seg(vp, -150.0, 20.0, 140.0)];
        assert!(floor_wall_pair(vp, &segs, &[0, 1, 2], &TvsConfig::default()).is_none());
    }
}
