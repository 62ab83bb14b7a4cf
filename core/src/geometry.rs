//! Median-line geometry: θ and ρ from two points, and the VP + median line from floor–wall
//! segments by least squares (works when the VP lies far outside the frame).

use crate::camera::{FeaturePoint, Pixel};
use std::f64::consts::{FRAC_PI_2, PI};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("the VP and the median point coincide: no median line")]
    CoincidentPoints,
    #[error("the segments are (nearly) parallel: their vanishing point is at infinity")]
    ParallelSegments,
    #[error("need at least {needed} segments, got {got}")]
    TooFewSegments { needed: usize, got: usize },
    #[error("a segment has zero length")]
    DegenerateSegment,
    #[error("the {side} floor–wall edge is horizontal: it has no point below the VP")]
    HorizontalEdge { side: &'static str },
    #[error("non-finite coordinate")]
    NonFinite,
}

/// The median line x cos θ + y sin θ = ρ, θ ∈ (−π/2, π/2]; θ = 0 when the line is vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MedianLine {
    pub theta: f64,
    pub rho: f64,
}

/// Wrap an angle into (−π/2, π/2]: a line's normal angle is only defined modulo π.
pub fn wrap_half_pi(theta: f64) -> f64 {
    let mut t = theta % PI;
    if t > FRAC_PI_2 {
        t -= PI;
    } else if t <= -FRAC_PI_2 {
        t += PI;
    }
    t
}

impl MedianLine {
    /// θ = atan2(−(x_b − x_v), y_b − y_v) wrapped, ρ = x_v cos θ + y_v sin θ (DESIGN §2).
    pub fn through(vp: FeaturePoint, below: FeaturePoint) -> Result<Self, GeometryError> {
        let (dx, dy) = (below.x - vp.x, below.y - vp.y);
        if ![vp.x, vp.y, below.x, below.y].iter().all(|c| c.is_finite()) {
            return Err(GeometryError::NonFinite);
        }
        if dx == 0.0 && dy == 0.0 {
            return Err(GeometryError::CoincidentPoints);
        }
        // `+ 0.0` turns atan2's −0.0 (a vertical line) into 0.0 so files never show "-0.0".
        let theta = wrap_half_pi((-dx).atan2(dy)) + 0.0;
        let rho = vp.x * theta.cos() + vp.y * theta.sin();
        Ok(MedianLine { theta, rho })
    }
}

/// A segment `[u1, v1, u2, v2]` as the unit normal n and offset c of its line n·p + c = 0.
fn line_of(seg: &[f64; 4]) -> Result<([f64; 2], f64, f64), GeometryError> {
    if !seg.iter().all(|c| c.is_finite()) {
        return Err(GeometryError::NonFinite);
    }
    let (du, dv) = (seg[2] - seg[0], seg[3] - seg[1]);
    let len = du.hypot(dv);
    if len == 0.0 {
        return Err(GeometryError::DegenerateSegment);
    }
    let n = [-dv / len, du / len];
    let c = -(n[0] * seg[0] + n[1] * seg[1]);
    Ok((n, c, len))
}

/// Least-squares intersection of segment lines: minimises Σ len_i · dist(p, line_i)², so a long
/// edge counts more than a short one. Solved in coordinates relative to the segments' mean
/// for conditioning; exact for exact segments, wherever the VP lies.
pub fn vp_from_segments(segments: &[[f64; 4]]) -> Result<Pixel, GeometryError> {
    if segments.len() < 2 {
        return Err(GeometryError::TooFewSegments { needed: 2, got: segments.len() });
    }
    let lines: Vec<_> = segments.iter().map(line_of).collect::<Result<_, _>>()?;
    let k = segments.len() as f64 * 2.0;
    let origin =
        [segments.iter().map(|s| s[0] + s[2]).sum::<f64>() / k, segments.iter().map(|s| s[1] + s[3]).sum::<f64>() / k];
    let (mut a, mut b, mut c, mut r0, mut r1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (n, off, w) in &lines {
        // Offset of the line relative to the new origin.
        let off = off + n[0] * origin[0] + n[1] * origin[1];
        a += w * n[0] * n[0];
        b += w * n[0] * n[1];
        c += w * n[1] * n[1];
        r0 -= w * n[0] * off;
        r1 -= w * n[1] * off;
    }
    let det = a * c - b * b;
    let trace = a + c;
    if det <= 1e-12 * trace * trace {
        return Err(GeometryError::ParallelSegments);
    }
    Ok(Pixel::new(origin[0] + (c * r0 - b * r1) / det, origin[1] + (a * r1 - b * r0) / det))
}

/// Direction (du per unit dv, going down) of the line through `vp` that best fits the endpoints
/// of `segments` (total least squares through a fixed point).
fn slope_through(vp: Pixel, segments: &[[f64; 4]], side: &'static str) -> Result<f64, GeometryError> {
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for s in segments {
        for (u, v) in [(s[0], s[1]), (s[2], s[3])] {
            let (du, dv) = (u - vp.u, v - vp.v);
            suu += du * du;
            suv += du * dv;
            svv += dv * dv;
        }
    }
    // Principal eigenvector of [[suu, suv], [suv, svv]].
    let half_diff = (suu - svv) / 2.0;
    let lambda = (suu + svv) / 2.0 + half_diff.hypot(suv);
    let (eu, ev) = if suv.abs() > 0.0 {
        (lambda - svv, suv)
    } else if suu >= svv {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    if ev.abs() <= 1e-12 * eu.abs() {
        return Err(GeometryError::HorizontalEdge { side });
    }
    Ok(eu / ev)
}

/// VP and a median-line point from floor–wall edges (DESIGN §4): the VP is the least-squares
/// intersection of all edges (`extra` = ceiling–wall edges, VP only); the median line is the
/// locus of midpoints between the left and right edge at equal rows, a line through the VP. The
/// returned point lies `below_px` rows under the VP.
pub fn features_from_segments(
    left: &[[f64; 4]],
    right: &[[f64; 4]],
    extra: &[[f64; 4]],
    below_px: f64,
) -> Result<(Pixel, Pixel), GeometryError> {
    if left.is_empty() || right.is_empty() {
        return Err(GeometryError::TooFewSegments { needed: 2, got: left.len() + right.len() });
    }
    let all: Vec<[f64; 4]> = left.iter().chain(right).chain(extra).copied().collect();
    let vp = vp_from_segments(&all)?;
    let sl = slope_through(vp, left, "left")?;
    let sr = slope_through(vp, right, "right")?;
    let below = Pixel::new(vp.u + below_px * (sl + sr) / 2.0, vp.v + below_px);
    Ok((vp, below))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg_through(vp: Pixel, dir: (f64, f64), t0: f64, t1: f64) -> [f64; 4] {
        [vp.u + dir.0 * t0, vp.v + dir.1 * t0, vp.u + dir.0 * t1, vp.v + dir.1 * t1]
    }

    #[test]
    fn theta_wraps_at_half_pi() {
        let vp = FeaturePoint { x: 0.0, y: 0.0 };
        // Vertical line: θ = 0, whichever side the second point is on.
        let t = MedianLine::through(vp, FeaturePoint { x: 0.0, y: 1.0 }).unwrap().theta;
        assert!(t == 0.0 && t.is_sign_positive());
        assert_eq!(MedianLine::through(vp, FeaturePoint { x: 0.0, y: -1.0 }).unwrap().theta, 0.0);
        // Horizontal line: θ = π/2 exactly (the closed end of the interval), both directions.
        for x in [1.0, -1.0] {
            let t = MedianLine::through(vp, FeaturePoint { x, y: 0.0 }).unwrap().theta;
            assert!((t - FRAC_PI_2).abs() < 1e-15, "{t}");
        }
        assert!((wrap_half_pi(-FRAC_PI_2) - FRAC_PI_2).abs() < 1e-15);
        assert!((wrap_half_pi(FRAC_PI_2 + 0.1) - (-FRAC_PI_2 + 0.1)).abs() < 1e-12);
        assert!((wrap_half_pi(3.0 * PI + 0.2) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn the_line_passes_through_both_points() {
        let a = FeaturePoint { x: 0.01, y: -0.004 };
        let b = FeaturePoint { x: -0.02, y: 0.03 };
        let m = MedianLine::through(a, b).unwrap();
        for p in [a, b] {
            assert!((p.x * m.theta.cos() + p.y * m.theta.sin() - m.rho).abs() < 1e-15);
        }
    }

    #[test]
    fn vp_outside_the_frame_is_recovered_from_exact_segments() {
        let vp = Pixel::new(-500.0, 130.0);
        let left = [seg_through(vp, (1.0, 0.35), 520.0, 600.0)];
        let right = [seg_through(vp, (1.0, -0.12), 560.0, 800.0), seg_through(vp, (1.0, 0.02), 600.0, 900.0)];
        let (got, below) = features_from_segments(&left, &right, &[], 240.0).unwrap();
        assert!((got.u - vp.u).abs() < 1e-6 && (got.v - vp.v).abs() < 1e-6, "{got:?}");
        assert!((below.v - (vp.v + 240.0)).abs() < 1e-9);
    }

    #[test]
    fn median_is_the_midpoint_locus() {
        // Symmetric edges around a vertical median through u = 160.
        let vp = Pixel::new(160.0, 100.0);
        let left = [seg_through(vp, (-1.0, 1.0), 20.0, 120.0)];
        let right = [seg_through(vp, (1.0, 1.0), 30.0, 140.0)];
        let (got, below) = features_from_segments(&left, &right, &[], 50.0).unwrap();
        assert!((got.u - 160.0).abs() < 1e-9 && (got.v - 100.0).abs() < 1e-9);
        assert!((below.u - 160.0).abs() < 1e-9 && (below.v - 150.0).abs() < 1e-9);
        // Asymmetric: at 50 rows below, left edge at u = 160 − 50·2, right at 160 + 50·0.5.
        let left = [seg_through(vp, (-2.0, 1.0), 10.0, 60.0)];
        let right = [seg_through(vp, (0.5, 1.0), 10.0, 90.0)];
        let (_, below) = features_from_segments(&left, &right, &[], 50.0).unwrap();
        assert!((below.u - (160.0 + (-100.0 + 25.0) / 2.0)).abs() < 1e-9, "{below:?}");
    }

    #[test]
    fn parallel_and_degenerate_segments_are_typed_errors() {
        let e = vp_from_segments(&[[0.0, 0.0, 10.0, 10.0], [5.0, 0.0, 15.0, 10.0]]).unwrap_err();
        assert_eq!(e, GeometryError::ParallelSegments);
        let e = vp_from_segments(&[[0.0, 0.0, 0.0, 0.0], [5.0, 0.0, 15.0, 10.0]]).unwrap_err();
        assert_eq!(e, GeometryError::DegenerateSegment);
        let e = vp_from_segments(&[[f64::NAN, 0.0, 1.0, 0.0], [5.0, 0.0, 15.0, 10.0]]).unwrap_err();
        assert_eq!(e, GeometryError::NonFinite);
        let e = features_from_segments(&[[0.0, 100.0, 50.0, 100.0]], &[[0.0, 0.0, 10.0, 20.0]], &[], 10.0).unwrap_err();
        assert_eq!(e, GeometryError::HorizontalEdge { side: "left" });
    }
}
