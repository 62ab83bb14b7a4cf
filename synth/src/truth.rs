//! Ground truth from the geometry, never from the pixels: the vanishing point is the projection
//! of the corridor direction, the median line the projection of the floor's centre line, the
//! four edges the projections of the floor–wall and ceiling–wall lines, and ω the paper
//! profile's control law (eq. 1–4) on those features.

use super::scene::{CameraFrame, NEAR_M, Pose, Scene};
use super::vec3::V3;
use corridor_core::camera::{ImageSize, Intrinsics, Pixel};
use corridor_core::control::{ControlError, Features, LabelProfile, OmegaCw, label_pixels};

/// The corridor's direction in the world.
pub const CORRIDOR_DIRECTION: V3 = V3::new(0.0, 0.0, 1.0);

/// The four corridor edges, each clipped to the frame as `[u1, v1, u2, v2]` (near end first);
/// `None` when the edge is not in view. Occluders may hide parts of them: these are the
/// geometric edges, not the visible ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edges {
    pub floor_left: Option<[f64; 4]>,
    pub floor_right: Option<[f64; 4]>,
    pub ceiling_left: Option<[f64; 4]>,
    pub ceiling_right: Option<[f64; 4]>,
}

/// Everything exact about one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub size: ImageSize,
    pub intrinsics: Intrinsics,
    pub vp: Pixel,
    /// A point of the median line below the VP: where the floor's centre line leaves the frame
    /// (its near end), or the projection of the centre-line point 1 m in front of the camera when the
    /// line is not in view.
    pub median: Pixel,
    pub edges: Edges,
    /// VP inside the frame: what the paper calls a reliable image.
    pub reliable: bool,
    /// Features and ω of the paper profile, computed even when the VP is outside the frame.
    pub features: Features,
    pub omega: OmegaCw,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TruthError {
    #[error("the camera faces away from the corridor direction (|yaw| ≥ 90°): no vanishing point")]
    NoVanishingPoint,
    #[error("the camera is outside the corridor")]
    OutsideCorridor,
    #[error(transparent)]
    Control(#[from] ControlError),
}

/// The paper profile without its frame check: the law is defined wherever the VP is finite.
pub fn unconstrained_paper_profile() -> LabelProfile {
    LabelProfile { require_vp_inside: false, ..LabelProfile::paper() }
}

/// Where the line a + s·CORRIDOR_DIRECTION (s ∈ [0, length]) comes into view: its depth at
/// s = 0, the depth gained per metre, and the first s past the near plane (with a margin) —
/// `None` when the line runs away from the camera's view or lies wholly behind it.
fn visible_from(cam: &CameraFrame, a: V3, length: f64) -> Option<(f64, f64, f64)> {
    let depth0 = cam.fwd.dot(a - cam.origin);
    let rate = cam.fwd.dot(CORRIDOR_DIRECTION);
    if rate <= 0.0 {
        return None;
    }
    // Depth grows along the line; start where it first exceeds the near plane (with a margin).
    let s0 = ((2.0 * NEAR_M - depth0) / rate).max(0.0);
    (s0 < length).then_some((depth0, rate, s0))
}

/// The image of the 3-D line a + s·CORRIDOR_DIRECTION for s ∈ [0, length] (the corridor's
/// extent), cut at the near plane and clipped to the frame.
fn edge_segment(cam: &CameraFrame, size: ImageSize, a: V3, length: f64) -> Option<[f64; 4]> {
    let (_, _, s0) = visible_from(cam, a, length)?;
    let p0 = cam.project(a + CORRIDOR_DIRECTION * s0)?;
    let p1 = cam.project(a + CORRIDOR_DIRECTION * length)?;
    clip_to_frame([p0.u, p0.v, p1.u, p1.v], size)
}

/// The distorted image of the same 3-D line: a curve. Returns its chord from where it enters
/// the frame (near end) to its far end, found on 256 samples evenly spaced in inverse depth
/// (even in the image for a pinhole) and refined by bisection at the frame's border.
fn curve_chord(cam: &CameraFrame, size: ImageSize, a: V3, length: f64) -> Option<[f64; 4]> {
    let (depth0, rate, s0) = visible_from(cam, a, length)?;
    let (inv0, inv1) = (1.0 / (depth0 + rate * s0), 1.0 / (depth0 + rate * length));
    // Line parameter s at inverse-depth fraction q ∈ [0, 1].
    let s_at = |q: f64| ((1.0 / (inv0 + (inv1 - inv0) * q)) - depth0) / rate;
    let pixel = |q: f64| cam.project(a + CORRIDOR_DIRECTION * s_at(q).clamp(s0, length));
    let inside = |q: f64| pixel(q).is_some_and(|p| size.contains(p));
    const N: usize = 256;
    let qs: Vec<f64> = (0..=N).map(|i| i as f64 / N as f64).collect();
    let first = qs.iter().position(|&q| inside(q))?;
    let last = qs.iter().rposition(|&q| inside(q))?;
    let refine = |mut out: f64, mut inn: f64| {
        for _ in 0..40 {
            let mid = 0.5 * (out + inn);
            if inside(mid) {
                inn = mid;
            } else {
                out = mid;
            }
        }
        inn
    };
    let q_near = if first == 0 { 0.0 } else { refine(qs[first - 1], qs[first]) };
    let q_far = if last == N { 1.0 } else { refine(qs[last + 1], qs[last]) };
    let (p0, p1) = (pixel(q_near)?, pixel(q_far)?);
    ((p1.u - p0.u).hypot(p1.v - p0.v) >= 1.0).then_some([p0.u, p0.v, p1.u, p1.v])
}

/// Liang–Barsky clipping of a segment to [0, W] × [0, H]; `None` if nothing (or under 1 px)
/// remains.
pub fn clip_to_frame(seg: [f64; 4], size: ImageSize) -> Option<[f64; 4]> {
    let (x0, y0) = (seg[0], seg[1]);
    let (dx, dy) = (seg[2] - seg[0], seg[3] - seg[1]);
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, x0), (dx, w - x0), (-dy, y0), (dy, h - y0)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 >= t1 {
        return None;
    }
    let out = [x0 + t0 * dx, y0 + t0 * dy, x0 + t1 * dx, y0 + t1 * dy];
    ((out[2] - out[0]).hypot(out[3] - out[1]) >= 1.0).then_some(out)
}

/// The exact features of the image `render(scene, pose, size)` draws.
///
/// Through a distorting lens ([`crate::lens`], the realistic look) the VP is the *distorted*
/// projection of the corridor direction — where it appears in the image — and straight 3-D
/// lines image as curves: each edge, and the median line, is then represented by its chord
/// from where its image enters the frame to its far end, so the median point is still the
/// near end of the visible centre line, the point a person would click.
pub fn truth(scene: &Scene, pose: &Pose, size: ImageSize) -> Result<Truth, TruthError> {
    let hw = scene.width_m / 2.0;
    if pose.x_m.abs() >= hw || pose.height_m <= 0.0 || pose.height_m >= scene.height_m {
        return Err(TruthError::OutsideCorridor);
    }
    let lens = scene.look.lens();
    let cam = CameraFrame::new(pose, size).with_lens(lens);
    let vp = cam.project_direction(CORRIDOR_DIRECTION).ok_or(TruthError::NoVanishingPoint)?;
    let (l, hc) = (scene.length_m, scene.height_m);
    let segment =
        |a: V3| if lens.is_pinhole() { edge_segment(&cam, size, a, l) } else { curve_chord(&cam, size, a, l) };
    let edges = Edges {
        floor_left: segment(V3::new(-hw, 0.0, 0.0)),
        floor_right: segment(V3::new(hw, 0.0, 0.0)),
        ceiling_left: segment(V3::new(-hw, hc, 0.0)),
        ceiling_right: segment(V3::new(hw, hc, 0.0)),
    };
    let centre = V3::new(0.0, 0.0, 0.0);
    let median = match segment(centre) {
        // The near end of the visible centre line: the point farthest below the VP.
        Some(s) => Pixel::new(s[0], s[1]),
        None => {
            // The centre-line point 1 m in front of the camera (depth grows along the line).
            let rate = cam.fwd.dot(CORRIDOR_DIRECTION);
            let s = (1.0 - cam.fwd.dot(centre - cam.origin)) / rate;
            cam.project(centre + CORRIDOR_DIRECTION * s).ok_or(TruthError::NoVanishingPoint)?
        }
    };
    let k = cam.k;
    let (features, omega) = label_pixels(vp, median, size, Some(k), &unconstrained_paper_profile())?;
    Ok(Truth { size, intrinsics: k, vp, median, edges, reliable: size.contains(vp), features, omega })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Look;

    pub(crate) fn plain_scene() -> Scene {
        Scene {
            width_m: 2.0,
            height_m: 2.6,
            length_m: 60.0,
            look: Look::plain([0.1; 3], [0.9; 3], [0.5; 3]),
            occluders: vec![],
        }
    }

    fn pose(x: f64, yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Pose {
        Pose {
            x_m: x,
            z_m: 3.0,
            height_m: 1.0,
            yaw_rad: yaw_deg.to_radians(),
            pitch_rad: pitch_deg.to_radians(),
            roll_rad: roll_deg.to_radians(),
            hfov_rad: 60f64.to_radians(),
        }
    }

    /// Distance of a pixel from the line through a and b.
    fn dist_to_line(p: Pixel, a: Pixel, b: Pixel) -> f64 {
        let (dx, dy) = (b.u - a.u, b.v - a.v);
        ((p.u - a.u) * dy - (p.v - a.v) * dx).abs() / dx.hypot(dy)
    }

    /// Every edge segment lies on the line through the VP, and so do hand-projected points of
    /// its 3-D line (level, unrolled camera: u = cx + f·(X − x_c)/(Z − z_c) rotated by yaw).
    #[test]
    fn edges_and_median_pass_through_the_vp() {
        let size = ImageSize::new(320, 240);
        let scene = plain_scene();
        for p in [pose(0.3, 10.0, 5.0, 2.0), pose(-0.4, -15.0, -2.0, -3.0), pose(0.0, 0.0, 8.0, 0.0)] {
            let t = truth(&scene, &p, size).unwrap();
            assert!(t.reliable);
            let e = t.edges;
            for seg in [e.floor_left, e.floor_right, e.ceiling_left, e.ceiling_right] {
                let s = seg.unwrap();
                let d = dist_to_line(t.vp, Pixel::new(s[0], s[1]), Pixel::new(s[2], s[3]));
                assert!(d < 1e-6, "{d}");
            }
            let below = t.median.v - t.vp.v;
            assert!(below > 50.0, "median point {:?} should lie well below the VP {:?}", t.median, t.vp);
        }
        // Yawed camera, no pitch or roll: a floor point (X, 0, Z) relative to the camera is at
        // (dx, dz) = (X − x_c, Z − z_c); in the camera, x = dx cos ψ + dz sin ψ, depth =
        // −dx sin ψ + dz cos ψ, y = h.
        let p = pose(0.25, 9.0, 0.0, 0.0);
        let t = truth(&scene, &p, size).unwrap();
        let f = 160.0 / 30f64.to_radians().tan();
        let (s, c) = p.yaw_rad.sin_cos();
        let hand = |x: f64, z: f64| {
            let (dx, dz) = (x - p.x_m, z - p.z_m);
            let depth = -dx * s + dz * c;
            Pixel::new(160.0 + f * (dx * c + dz * s) / depth, 120.0 + f * p.height_m / depth)
        };
        assert!((t.vp.u - (160.0 + f * s / c)).abs() < 1e-9 && (t.vp.v - 120.0).abs() < 1e-9);
        for z in [5.0, 9.0, 30.0] {
            let a = hand(-1.0, z);
            let b = hand(1.0, z);
            let m = hand(0.0, z);
            let fl = t.edges.floor_left.unwrap();
            let fr = t.edges.floor_right.unwrap();
            assert!(dist_to_line(a, Pixel::new(fl[0], fl[1]), t.vp) < 1e-6);
            assert!(dist_to_line(b, Pixel::new(fr[0], fr[1]), t.vp) < 1e-6);
            assert!(dist_to_line(m, t.median, t.vp) < 1e-6);
        }
    }

    /// The sign check: yawed left ⇒ the corridor heads right ⇒ ω > 0; the mirror pose
    /// gives exactly −ω.
    #[test]
    fn yaw_left_turns_right_and_the_mirror_pose_negates_omega() {
        let size = ImageSize::new(320, 240);
        let scene = plain_scene();
        for p in [pose(0.3, 10.0, 5.0, 2.0), pose(-0.2, 4.0, 0.0, 0.0), pose(0.0, 20.0, -2.0, -1.5)] {
            let t = truth(&scene, &p, size).unwrap();
            assert!(t.omega.0 > 0.0, "{p:?}: ω = {}", t.omega.0);
            assert!(t.features.x_v > 0.0);
            let m = truth(&scene, &p.mirrored(), size).unwrap();
            assert!((t.omega.0 + m.omega.0).abs() < 1e-9, "{} vs {}", t.omega.0, m.omega.0);
            assert!((t.features.theta_v + m.features.theta_v).abs() < 1e-9);
            // Mirroring the pose mirrors the image: u → W − u.
            assert!((t.vp.u - (320.0 - m.vp.u)).abs() < 1e-9);
        }
        // Straight down the centre line: ω = 0 (θ = 0 and x_v = 0).
        let t = truth(&scene, &pose(0.0, 0.0, 5.0, 0.0), size).unwrap();
        assert!(t.omega.0.abs() < 1e-12 && t.features.theta_v.abs() < 1e-12);
    }

    /// Off-centre but heading straight: the median line tilts (θ ≠ 0). Standing right of the
    /// centre line, the centre line is on the left and runs from bottom-left up to the VP.
    #[test]
    fn lateral_offset_tilts_the_median_line() {
        let size = ImageSize::new(320, 240);
        let t = truth(&plain_scene(), &pose(0.5, 0.0, 0.0, 0.0), size).unwrap();
        assert!((t.vp.u - 160.0).abs() < 1e-9);
        assert!(t.median.u < t.vp.u);
        // θ = atan2(−(x_b − x_v), y_b − y_v) > 0 for a point down-left of the VP.
        assert!(t.features.theta_v > 0.0);
    }

    #[test]
    fn the_ground_truth_omega_is_what_corridor_label_computes_from_the_marks() {
        let size = ImageSize::new(320, 240);
        let t = truth(&plain_scene(), &pose(0.3, 10.0, 5.0, 2.0), size).unwrap();
        let (_, w) = label_pixels(t.vp, t.median, size, None, &LabelProfile::paper()).unwrap();
        assert_eq!(w, t.omega);
    }

    #[test]
    fn large_yaw_is_unreliable_and_still_has_a_turn_direction() {
        let size = ImageSize::new(320, 240);
        let t = truth(&plain_scene(), &pose(0.0, 55.0, 3.0, 0.0), size).unwrap();
        assert!(!t.reliable && t.vp.u > 320.0);
        assert!(t.omega.0 > 0.0);
        let m = truth(&plain_scene(), &pose(0.0, -55.0, 3.0, 0.0), size).unwrap();
        assert!(m.omega.0 < 0.0);
        assert_eq!(truth(&plain_scene(), &pose(0.0, 95.0, 0.0, 0.0), size), Err(TruthError::NoVanishingPoint));
    }

    #[test]
    fn clipping_keeps_the_part_inside_the_frame() {
        let size = ImageSize::new(100, 50);
        let c = clip_to_frame([-50.0, 25.0, 150.0, 25.0], size).unwrap();
        assert_eq!(c, [0.0, 25.0, 100.0, 25.0]);
        assert!(clip_to_frame([-50.0, -5.0, 150.0, -5.0], size).is_none());
        let c = clip_to_frame([50.0, 25.0, 50.0, 100.0], size).unwrap();
        assert_eq!(c, [50.0, 25.0, 50.0, 50.0]);
    }
}
