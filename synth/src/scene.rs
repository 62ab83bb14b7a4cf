//! The box corridor, the pinhole camera's pose in it, and the ranges synth draws them from.
//!
//! World frame (metres): X right, Y up, Z along the corridor. The floor is y = 0, the ceiling
//! y = `height_m`, the walls x = ±`width_m`/2 (left wall at −), the start wall z = 0 and the end
//! wall z = `length_m`. The corridor's direction is +Z, so the vanishing point is the projection
//! of (0, 0, 1) and the median line the projection of the floor's centre line x = 0, y = 0.

use super::lens::Lens;
use super::texture::{Look, Rgb};
use super::vec3::V3;
use corridor_core::camera::{ImageSize, Intrinsics, Pixel};
use corridor_schema::SynthRanges;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Nearest depth (m) the camera sees; geometry closer than this is clipped.
pub const NEAR_M: f64 = 0.02;

/// A straight box corridor and what is in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub width_m: f64,
    pub height_m: f64,
    pub length_m: f64,
    pub look: Look,
    pub occluders: Vec<Occluder>,
}

/// A person-sized box standing on the floor (x and z extents in world metres).
#[derive(Debug, Clone, PartialEq)]
pub struct Occluder {
    pub x0: f64,
    pub x1: f64,
    pub z0: f64,
    pub z1: f64,
    pub height_m: f64,
    pub shirt: Rgb,
    pub trousers: Rgb,
    pub skin: Rgb,
}

/// Where the camera is and where it looks, plus its lens.
///
/// `yaw_rad` > 0 turns the camera **left** of the corridor axis (counter-clockwise seen from
/// above), so the corridor then heads right in the image and ω > 0. `pitch_rad` > 0 tilts it
/// down. `roll_rad` > 0 turns it clockwise about the optical axis as seen from behind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Lateral offset from the centre line, positive = right.
    pub x_m: f64,
    /// Distance from the start wall.
    pub z_m: f64,
    pub height_m: f64,
    pub yaw_rad: f64,
    pub pitch_rad: f64,
    pub roll_rad: f64,
    /// Horizontal field of view.
    pub hfov_rad: f64,
}

impl Pose {
    /// The mirror image of this pose in the corridor's centre plane x = 0.
    pub fn mirrored(&self) -> Pose {
        Pose { x_m: -self.x_m, yaw_rad: -self.yaw_rad, roll_rad: -self.roll_rad, ..*self }
    }

    /// Square pixels, principal point at the frame centre, focal length from the horizontal FOV.
    pub fn intrinsics(&self, size: ImageSize) -> Intrinsics {
        let f = f64::from(size.width) / 2.0 / (self.hfov_rad / 2.0).tan();
        Intrinsics { fx: f, fy: f, cx: f64::from(size.width) / 2.0, cy: f64::from(size.height) / 2.0 }
    }
}

/// The camera's frame in world coordinates plus its intrinsics: what projection and ray casting
/// both use, so the rendered pixels and the ground truth come from one model.
#[derive(Debug, Clone, Copy)]
pub struct CameraFrame {
    pub origin: V3,
    pub right: V3,
    pub down: V3,
    pub fwd: V3,
    pub k: Intrinsics,
    /// Barrel distortion between the pinhole `k` and the pixels ([`Lens::PINHOLE`]: none).
    pub lens: Lens,
}

impl CameraFrame {
    pub fn new(pose: &Pose, size: ImageSize) -> Self {
        let (sy, cy) = pose.yaw_rad.sin_cos();
        let (sp, cp) = pose.pitch_rad.sin_cos();
        let (sr, cr) = pose.roll_rad.sin_cos();
        // Yaw about world Y (left positive), then pitch down about the camera's right axis.
        let fwd = V3::new(-sy * cp, -sp, cy * cp);
        let right0 = V3::new(cy, 0.0, sy);
        let down0 = V3::new(sy * sp, -cp, -cy * sp);
        // Roll about the optical axis: the right axis turns towards "down" (clockwise from behind).
        let right = right0 * cr + down0 * sr;
        let down = down0 * cr - right0 * sr;
        CameraFrame {
            origin: V3::new(pose.x_m, pose.height_m, pose.z_m),
            right,
            down,
            fwd,
            k: pose.intrinsics(size),
            lens: Lens::PINHOLE,
        }
    }

    /// The same camera seen through `lens`: projections land on distorted pixels and rays leave
    /// through them.
    pub fn with_lens(self, lens: Lens) -> Self {
        CameraFrame { lens, ..self }
    }

    /// Pixel of a world point, or `None` when it lies behind the near plane.
    pub fn project(&self, p: V3) -> Option<Pixel> {
        let q = p - self.origin;
        let depth = self.fwd.dot(q);
        (depth > NEAR_M).then(|| self.pixel_of(q.dot(self.right) / depth, q.dot(self.down) / depth))
    }

    /// Pixel where a world direction vanishes, or `None` when it points backwards.
    pub fn project_direction(&self, d: V3) -> Option<Pixel> {
        let depth = self.fwd.dot(d);
        (depth > 1e-12).then(|| self.pixel_of(d.dot(self.right) / depth, d.dot(self.down) / depth))
    }

    /// Pixel of the pinhole normalised point (x, y), through the lens.
    fn pixel_of(&self, x: f64, y: f64) -> Pixel {
        let (x, y) = self.lens.distort(x, y);
        Pixel::new(self.k.cx + self.k.fx * x, self.k.cy + self.k.fy * y)
    }

    /// World direction (depth-normalised: its forward component is 1) of the ray through the
    /// continuous pixel position (u, v); pixel (i, j) covers [i, i+1) × [j, j+1).
    pub fn ray(&self, u: f64, v: f64) -> V3 {
        let (x, y) = self.lens.undistort((u - self.k.cx) / self.k.fx, (v - self.k.cy) / self.k.fy);
        self.fwd + self.right * x + self.down * y
    }
}

/// Fixed ranges synth draws from (uniform unless noted). The configurable ones (corridor size,
/// camera height, pitch, roll, FOV) are [`SynthRanges`]. Documented in `sample_data/README.md`.
pub mod ranges {
    /// Corridor length, m (the end wall closes it).
    pub const LENGTH_M: [f64; 2] = [30.0, 80.0];
    /// Camera distance from the start wall, m.
    pub const CAM_Z_M: [f64; 2] = [1.5, 8.0];
    /// The camera keeps at least this distance from each wall, m.
    pub const WALL_CLEARANCE_M: f64 = 0.3;
    /// A reliable image's VP keeps this share of the width from the left and right borders,
    /// an unreliable image's VP lies at least this share outside.
    pub const VP_MARGIN_SHARE: f64 = 0.04;
    /// Largest |yaw| of an unreliable image, degrees (the camera then faces a wall).
    pub const UNRELIABLE_MAX_YAW_DEG: f64 = 60.0;
    /// Chance that people stand in the corridor; then 1 or 2 of them.
    pub const OCCLUDER_CHANCE: f64 = 0.3;
}

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    rng.random_range(lo..=hi)
}

/// Draw a corridor, a camera pose in it whose VP lies inside the frame (`reliable`) or outside
/// it (unreliable: a large yaw), and the corridor's look. Poses that miss the requested side by
/// the margin are redrawn from the same stream, so the result depends only on the stream.
pub fn sample(rng: &mut ChaCha8Rng, size: ImageSize, reliable: bool, r: &SynthRanges) -> (Scene, Pose) {
    use ranges::*;
    let width_m = uniform(rng, r.corridor_width_m);
    let height_m = uniform(rng, r.corridor_height_m);
    let length_m = uniform(rng, LENGTH_M);
    let half_free = width_m / 2.0 - WALL_CLEARANCE_M;
    let mut pose = Pose {
        x_m: rng.random_range(-half_free..=half_free) * 0.8,
        z_m: uniform(rng, CAM_Z_M),
        height_m: uniform(rng, r.camera_height_m).min(height_m - 0.3),
        yaw_rad: 0.0,
        pitch_rad: uniform(rng, r.pitch_deg).to_radians(),
        roll_rad: uniform(rng, r.roll_deg).to_radians(),
        hfov_rad: uniform(rng, r.hfov_deg).to_radians(),
    };
    choose_yaw(rng, &mut pose, size, reliable, Lens::PINHOLE);
    let look = super::texture::sample_look(rng, width_m, height_m, length_m);
    let mut occluders = Vec::new();
    if rng.random_bool(OCCLUDER_CHANCE) {
        let n = rng.random_range(1..=2);
        for _ in 0..n {
            occluders.push(sample_person(rng, width_m, length_m, pose.z_m));
        }
    }
    (Scene { width_m, height_m, length_m, look, occluders }, pose)
}

/// Draw the camera's yaw: the VP (seen through `lens`) at least the margin inside the frame
/// (`reliable`) or outside it. Failed draws are redrawn from the same stream (narrower after 32
/// tries), so the result depends only on the stream; shared by the classic and realistic looks.
pub(crate) fn choose_yaw(rng: &mut ChaCha8Rng, pose: &mut Pose, size: ImageSize, reliable: bool, lens: Lens) {
    use ranges::*;
    let w = f64::from(size.width);
    let margin = VP_MARGIN_SHARE * w;
    // Yaw at which the VP meets the frame's side, ignoring pitch and roll; the check below
    // uses the exact projection.
    let edge_yaw = (w / 2.0 / pose.intrinsics(size).fx).atan();
    for attempt in 0..64 {
        let yaw = if reliable {
            let max = edge_yaw * if attempt < 32 { 0.92 } else { 0.5 };
            rng.random_range(-max..=max)
        } else {
            let lo = edge_yaw + 3f64.to_radians();
            let mag = rng.random_range(lo..=UNRELIABLE_MAX_YAW_DEG.to_radians().max(lo + 0.05));
            if rng.random_bool(0.5) { mag } else { -mag }
        };
        pose.yaw_rad = yaw;
        let vp = CameraFrame::new(pose, size).with_lens(lens).project_direction(V3::new(0.0, 0.0, 1.0));
        let ok = match vp {
            Some(p) if reliable => p.u >= margin && p.u <= w - margin && p.v >= 0.0 && p.v <= f64::from(size.height),
            Some(p) => p.u < -margin || p.u > w + margin,
            None => false,
        };
        if ok {
            return;
        }
    }
    // Unreachable with the ranges above; a straight-ahead camera is always reliable.
    pose.yaw_rad = if reliable { 0.0 } else { 60f64.to_radians() };
}

/// A person-sized box 3–18 m ahead of the camera, clear of the walls.
fn sample_person(rng: &mut ChaCha8Rng, width_m: f64, length_m: f64, cam_z: f64) -> Occluder {
    let w = rng.random_range(0.4..=0.55);
    let d = rng.random_range(0.25..=0.35);
    let x_half = (width_m / 2.0 - w / 2.0 - 0.05).max(0.0);
    let x = rng.random_range(-x_half..=x_half);
    let z = (cam_z + rng.random_range(3.0..=18.0)).min(length_m - 1.0);
    let shirt = super::texture::random_colour(rng, 0.15, 0.85);
    let trousers = super::texture::random_colour(rng, 0.08, 0.35);
    let skin_tone = rng.random_range(0.35f32..=0.85);
    Occluder {
        x0: x - w / 2.0,
        x1: x + w / 2.0,
        z0: z,
        z1: z + d,
        height_m: rng.random_range(1.55..=1.9),
        shirt,
        trousers,
        skin: [skin_tone, skin_tone * 0.78, skin_tone * 0.62],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Pose {
        Pose {
            x_m: 0.2,
            z_m: 3.0,
            height_m: 1.0,
            yaw_rad: yaw_deg.to_radians(),
            pitch_rad: pitch_deg.to_radians(),
            roll_rad: roll_deg.to_radians(),
            hfov_rad: 60f64.to_radians(),
        }
    }

    #[test]
    fn camera_axes_are_orthonormal() {
        for (y, p, r) in [(0.0, 0.0, 0.0), (20.0, 7.0, -3.0), (-70.0, -3.0, 3.0)] {
            let c = CameraFrame::new(&pose(y, p, r), ImageSize::new(320, 240));
            for (a, b) in [(c.right, c.down), (c.right, c.fwd), (c.down, c.fwd)] {
                assert!(a.dot(b).abs() < 1e-12);
            }
            for a in [c.right, c.down, c.fwd] {
                assert!((a.norm() - 1.0).abs() < 1e-12);
            }
        }
    }

    /// A level camera looking straight down the corridor: by similar triangles a floor point
    /// (X, 0, Z) lands at u = cx + f·(X − x_c)/(Z − z_c), v = cy + f·h/(Z − z_c).
    #[test]
    fn level_camera_projects_by_similar_triangles() {
        let p = pose(0.0, 0.0, 0.0);
        let size = ImageSize::new(320, 240);
        let c = CameraFrame::new(&p, size);
        let f = 160.0 / 30f64.to_radians().tan();
        let q = c.project(V3::new(-1.0, 0.0, 8.0)).unwrap();
        assert!((q.u - (160.0 + f * (-1.2) / 5.0)).abs() < 1e-9);
        assert!((q.v - (120.0 + f * 1.0 / 5.0)).abs() < 1e-9);
        // The corridor direction vanishes at the principal point.
        let vp = c.project_direction(V3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((vp.u - 160.0).abs() < 1e-9 && (vp.v - 120.0).abs() < 1e-9);
        // Points behind the camera have no pixel.
        assert!(c.project(V3::new(0.0, 0.0, 2.0)).is_none());
    }

    /// Yawing left by ψ moves the VP right to cx + f·tan ψ; pitching down by φ moves it up to
    /// cy − f·tan φ (a level corridor direction seen by a camera tilted down).
    #[test]
    fn yaw_and_pitch_move_the_vp_by_tangents() {
        let size = ImageSize::new(320, 240);
        let f = 160.0 / 30f64.to_radians().tan();
        let vp = CameraFrame::new(&pose(12.0, 0.0, 0.0), size).project_direction(V3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((vp.u - (160.0 + f * 12f64.to_radians().tan())).abs() < 1e-9);
        assert!((vp.v - 120.0).abs() < 1e-9);
        let vp = CameraFrame::new(&pose(0.0, 6.0, 0.0), size).project_direction(V3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((vp.v - (120.0 - f * 6f64.to_radians().tan())).abs() < 1e-9);
        assert!((vp.u - 160.0).abs() < 1e-9);
    }

    #[test]
    fn ray_through_a_projected_pixel_points_back_at_the_point() {
        let c = CameraFrame::new(&pose(17.0, 5.0, 2.0), ImageSize::new(320, 240));
        let p = V3::new(-0.9, 0.0, 9.0);
        let px = c.project(p).unwrap();
        let d = c.ray(px.u, px.v);
        let to_p = p - c.origin;
        let t = to_p.dot(c.fwd);
        let err = (c.origin + d * t - p).norm();
        assert!(err < 1e-9, "{err}");
    }

    #[test]
    fn sampled_poses_land_on_the_requested_side_of_the_frame() {
        use rand::SeedableRng;
        let size = ImageSize::new(320, 240);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for i in 0..200 {
            let reliable = i % 3 != 0;
            let (scene, p) = sample(&mut rng, size, reliable, &SynthRanges::default());
            let vp = CameraFrame::new(&p, size).project_direction(V3::new(0.0, 0.0, 1.0)).unwrap();
            assert_eq!(size.contains(vp), reliable, "{i}: {vp:?} {p:?}");
            assert!(p.x_m.abs() <= scene.width_m / 2.0 - ranges::WALL_CLEARANCE_M);
            assert!(p.height_m < scene.height_m && p.z_m < scene.length_m);
        }
    }
}
