//! Calibrated vanishing points: a Manhattan-world search on the Gaussian sphere (after Lu, Yao,
//! Li & Zhang, "2-Line Exhaustive Searching for Real-Time Vanishing Point Estimation in
//! Manhattan World", WACV 2017).
//!
//! With the intrinsics K known, a segment with endpoints p₁, p₂ is the great circle of the
//! sphere with normal n = K⁻¹p₁ × K⁻¹p₂ (equivalently n = Kᵀl for its image line l), and a
//! direction d is its vanishing point iff n·d = 0. A man-made scene has three mutually orthogonal
//! dominant directions (vertical, the corridor's axis, the lateral one), so:
//!
//! 1. **First direction** d₁ from every pair of the `manhattan_hypothesis_segments` longest
//!    segments (d₁ = n_a × n_b, exhaustive as in [`crate::vp`]).
//! 2. **The other two** lie on the great circle ⊥ d₁ and 90° apart. Every segment not on d₁
//!    names one point of that circle (d₁ × n_i: the direction ⊥ d₁ on its own great circle), so
//!    a length-weighted histogram of those angles *modulo 90°* peaks where d₂ and d₃ both gather
//!    support — Lu et al.'s 1-D search, here in O(N) per d₁ instead of 360 evaluations.
//! 3. **Score** of the triple: Σ length · Tukey weight over all segments, each counted for the
//!    direction it fits best (the image-angle test of [`weight`], the same as the uncalibrated
//!    search), × a prior that one direction is near the camera's vertical (a photo is held
//!    roughly upright: pitch and roll within ±35°).
//! 4. **Refinement**: Gauss–Newton on the rotation R = [d₁ d₂ d₃], minimising
//!    Σ_k Σ_{i∈k} len_i (n_i · R e_k)², the three directions kept exactly orthogonal.
//! 5. **The corridor's axis** is the horizontal direction (not the vertical one) nearest the
//!    optical axis, provided it has the support of at least two distinct lines; otherwise the
//!    other horizontal one — except where the nearest one's VP lies inside the image within
//!    `manhattan_implied_axis_deg` of the optical axis: then the other two directions fix it
//!    (orthogonality), and the other horizontal one, 60° or more away, is the lateral direction.
//!
//! Without intrinsics, [`focal_from_orthogonal`] recovers the focal length from two finite,
//! orthogonal VPs (principal point at the centre, square pixels: (v₁ − c)·(v₂ − c) = −f²), and
//! [`search_uncalibrated`] runs the search over a few focal lengths, then at the one the best
//! triple implies.

use super::TvsConfig;
use super::segments::Seg;
use super::vp::{distinct_lines, to_pixel, weight};
use corridor_core::camera::{ImageSize, Intrinsics, Pixel};
use corridor_core::geometry::vp_from_segments;

type V3 = [f64; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(a: V3) -> Option<V3> {
    let n = dot(a, a).sqrt();
    (n > 1e-300 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

/// Homogeneous pixel K·d of a camera direction.
pub fn to_image(k: &Intrinsics, d: V3) -> [f64; 3] {
    [k.fx * d[0] + k.cx * d[2], k.fy * d[1] + k.cy * d[2], d[2]]
}

/// Unit camera direction K⁻¹·h of a homogeneous pixel.
pub fn to_sphere(k: &Intrinsics, h: [f64; 3]) -> Option<V3> {
    unit([(h[0] - k.cx * h[2]) / k.fx, (h[1] - k.cy * h[2]) / k.fy, h[2]])
}

/// Unit normal Kᵀl of a segment's interpretation plane.
fn normal(k: &Intrinsics, s: &Seg) -> V3 {
    let l = s.line();
    unit([l[0] * k.fx, l[1] * k.fy, l[0] * k.cx + l[1] * k.cy + l[2]]).unwrap_or([0.0, 0.0, 1.0])
}

/// Three orthogonal scene directions and the segments that support each.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Unit directions in the camera frame (x right, y down, z forward), z ≥ 0.
    pub dirs: [V3; 3],
    /// Indices of each direction's inliers (each segment in at most one).
    pub inliers: [Vec<usize>; 3],
    /// Σ length · weight of each direction's inliers.
    pub support: [f64; 3],
    /// Which direction is the vertical one.
    pub vertical: usize,
    /// Which is the corridor's axis (`None` when neither horizontal one has two lines).
    pub corridor: Option<usize>,
    pub score: f64,
    /// The intrinsics the frame was found with (estimated ones without calibration).
    pub k: Intrinsics,
    /// Without calibration: whether `k`'s focal length was implied by two of the frame's own
    /// finite orthogonal VPs ((v₁ − c)·(v₂ − c) = −f²), not just the best guess of the grid.
    pub focal_implied: bool,
}

impl Frame {
    /// Homogeneous pixel of direction `i`.
    pub fn image(&self, i: usize) -> [f64; 3] {
        to_image(&self.k, self.dirs[i])
    }

    /// The corridor's VP in pixels (`None` at infinity or without a corridor direction).
    pub fn corridor_vp(&self) -> Option<Pixel> {
        to_pixel(self.image(self.corridor?))
    }
}

/// The segments, prepared once: normals and lengths.
struct Prepared<'a> {
    segs: &'a [Seg],
    normals: Vec<V3>,
}

/// Each segment's best direction and weight under the image-angle test.
fn assign(p: &Prepared, k: &Intrinsics, dirs: &[V3; 3], sin_max: f64) -> ([Vec<usize>; 3], [f64; 3], f64) {
    let hs = [to_image(k, dirs[0]), to_image(k, dirs[1]), to_image(k, dirs[2])];
    let mut inl: [Vec<usize>; 3] = Default::default();
    let mut sup = [0.0; 3];
    for (i, s) in p.segs.iter().enumerate() {
        let mut best = (0.0, 3);
        for (j, h) in hs.iter().enumerate() {
            let w = weight(s, *h, sin_max);
            if w > best.0 {
                best = (w, j);
            }
        }
        if best.1 < 3 {
            inl[best.1].push(i);
            sup[best.1] += s.len * best.0;
        }
    }
    let total = sup.iter().sum();
    (inl, sup, total)
}

/// One direction must be within 35° of the image's vertical axis.
fn upright(dirs: &[V3; 3]) -> Option<usize> {
    let v = (0..3).max_by(|&a, &b| dirs[a][1].abs().total_cmp(&dirs[b][1].abs()))?;
    (dirs[v][1].abs() >= 35f64.to_radians().cos()).then_some(v)
}

fn orthonormal(d1: V3, d2: V3) -> Option<[V3; 3]> {
    let a = unit(d1)?;
    let b = unit(cross(cross(a, d2), a))?;
    Some([a, b, cross(a, b)])
}

/// Rodrigues: rotate `v` by the rotation vector `w`.
fn rotate(v: V3, w: V3) -> V3 {
    let t = dot(w, w).sqrt();
    if t < 1e-15 {
        return v;
    }
    let a = [w[0] / t, w[1] / t, w[2] / t];
    let (s, c) = t.sin_cos();
    let axv = cross(a, v);
    let adv = dot(a, v);
    [
        v[0] * c + axv[0] * s + a[0] * adv * (1.0 - c),
        v[1] * c + axv[1] * s + a[1] * adv * (1.0 - c),
        v[2] * c + axv[2] * s + a[2] * adv * (1.0 - c),
    ]
}

fn solve3(m: [[f64; 3]; 3], b: V3) -> Option<V3> {
    let det = dot(m[0], cross(m[1], m[2]));
    if det.abs() < 1e-300 || !det.is_finite() {
        return None;
    }
    // Cramer's rule on the rows (m is symmetric here).
    let c0 = cross(m[1], m[2]);
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    Some([
        (c0[0] * b[0] + c1[0] * b[1] + c2[0] * b[2]) / det,
        (c0[1] * b[0] + c1[1] * b[1] + c2[1] * b[2]) / det,
        (c0[2] * b[0] + c1[2] * b[1] + c2[2] * b[2]) / det,
    ])
}

/// Gauss–Newton steps on the rotation (module docs, step 4), inliers re-gathered each round.
fn refine(p: &Prepared, k: &Intrinsics, mut dirs: [V3; 3], sin_max: f64) -> [V3; 3] {
    for _ in 0..4 {
        let (inl, _, _) = assign(p, k, &dirs, sin_max);
        // Normal equations: Σ_k A_kᵀ M_k A_k ω = Σ_k A_kᵀ M_k d_k with A_k ω = d_k × ω.
        let mut h = [[0.0; 3]; 3];
        let mut g = [0.0; 3];
        let mut total = 0.0;
        for (kk, idx) in inl.iter().enumerate() {
            let d = dirs[kk];
            for &i in idx {
                let n = p.normals[i];
                let w = p.segs[i].len;
                // residual r = n·d; ∂r/∂ω = n·(−d × ·) = (d × n)·ω … with d(ω) = d + ω × d:
                // r(ω) = n·d + n·(ω × d) = n·d + ω·(d × n).
                let j = cross(d, n);
                let r = dot(n, d);
                for ((ga, ha), ja) in g.iter_mut().zip(h.iter_mut()).zip(j) {
                    *ga -= w * ja * r;
                    for (hab, jb) in ha.iter_mut().zip(j) {
                        *hab += w * ja * jb;
                    }
                }
                total += w;
            }
        }
        if total <= 0.0 {
            break;
        }
        for (a, row) in h.iter_mut().enumerate() {
            row[a] += 1e-9 * total;
        }
        let Some(step) = solve3(h, g) else { break };
        let next = [rotate(dirs[0], step), rotate(dirs[1], step), rotate(dirs[2], step)];
        let Some(next) = orthonormal(next[0], next[1]) else { break };
        dirs = next;
        if dot(step, step).sqrt() < 1e-7 {
            break;
        }
    }
    dirs
}

/// Histogram bins over the 90° of the circle ⊥ d₁ (1° each).
const BINS: usize = 90;

/// The Manhattan frame of `segs` (all orientations, longest first) for intrinsics `k`.
pub fn search(segs: &[Seg], k: &Intrinsics, size: ImageSize, cfg: &TvsConfig) -> Option<Frame> {
    if segs.len() < 3 {
        return None;
    }
    let p = Prepared { segs, normals: segs.iter().map(|s| normal(k, s)).collect() };
    let sin_img = cfg.inlier_deg.to_radians().sin();
    let sin_sph = cfg.manhattan_sphere_deg.to_radians().sin();
    let top = segs.len().min(cfg.manhattan_hypothesis_segments);
    let lines: Vec<[f64; 3]> = segs[..top].iter().map(Seg::line).collect();
    let tukey = |c: f64| {
        let r = c / sin_sph;
        if r < 1.0 { 1.0 - r * r } else { 0.0 }
    };
    // (approximate score, d₁, φ of the histogram peak, basis)
    let mut hyps: Vec<(f64, V3, V3, V3, f64)> = Vec::new();
    let mut hist = [0.0f64; BINS];
    for a in 0..top {
        for b in a + 1..top {
            let h = cross(lines[a], lines[b]);
            if h.iter().all(|c| c.abs() < 1e-12) {
                continue;
            }
            if weight(&segs[a], h, sin_img) == 0.0 || weight(&segs[b], h, sin_img) == 0.0 {
                continue;
            }
            let Some(d1) = to_sphere(k, h) else { continue };
            // A basis of the circle ⊥ d₁.
            let helper = if d1[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [0.0, 1.0, 0.0] };
            let Some(e1) = unit(cross(d1, helper)) else { continue };
            let e2 = cross(d1, e1);
            hist.fill(0.0);
            let mut s1 = 0.0;
            for (i, n) in p.normals.iter().enumerate() {
                let c = dot(*n, d1).abs();
                let w1 = tukey(c);
                if w1 > 0.0 {
                    s1 += segs[i].len * w1;
                    continue;
                }
                let q = cross(d1, *n);
                let (x, y) = (dot(q, e1), dot(q, e2));
                if x * x + y * y < 1e-12 {
                    continue;
                }
                let phi = y.atan2(x).rem_euclid(std::f64::consts::FRAC_PI_2);
                let bin = ((phi / std::f64::consts::FRAC_PI_2 * BINS as f64) as usize).min(BINS - 1);
                hist[bin] += segs[i].len;
            }
            // Circular [1 2 1] smoothing, then the peak with parabolic interpolation.
            let sm = |i: usize| hist[(i + BINS - 1) % BINS] + 2.0 * hist[i] + hist[(i + 1) % BINS];
            let (mut bi, mut bm) = (0, f64::NEG_INFINITY);
            for i in 0..BINS {
                let m = sm(i);
                if m > bm {
                    (bi, bm) = (i, m);
                }
            }
            let (l, r) = (sm((bi + BINS - 1) % BINS), sm((bi + 1) % BINS));
            let den = l - 2.0 * bm + r;
            let off = if den < 0.0 { (0.5 * (l - r) / den).clamp(-0.5, 0.5) } else { 0.0 };
            let phi = (bi as f64 + 0.5 + off) / BINS as f64 * std::f64::consts::FRAC_PI_2;
            let approx = s1 + bm / 4.0;
            hyps.push((approx, d1, e1, e2, phi));
        }
    }
    hyps.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best: Option<(f64, [V3; 3])> = None;
    for &(_, d1, e1, e2, phi) in hyps.iter().take(cfg.manhattan_keep) {
        let (s, c) = phi.sin_cos();
        let d2 = [c * e1[0] + s * e2[0], c * e1[1] + s * e2[1], c * e1[2] + s * e2[2]];
        let Some(dirs) = orthonormal(d1, d2) else { continue };
        let dirs = refine(&p, k, dirs, sin_img);
        let (_, _, total) = assign(&p, k, &dirs, sin_img);
        let score = total * if upright(&dirs).is_some() { 1.0 } else { 0.3 };
        if best.is_none_or(|(b, _)| score > b) {
            best = Some((score, dirs));
        }
    }
    let (score, mut dirs) = best?;
    for d in &mut dirs {
        if d[2] < 0.0 {
            *d = [-d[0], -d[1], -d[2]];
        }
    }
    let (inliers, support, _) = assign(&p, k, &dirs, sin_img);
    let vertical = upright(&dirs)
        .unwrap_or_else(|| (0..3).max_by(|&a, &b| dirs[a][1].abs().total_cmp(&dirs[b][1].abs())).unwrap_or(0));
    let mut horiz: Vec<usize> = (0..3).filter(|&i| i != vertical).collect();
    horiz.sort_by(|&a, &b| dirs[b][2].total_cmp(&dirs[a][2]));
    let min_support = cfg.manhattan_min_support_frac * f64::from(2 * k.cx.max(1.0) as u32).hypot(2.0 * k.cy);
    // Nearest the optical axis first. (Preferring the better-supported horizontal direction
    // instead loses 7–11 % of AUC@10 on synth corridors: their floor and ceiling tiles give
    // the lateral direction more lines than the corridor's own edges.)
    let supported =
        |i: usize| distinct_lines(segs, &inliers[i], to_image(k, dirs[i])) >= 2 && support[i] >= min_support;
    // Without lines of its own, the nearest one is still the corridor's where its VP is in view
    // and near the optical axis: the vertical and lateral directions fix it, and falling back to
    // the lateral one (60° or more away, its VP far outside the frame) could only answer "VP
    // outside the frame" for an image whose VP is in it — on 640×480 realistic renders most of
    // the calibrated mode's such NILs were corridors yawed 7–23° with soft or occluded edges.
    // The cap keeps the lateral direction of a corridor yawed up to 60° (synth's unreliable
    // range), which lies 30° or more from the axis, from ever being taken this way.
    let implied = |i: usize| {
        cfg.manhattan_implied_axis_deg > 0.0
            && dirs[i][2] >= cfg.manhattan_implied_axis_deg.to_radians().cos()
            && to_pixel(to_image(k, dirs[i])).is_some_and(|p| size.contains(p))
    };
    let corridor = match horiz.first() {
        Some(&near) if !supported(near) && implied(near) => Some(near),
        _ => horiz.iter().copied().find(|&i| supported(i)),
    };
    Some(Frame { dirs, inliers, support, vertical, corridor, score, k: *k, focal_implied: false })
}

/// The focal length two orthogonal directions with finite VPs p₁, p₂ imply, for square pixels
/// and the principal point `c`: (p₁ − c)·(p₂ − c) = −f². `None` when the product is not negative.
pub fn focal_from_orthogonal(p1: Pixel, p2: Pixel, c: Pixel) -> Option<f64> {
    let d = (p1.u - c.u) * (p2.u - c.u) + (p1.v - c.v) * (p2.v - c.v);
    (d < 0.0 && d.is_finite()).then(|| (-d).sqrt())
}

/// The search without intrinsics: principal point at the frame centre, square pixels, the focal
/// length the one among `cfg.focal_grid` (× the image width) whose frame scores best, then the
/// one that frame's two finite horizontal-or-vertical VPs imply (when they are finite, within
/// 4 widths of the centre, and imply 0.3–3 widths), kept if it scores no worse.
pub fn search_uncalibrated(segs: &[Seg], width: u32, height: u32, cfg: &TvsConfig) -> Option<Frame> {
    let (w, h) = (f64::from(width), f64::from(height));
    let c = Pixel::new(w / 2.0, h / 2.0);
    let k_of = |f: f64| Intrinsics { fx: f, fy: f, cx: c.u, cy: c.v };
    let size = ImageSize::new(width, height);
    let mut best: Option<Frame> = None;
    for &g in &cfg.focal_grid {
        if let Some(fr) = search(segs, &k_of(g * w), size, cfg)
            && best.as_ref().is_none_or(|b| fr.score > b.score)
        {
            best = Some(fr);
        }
    }
    let mut out = best?;
    // Fixed-point iteration: the frame found at f implies f' from its finite VPs; search again
    // at f' while the score does not drop (at the true f the orthogonal triple fits best).
    for _ in 0..4 {
        // Each direction's VP from its own lines (least squares in the image, free of the
        // orthogonality that the guessed f imposes), where it is finite and not too far.
        let finite: Vec<Pixel> = (0..3)
            .filter(|&i| to_pixel(out.image(i)).is_some() && out.inliers[i].len() >= 2)
            .filter_map(|i| {
                let ends: Vec<[f64; 4]> = out.inliers[i].iter().map(|&j| segs[j].ends).collect();
                vp_from_segments(&ends).ok()
            })
            .filter(|p| (p.u - c.u).hypot(p.v - c.v) < 4.0 * w)
            .collect();
        let mut next: Option<Frame> = None;
        for a in 0..finite.len() {
            for b in a + 1..finite.len() {
                if let Some(f) = focal_from_orthogonal(finite[a], finite[b], c)
                    && (0.3 * w..=3.0 * w).contains(&f)
                    && (f - out.k.fx).abs() > 1e-3 * w
                    && let Some(again) = search(segs, &k_of(f), size, cfg)
                    && again.score >= out.score
                    && next.as_ref().is_none_or(|n| again.score > n.score)
                {
                    next = Some(Frame { focal_implied: true, ..again });
                }
            }
        }
        match next {
            Some(n) => out = n,
            None => break,
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Project the world point `p` (camera frame, metres) with K.
    fn project(k: &Intrinsics, p: V3) -> [f64; 2] {
        [k.cx + k.fx * p[0] / p[2], k.cy + k.fy * p[1] / p[2]]
    }

    fn seg3(k: &Intrinsics, a: V3, b: V3) -> Seg {
        let (p, q) = (project(k, a), project(k, b));
        Seg::new([p[0], p[1], q[0], q[1]]).unwrap()
    }

    /// A box corridor seen by a camera yawed by `yaw` and pitched by `pitch` (rad): the floor–
    /// wall and ceiling–wall edges, door frames (vertical) and door tops / thresholds and
    /// ceiling-panel joints (lateral), each an exact projection.
    fn corridor(k: &Intrinsics, yaw: f64, pitch: f64) -> (Vec<Seg>, [V3; 3]) {
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        // World (x right, y down, z along) → camera: R = R_pitch · R_yaw.
        let rot = |p: V3| {
            let q = [cy * p[0] - sy * p[2], p[1], sy * p[0] + cy * p[2]];
            [q[0], cp * q[1] - sp * q[2], sp * q[1] + cp * q[2]]
        };
        let mut segs = Vec::new();
        let (hw, floor, ceil) = (1.1, 1.2, -1.4);
        for x in [-hw, hw] {
            for y in [floor, ceil] {
                segs.push(seg3(k, rot([x, y, 2.5]), rot([x, y, 30.0])));
            }
            for z in [4.0, 6.5, 9.0, 13.0] {
                segs.push(seg3(k, rot([x, floor, z]), rot([x, -0.9, z])));
            }
        }
        for z in [5.0, 8.0, 12.0] {
            segs.push(seg3(k, rot([-hw, ceil, z]), rot([hw, ceil, z])));
        }
        segs.sort_by(|a, b| b.len.total_cmp(&a.len));
        (segs, [rot([1.0, 0.0, 0.0]), rot([0.0, 1.0, 0.0]), rot([0.0, 0.0, 1.0])])
    }

    #[test]
    fn an_exact_corridor_gives_its_three_directions() {
        let k = Intrinsics { fx: 500.0, fy: 500.0, cx: 321.0, cy: 238.0 };
        for (yaw, pitch) in [(0.1, 0.05), (-0.3, 0.12), (0.45, -0.04)] {
            let (segs, truth) = corridor(&k, yaw, pitch);
            let fr = search(&segs, &k, ImageSize::new(640, 480), &TvsConfig::default()).expect("a frame");
            // Every true direction is one of the found ones, to 0.01°.
            for t in truth {
                let best = fr.dirs.iter().map(|d| dot(*d, t).abs()).fold(0.0, f64::max);
                assert!(best > 0.01f64.to_radians().cos(), "yaw {yaw}: {t:?} vs {:?}", fr.dirs);
            }
            let c = fr.corridor.expect("corridor axis");
            assert!(dot(fr.dirs[c], truth[2]).abs() > 0.9999, "yaw {yaw}");
            assert!(dot(fr.dirs[fr.vertical], truth[1]).abs() > 0.9999, "yaw {yaw}");
            let vp = fr.corridor_vp().unwrap();
            let want = to_pixel(to_image(&k, truth[2])).unwrap();
            assert!((vp.u - want.u).hypot(vp.v - want.v) < 0.05, "{vp:?} vs {want:?}");
        }
    }

    /// [`corridor`] with only the first `edges` of its four edges along the corridor's axis (the
    /// longest first), and the corridor's true VP.
    fn corridor_with_edges(k: &Intrinsics, yaw: f64, pitch: f64, edges: usize) -> (Vec<Seg>, [V3; 3], Pixel) {
        let (segs, truth) = corridor(k, yaw, pitch);
        let vp = to_pixel(to_image(k, truth[2])).unwrap();
        let sin = TvsConfig::default().inlier_deg.to_radians().sin();
        let on_axis: Vec<usize> = (0..segs.len()).filter(|&i| weight(&segs[i], [vp.u, vp.v, 1.0], sin) > 0.0).collect();
        assert_eq!(on_axis.len(), 4, "yaw {yaw}");
        let mut keep: Vec<Seg> =
            segs.iter().enumerate().filter(|(i, _)| !on_axis[edges..].contains(i)).map(|x| *x.1).collect();
        keep.sort_by(|a, b| b.len.total_cmp(&a.len));
        (keep, truth, vp)
    }

    #[test]
    fn a_corridor_with_two_edges_only_is_fixed_by_orthogonality() {
        // Only the two floor–wall edges converge to the corridor's VP: pixel-domain voting needs
        // three lines, the Manhattan frame gets it from the verticals and the laterals too.
        let k = Intrinsics { fx: 450.0, fy: 450.0, cx: 320.0, cy: 240.0 };
        let (keep, _, vp_true) = corridor_with_edges(&k, 0.2, 0.08, 2);
        let fr = search(&keep, &k, ImageSize::new(640, 480), &TvsConfig::default()).expect("a frame");
        let vp = fr.corridor_vp().expect("corridor VP");
        assert!((vp.u - vp_true.u).hypot(vp.v - vp_true.v) < 0.05, "{vp:?} vs {vp_true:?}");
    }

    #[test]
    fn a_corridor_without_lines_of_its_own_near_the_axis_is_still_the_corridor() {
        // One floor–wall edge left on the corridor's axis: too few lines for it to qualify, so
        // the old rule fell back to the lateral direction (VP far outside the frame). Yawed 17°
        // its VP is in view and 17° off the optical axis: the verticals and laterals fix it.
        let k = Intrinsics { fx: 450.0, fy: 450.0, cx: 320.0, cy: 240.0 };
        let size = ImageSize::new(640, 480);
        let one_edge = |yaw: f64| corridor_with_edges(&k, yaw, 0.05, 1);
        let (keep, truth, vp_true) = one_edge(0.3);
        let fr = search(&keep, &k, size, &TvsConfig::default()).expect("a frame");
        let vp = fr.corridor_vp().expect("corridor VP");
        assert!((vp.u - vp_true.u).hypot(vp.v - vp_true.v) < 0.05, "{vp:?} vs {vp_true:?}");
        let old = TvsConfig { manhattan_implied_axis_deg: 0.0, ..TvsConfig::default() };
        let fr = search(&keep, &k, size, &old).expect("a frame");
        let c = fr.corridor.expect("the lateral direction");
        assert!(dot(fr.dirs[c], truth[0]).abs() > 0.9999, "old rule: not the lateral one");
        // Yawed 40°, past the 30° cap: the lateral direction (50° off the other way) might be
        // the corridor's as well, and lines decide, as before.
        let (keep, truth, _) = one_edge(0.7);
        let fr = search(&keep, &k, size, &TvsConfig::default()).expect("a frame");
        let c = fr.corridor.expect("the lateral direction");
        assert!(dot(fr.dirs[c], truth[0]).abs() > 0.9999, "yaw 40°: not the lateral one");
    }

    #[test]
    fn focal_length_from_two_orthogonal_vps() {
        // f = 600, centre (320, 240): directions (1, 0, 1) and (−1, 0, 1) are orthogonal and
        // image at u = 320 ± 600.
        let c = Pixel::new(320.0, 240.0);
        let f = focal_from_orthogonal(Pixel::new(920.0, 240.0), Pixel::new(-280.0, 240.0), c).unwrap();
        assert!((f - 600.0).abs() < 1e-9);
        assert!(focal_from_orthogonal(Pixel::new(920.0, 240.0), Pixel::new(1000.0, 240.0), c).is_none());
    }

    #[test]
    fn uncalibrated_search_recovers_the_focal_length() {
        let k = Intrinsics { fx: 520.0, fy: 520.0, cx: 320.0, cy: 240.0 };
        let (segs, truth) = corridor(&k, 0.35, 0.1);
        let fr = search_uncalibrated(&segs, 640, 480, &TvsConfig::default()).expect("a frame");
        assert!((fr.k.fx - 520.0).abs() < 5.0, "f {}", fr.k.fx);
        let vp = fr.corridor_vp().unwrap();
        let want = to_pixel(to_image(&k, truth[2])).unwrap();
        assert!((vp.u - want.u).hypot(vp.v - want.v) < 0.5, "{vp:?} vs {want:?}");
    }
}
