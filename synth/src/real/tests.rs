//! The realistic look keeps the ground truth exact: rendered edges follow the distorted image
//! of the 3-D lines, the VP is the distorted projection of the corridor direction, families are
//! disjoint, and images do not depend on the thread count.

use super::*;
use crate::render::render_with;
use crate::scene::{CameraFrame, Pose, Scene};
use crate::texture::Look;
use crate::truth::{CORRIDOR_DIRECTION, truth};
use crate::vec3::V3;
use corridor_core::camera::{ImageSize, Pixel};
use corridor_schema::SynthRanges;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const FLOOR: f32 = 0.1;
const WALL: f32 = 0.7;
const CEILING: f32 = 0.4;

fn plain(lens: Lens) -> Scene {
    Scene {
        width_m: 2.2,
        height_m: 2.6,
        length_m: 60.0,
        look: Look::realistic(RealLook::plain([FLOOR; 3], [WALL; 3], [CEILING; 3], lens)),
        occluders: vec![],
    }
}

fn pose(x: f64, yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Pose {
    Pose {
        x_m: x,
        z_m: 3.0,
        height_m: 1.1,
        yaw_rad: yaw_deg.to_radians(),
        pitch_rad: pitch_deg.to_radians(),
        roll_rad: roll_deg.to_radians(),
        hfov_rad: 62f64.to_radians(),
    }
}

/// Hand-derived: a camera yawed by ψ (no pitch or roll) sees the corridor direction at the
/// pinhole point x_u = tan ψ, y_u = 0; the division model puts it at x_d = 2·x_u / (1 +
/// √(1 − 4k·x_u²)).
#[test]
fn the_vp_is_the_distorted_projection_of_the_corridor_direction() {
    let size = ImageSize::new(320, 240);
    let k = -0.15;
    let p = pose(0.2, 20.0, 0.0, 0.0);
    let t = truth(&plain(Lens { k }), &p, size).unwrap();
    let f = 160.0 / 31f64.to_radians().tan();
    let xu = 20f64.to_radians().tan();
    let xd = 2.0 * xu / (1.0 + (1.0 - 4.0 * k * xu * xu).sqrt());
    assert!((t.vp.u - (160.0 + f * xd)).abs() < 1e-9, "{} vs {}", t.vp.u, 160.0 + f * xd);
    assert!((t.vp.v - 120.0).abs() < 1e-9);
    // The pinhole VP is more than a pixel away: the lens matters.
    let pinhole = truth(&plain(Lens::PINHOLE), &p, size).unwrap();
    assert!((pinhole.vp.u - t.vp.u).abs() > 1.0);
    // Mirror pose: mirrored VP and exactly −ω, lens included.
    let m = truth(&plain(Lens { k }), &p.mirrored(), size).unwrap();
    assert!((m.vp.u - (320.0 - t.vp.u)).abs() < 1e-9 && (m.omega.0 + t.omega.0).abs() < 1e-9);
    assert!(t.omega.0 > 0.0);
}

/// Sub-pixel column where row `j` crosses the level between colours a and b.
fn crossing(img: &image::RgbImage, j: u32, a: f32, b: f32, from_left: bool) -> Option<f64> {
    let level = f64::from((a + b) / 2.0 * 255.0);
    let val = |i: u32| f64::from(img.get_pixel(i, j)[1]);
    let w = img.width();
    let cols: Vec<u32> = if from_left { (0..w).collect() } else { (0..w).rev().collect() };
    for pair in cols.windows(2) {
        let (p, q) = (val(pair[0]), val(pair[1]));
        if (p - level) * (q - level) <= 0.0 && p != q {
            let t = (level - p) / (q - p);
            let (u0, u1) = (f64::from(pair[0]) + 0.5, f64::from(pair[1]) + 0.5);
            return Some(u0 + t * (u1 - u0));
        }
    }
    None
}

/// Distance from a pixel to a densely sampled image of the 3-D line a + s·(0, 0, 1), depth 0.5 m to s = 60 m
/// (samples even in inverse depth: even in the image).
fn dist_to_curve(cam: &CameraFrame, a: V3, q: Pixel) -> f64 {
    let depth0 = cam.fwd.dot(a - cam.origin);
    let rate = cam.fwd.dot(CORRIDOR_DIRECTION);
    let (inv0, inv1) = (1.0 / 0.5, 1.0 / (depth0 + rate * 60.0));
    (0..=20000)
        .map(|i| ((1.0 / (inv0 + (inv1 - inv0) * f64::from(i) / 20000.0)) - depth0) / rate)
        .filter_map(|s| cam.project(a + CORRIDOR_DIRECTION * s))
        .map(|p| (p.u - q.u).hypot(p.v - q.v))
        .fold(f64::INFINITY, f64::min)
}

/// With barrel distortion the rendered floor–wall edges lie within a pixel of the distorted
/// images of the 3-D edges, and more than a pixel off their pinhole images on some rows: the
/// pixels and the ground truth come from one lens model.
#[test]
fn rendered_edges_follow_the_distorted_lines() {
    let size = ImageSize::new(320, 240);
    let lens = Lens { k: -0.1 };
    let scene = plain(lens);
    let hw = scene.width_m / 2.0;
    let mut worst_pinhole_all = 0f64;
    // (Straight ahead and level the edges are radial lines, which radial distortion keeps
    // straight: every pose here has the VP off the centre.)
    for p in [pose(0.0, 4.0, 8.0, 0.0), pose(0.3, 8.0, 5.0, 2.0), pose(-0.3, -10.0, -3.0, -3.0)] {
        let img = render_with(&scene, &p, size, 4);
        let cam = CameraFrame::new(&p, size).with_lens(lens);
        let pin = CameraFrame::new(&p, size);
        let t = truth(&scene, &p, size).unwrap();
        let edges =
            [(V3::new(-hw, 0.0, 0.0), true, t.edges.floor_left), (V3::new(hw, 0.0, 0.0), false, t.edges.floor_right)];
        for (a, from_left, seg) in edges {
            // The rows the edge's image spans inside the frame (from the geometry), less a margin.
            let seg = seg.unwrap();
            let (v_lo, v_hi) = (seg[1].min(seg[3]) + 1.0, seg[1].max(seg[3]) - 1.0);
            let (mut worst, mut worst_pinhole, mut rows) = (0f64, 0f64, 0);
            for j in 0..size.height {
                let v = f64::from(j) + 0.5;
                if v < t.vp.v + 25.0 || v < v_lo || v > v_hi {
                    continue;
                }
                let Some(u) = crossing(&img, j, WALL, FLOOR, from_left) else { continue };
                // Only rows where the crossing is the floor–wall edge (not the frame border).
                if !(2.0..318.0).contains(&u) {
                    continue;
                }
                let q = Pixel::new(u, v);
                worst = worst.max(dist_to_curve(&cam, a, q));
                worst_pinhole = worst_pinhole.max(dist_to_curve(&pin, a, q));
                rows += 1;
            }
            assert!(rows >= 10, "{p:?}: {rows} rows");
            assert!(worst < 1.0, "{p:?}: an edge pixel is {worst:.3} px off the distorted line");
            worst_pinhole_all = worst_pinhole_all.max(worst_pinhole);
        }
        // The median point lies on the distorted centre line's image.
        let dm = dist_to_curve(&cam, V3::new(0.0, 0.0, 0.0), t.median);
        assert!(dm < 0.05, "{:?} {dm}", t.median);
    }
    // The check can fail: the pinhole images of the same lines are over a pixel off somewhere.
    assert!(worst_pinhole_all > 1.0, "the pinhole lines fit too ({worst_pinhole_all:.3} px)");
}

#[test]
fn realistic_images_are_identical_at_any_thread_count() {
    let size = ImageSize::new(96, 72);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    for seed in 0..3 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (scene, p) = sample::sample(&mut rng, size, true, &SynthRanges::default(), &Domain::default());
        let a = one.install(|| render_with(&scene, &p, size, 2));
        let b = three.install(|| render_with(&scene, &p, size, 2));
        assert_eq!(a.as_raw(), b.as_raw());
    }
}

#[test]
fn sampled_poses_land_on_the_requested_side_through_the_lens() {
    let size = ImageSize::new(320, 240);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let ranges = crate::write::SynthParams::realistic_ranges();
    let dom = Domain { distortion: 1.0, ..Domain::default() };
    for i in 0..120 {
        let reliable = i % 3 != 0;
        let (scene, p) = sample::sample(&mut rng, size, reliable, &ranges, &dom);
        let t = truth(&scene, &p, size).unwrap();
        assert_eq!(t.reliable, reliable, "{i}: {:?}", t.vp);
        assert!(scene.look.lens().k < 0.0);
        assert!(p.x_m.abs() <= scene.width_m / 2.0 - crate::scene::ranges::WALL_CLEARANCE_M);
    }
}

/// Family a and family b never share a floor pattern, a light shape or a kind of clutter.
#[test]
fn the_two_families_are_disjoint() {
    let size = ImageSize::new(64, 48);
    let ranges = crate::write::SynthParams::realistic_ranges();
    let mut seen = [std::collections::BTreeSet::new(), std::collections::BTreeSet::new()];
    for (f, fam) in [Family::A, Family::B].into_iter().enumerate() {
        let dom = Domain { family: fam, lockers: 1.0, cabinets: 1.0, plants: 1.0, bins: 1.0, ..Domain::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..60 {
            let (scene, _) = sample::sample(&mut rng, size, true, &ranges, &dom);
            let r = scene.look.realistic.as_ref().unwrap();
            let floor = format!("{:?}", r.floor.pattern);
            seen[f].insert(format!("floor {}", &floor[..floor.find(' ').unwrap_or(floor.len())]));
            let light = format!("{:?}", r.lights.shape);
            seen[f].insert(format!("light {}", &light[..light.find(' ').unwrap_or(light.len())]));
            let ceiling = format!("{:?}", r.ceiling.pattern);
            seen[f].insert(format!("ceiling {}", &ceiling[..ceiling.find(' ').unwrap_or(ceiling.len())]));
            for p in &r.props.items {
                match p.mat {
                    Mat::Locker { .. } => seen[f].insert("lockers".into()),
                    Mat::Cabinet { .. } => seen[f].insert("cabinets".into()),
                    Mat::Foliage(_) => seen[f].insert("plants".into()),
                    _ => false,
                };
            }
        }
    }
    let shared: Vec<_> = seen[0].intersection(&seen[1]).collect();
    assert!(shared.is_empty(), "shared by both families: {shared:?}");
    assert!(seen[0].contains("lockers") && seen[1].contains("plants") && seen[1].contains("cabinets"), "{seen:?}");
    assert!(seen[0].len() >= 6 && seen[1].len() >= 5, "{seen:?}");
}

/// `wide_hall`: at 1 every scene is a hall of its width and height ranges, the camera still
/// inside it and the VP still on the requested side; at 0 (the default) nothing of it is drawn
/// (400 eye-height renders of seed 4001 came out byte-identical to those made before it existed).
#[test]
fn wide_halls_are_drawn_from_their_ranges_and_leave_the_default_stream_alone() {
    let size = ImageSize::new(320, 240);
    let ranges = crate::write::SynthParams::realistic_ranges();
    let hall = Domain { wide_hall: 1.0, ..Domain::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for i in 0..60 {
        let reliable = i % 4 != 0;
        let (scene, p) = sample::sample(&mut rng, size, reliable, &ranges, &hall);
        assert!((7.0..=14.0).contains(&scene.width_m) && (3.5..=8.0).contains(&scene.height_m), "{i}");
        assert!(p.x_m.abs() <= scene.width_m / 2.0 - crate::scene::ranges::WALL_CLEARANCE_M);
        assert_eq!(truth(&scene, &p, size).unwrap().reliable, reliable, "{i}");
    }
    // The default draws corridors of the ordinary ranges (1.5–6 m wide), whatever wide_hall's
    // ranges are.
    let other_ranges = Domain { wide_hall_width_m: [20.0, 30.0], ..Domain::default() };
    for seed in 0..20 {
        let (a, pa) = sample::sample(&mut ChaCha8Rng::seed_from_u64(seed), size, true, &ranges, &Domain::default());
        let (b, pb) = sample::sample(&mut ChaCha8Rng::seed_from_u64(seed), size, true, &ranges, &other_ranges);
        assert!((1.5..=6.0).contains(&a.width_m));
        assert_eq!((a.width_m, a.height_m, a.length_m, pa.yaw_rad), (b.width_m, b.height_m, b.length_m, pb.yaw_rad));
    }
}

/// `open_sky`: at 1 every scene is a street of its width and height ranges with no ceiling —
/// a ray up from the camera (or up a side street) leaves into the sky — and no light fittings
/// or exposed-ceiling props (daylight only), the VP still on the requested side; at 0 (the
/// default) the same seeds draw the same scenes as before it existed (400 renders of seed 34
/// came out byte-identical), and the same ray meets a ceiling.
#[test]
fn open_sky_streets_have_the_sky_above_and_leave_the_default_stream_alone() {
    use super::shade::{Ctx, Kind, trace};
    let size = ImageSize::new(320, 240);
    let ranges = crate::write::SynthParams::realistic_ranges();
    let street = Domain { open_sky: 1.0, exposed_ceiling: 1.0, ..Domain::default() };
    let up = V3::new(0.0, 1.0, 0.3);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for i in 0..40 {
        let reliable = i % 4 != 0;
        let (scene, p) = sample::sample(&mut rng, size, reliable, &ranges, &street);
        assert!((8.0..=20.0).contains(&scene.width_m) && (8.0..=25.0).contains(&scene.height_m), "{i}");
        assert_eq!(truth(&scene, &p, size).unwrap().reliable, reliable, "{i}");
        let r = scene.look.realistic.as_ref().unwrap();
        assert!(r.street.is_some() && r.lights.count == 0, "{i}");
        assert!(!matches!(r.ceiling.pattern, CeilingPattern::Exposed { .. }), "{i}");
        let hit = trace(&Ctx::new(&scene, r), V3::new(p.x_m, p.height_m, p.z_m), up);
        assert!(hit.kind == Kind::Outside, "{i}: {:?}", hit.kind);
    }
    let other_ranges = Domain { open_sky_width_m: [30.0, 40.0], ..Domain::default() };
    for seed in 0..20 {
        let (a, pa) = sample::sample(&mut ChaCha8Rng::seed_from_u64(seed), size, true, &ranges, &Domain::default());
        let (b, pb) = sample::sample(&mut ChaCha8Rng::seed_from_u64(seed), size, true, &ranges, &other_ranges);
        assert_eq!(a, b, "seed {seed}");
        assert_eq!((pa.x_m, pa.yaw_rad), (pb.x_m, pb.yaw_rad));
        let r = a.look.realistic.as_ref().unwrap();
        assert!(r.street.is_none());
        let hit = trace(&Ctx::new(&a, r), V3::new(pa.x_m, pa.height_m, pa.z_m), up);
        assert!(matches!(hit.kind, Kind::Ceiling | Kind::Prop(_)), "seed {seed}: {:?}", hit.kind);
    }
}

/// A street's building front: bays of 2 m and storeys of 3 m with windows half of each put a
/// window's glass over z ∈ [0.5, 1.5] (+ 2 m per bay) and h ∈ [0.75, 2.25] (+ 3 m per storey)
/// above the ground storey, its 6 cm frame just inside that edge, the wall colour outside.
#[test]
fn a_facade_is_a_grid_of_framed_windows_on_the_wall_plane() {
    let st = Street {
        ground_m: 4.0,
        storey_m: 3.0,
        bay_m: 2.0,
        window_w: 0.5,
        window_h: 0.5,
        glass: [0.1, 0.1, 0.1],
        frame: [0.9, 0.0, 0.0],
        seed: 1,
    };
    let wall = [0.5, 0.5, 0.5];
    let fp = 1e-4;
    let lit = crate::texture::lerp(st.glass, [0.75, 0.72, 0.62], 0.6);
    let same = |a: Rgb, b: Rgb| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    let glass_or_lit = |c: Rgb| same(c, st.glass) || same(c, lit);
    for (bay, storey) in [(0.0, 0.0), (3.0, 2.0), (7.0, 5.0)] {
        let (z, h) = (bay * 2.0, storey * 3.0);
        assert!(glass_or_lit(shade::facade(&st, 0, z + 1.0, h + 1.5, wall, fp)), "bay {bay} storey {storey}");
        assert_eq!(shade::facade(&st, 0, z + 0.3, h + 1.5, wall, fp), wall);
        assert_eq!(shade::facade(&st, 0, z + 1.0, h + 0.5, wall, fp), wall);
        assert_eq!(shade::facade(&st, 0, z + 1.0, h + 2.5, wall, fp), wall);
        assert!(same(shade::facade(&st, 0, z + 0.53, h + 1.5, wall, fp), st.frame));
        assert!(same(shade::facade(&st, 0, z + 1.0, h + 2.22, wall, fp), st.frame));
    }
}
