//! Ray casting into the box corridor with adaptive anti-aliasing (one ray per pixel, then
//! `supersampling²` rays averaged on edges), rows rendered in parallel with rayon.
//!
//! Each pixel is a pure function of (scene, pose, pixel), so the image is byte-identical at any
//! thread count. Rays and projection share [`CameraFrame`], so an edge is drawn exactly where
//! the ground truth says it is.

use super::scene::{CameraFrame, Occluder, Pose, Scene};
use super::texture::{EndFeature, Rgb, hash01, line_coverage};
use super::vec3::V3;
use corridor_core::camera::ImageSize;
use image::RgbImage;
use rayon::prelude::*;

/// Rays per pixel side on edges: 2 ⇒ 4 rays for an edge pixel, 1 elsewhere.
pub const DEFAULT_SUPERSAMPLING: u32 = 2;

/// Which surface a ray hit first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    Floor,
    Ceiling,
    LeftWall,
    RightWall,
    EndWall,
    StartWall,
    /// Occluder index and the outward normal of the face hit.
    Person(usize, V3),
    /// Nothing (the camera is outside the corridor).
    Nothing,
}

/// The first surface along o + t·d (t > 0) and its t.
pub fn trace(scene: &Scene, o: V3, d: V3) -> (f64, Surface) {
    let hw = scene.width_m / 2.0;
    let mut best = (f64::INFINITY, Surface::Nothing);
    let mut consider = |t: f64, s: Surface| {
        if t > 0.0 && t < best.0 {
            best = (t, s);
        }
    };
    if d.y < 0.0 {
        consider(-o.y / d.y, Surface::Floor);
    } else if d.y > 0.0 {
        consider((scene.height_m - o.y) / d.y, Surface::Ceiling);
    }
    if d.x < 0.0 {
        consider((-hw - o.x) / d.x, Surface::LeftWall);
    } else if d.x > 0.0 {
        consider((hw - o.x) / d.x, Surface::RightWall);
    }
    if d.z > 0.0 {
        consider((scene.length_m - o.z) / d.z, Surface::EndWall);
    } else if d.z < 0.0 {
        consider(-o.z / d.z, Surface::StartWall);
    }
    for (i, b) in scene.occluders.iter().enumerate() {
        if let Some((t, n)) = hit_box(b, o, d) {
            consider(t, Surface::Person(i, n));
        }
    }
    best
}

/// Slab test against an occluder's box; the entry t and the outward normal of the entry face.
fn hit_box(b: &Occluder, o: V3, d: V3) -> Option<(f64, V3)> {
    let slab = |lo: f64, hi: f64, o: f64, d: f64| {
        let (t1, t2) = ((lo - o) / d, (hi - o) / d);
        if t1 < t2 { (t1, t2) } else { (t2, t1) }
    };
    let (xa, xb) = slab(b.x0, b.x1, o.x, d.x);
    let (ya, yb) = slab(0.0, b.height_m, o.y, d.y);
    let (za, zb) = slab(b.z0, b.z1, o.z, d.z);
    let enter = xa.max(ya).max(za);
    let exit = xb.min(yb).min(zb);
    if !(enter <= exit && enter > 0.0) {
        return None;
    }
    let n = if enter == xa {
        V3::new(-d.x.signum(), 0.0, 0.0)
    } else if enter == za {
        V3::new(0.0, 0.0, -d.z.signum())
    } else {
        V3::new(0.0, -d.y.signum(), 0.0)
    };
    Some((enter, n))
}

fn mul(a: Rgb, k: f32) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// Colour seen along one ray. `fp_per_m` is the footprint of a sub-pixel per metre of distance
/// (1 / (f·supersampling)); texture filters widen with it.
fn shade_ray(scene: &Scene, o: V3, d: V3, fp_per_m: f64) -> Rgb {
    let (t, surface) = trace(scene, o, d);
    if surface == Surface::Nothing {
        return [0.0; 3];
    }
    let look = &scene.look;
    let p = o + d * t;
    let dn = d * (1.0 / d.norm());
    let dist = t * d.norm();
    let normal = match surface {
        Surface::Floor => V3::new(0.0, 1.0, 0.0),
        Surface::Ceiling => V3::new(0.0, -1.0, 0.0),
        Surface::LeftWall => V3::new(1.0, 0.0, 0.0),
        Surface::RightWall => V3::new(-1.0, 0.0, 0.0),
        Surface::EndWall => V3::new(0.0, 0.0, -1.0),
        Surface::StartWall => V3::new(0.0, 0.0, 1.0),
        Surface::Person(_, n) => n,
        Surface::Nothing => V3::new(0.0, 1.0, 0.0),
    };
    let cos_inc = dn.dot(normal).abs().max(0.05);
    let fp = dist * fp_per_m / cos_inc;
    let light = look.ambient + look.lights.irradiance(p, normal, scene.height_m);
    let seed = look.noise_seed;
    match surface {
        Surface::Floor => {
            let mut c = mul(look.floor.albedo(p.x, p.z, fp, seed), light);
            if look.floor.gloss > 0.0 {
                // Mirror the ray in the floor and look up the ceiling light it would see: a
                // blurred reflection, stronger at grazing angles (Fresnel-like).
                let s = scene.height_m / -d.y;
                let q = V3::new(p.x + d.x * s, scene.height_m, p.z + d.z * s);
                if q.x.abs() < scene.width_m / 2.0 && q.z > 0.0 && q.z < scene.length_m {
                    let m = look.lights.panel(q.x, q.z, 0.12 + fp * 2.0);
                    if m > 0.0 {
                        let k = look.floor.gloss * m * (0.35 + 0.65 * (1.0 - cos_inc as f32));
                        c = [
                            c[0] + look.lights.emit[0] * k,
                            c[1] + look.lights.emit[1] * k,
                            c[2] + look.lights.emit[2] * k,
                        ];
                    }
                }
            }
            c
        }
        Surface::Ceiling => {
            let ceil = &look.ceiling;
            let mut a = ceil.base;
            if ceil.tile_m > 0.0 {
                let sx = line_coverage(p.x + scene.width_m / 2.0, ceil.tile_m, 0.015, fp);
                let sz = line_coverage(p.z, ceil.tile_m, 0.015, fp);
                a = mix(a, ceil.seam, 1.0 - (1.0 - sx) * (1.0 - sz));
            }
            let lit = mul(a, look.ambient + 0.25 * look.lights.power.min(1.0));
            mix(lit, look.lights.emit, look.lights.panel(p.x, p.z, fp.max(1e-3)))
        }
        Surface::LeftWall => mul(look.left.albedo(p.z, p.y, fp, seed), light),
        Surface::RightWall => mul(look.right.albedo(p.z, p.y, fp, seed ^ 1), light),
        Surface::StartWall => mul(look.start_wall, light),
        Surface::EndWall => {
            let soft = fp.max(1e-3);
            let base = mul(look.end_wall, light);
            match look.end_feature {
                EndFeature::None => base,
                EndFeature::Window { half_width_m, y0, y1 } => {
                    let inside = (half_width_m - p.x.abs()).min(p.y - y0).min(y1 - p.y);
                    let glass = [1.25, 1.3, 1.4];
                    let bars = line_coverage(p.x + half_width_m, half_width_m * 2.0 / 3.0, 0.05, fp);
                    let pane = mix(glass, [0.3, 0.3, 0.32], bars);
                    mix(base, pane, ((inside / soft + 0.5) as f32).clamp(0.0, 1.0))
                }
                EndFeature::Door { half_width_m, height_m, panel } => {
                    let inside = (half_width_m - p.x.abs()).min(height_m - p.y);
                    let split = 1.0 - line_coverage(p.x + 0.01, 10.0 * half_width_m, 0.02, fp);
                    mix(base, mul(panel, light * (0.4 + 0.6 * split)), ((inside / soft + 0.5) as f32).clamp(0.0, 1.0))
                }
            }
        }
        Surface::Person(i, _) => {
            let b = &scene.occluders[i];
            let a = if p.y > b.height_m - 0.25 {
                b.skin
            } else if p.y > b.height_m * 0.5 {
                b.shirt
            } else {
                b.trousers
            };
            mul(a, light)
        }
        Surface::Nothing => [0.0; 3],
    }
}

/// Render the corridor as seen from `pose`, with [`DEFAULT_SUPERSAMPLING`].
pub fn render(scene: &Scene, pose: &Pose, size: ImageSize) -> RgbImage {
    render_with(scene, pose, size, DEFAULT_SUPERSAMPLING)
}

/// A pixel is supersampled when one of its channels differs from a neighbour's by more than
/// this (on the 0..1 scale, ≈ 8 grey levels): edges get `supersampling²` rays, flat areas one.
const EDGE_CONTRAST: f32 = 0.03;

/// Render with adaptive anti-aliasing: one ray through each pixel centre (its texture filtered
/// over the whole pixel footprint), then `supersampling²` rays for every pixel whose centre
/// colour differs from a neighbour's, i.e. on geometric and texture edges. 1 = no supersampling.
pub fn render_with(scene: &Scene, pose: &Pose, size: ImageSize, supersampling: u32) -> RgbImage {
    if let Some(real) = &scene.look.realistic {
        return crate::real::post::render(scene, real, pose, size, supersampling);
    }
    let cam = CameraFrame::new(pose, size);
    let ss = supersampling.max(1);
    let (w, h) = (size.width as usize, size.height as usize);
    // Pass 1: the centre ray of every pixel, clipped, before exposure.
    let mut centre = vec![[0f32; 3]; w * h];
    let fp_pixel = 1.0 / cam.k.fx;
    centre.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let v = j as f64 + 0.5;
        for (i, c) in row.iter_mut().enumerate() {
            *c = clip(shade_ray(scene, cam.origin, cam.ray(i as f64 + 0.5, v), fp_pixel));
        }
    });
    // Pass 2: supersample where the image has edges, then expose, vignette, add noise, quantise.
    let mut img = RgbImage::new(size.width, size.height);
    img.par_chunks_mut(w * 3).enumerate().for_each(|(j, row)| {
        let fp_sub = 1.0 / (cam.k.fx * f64::from(ss));
        let inv = 1.0 / (ss * ss) as f32;
        for i in 0..w {
            let c0 = centre[j * w + i];
            let edge = ss > 1
                && [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|(di, dj)| {
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                        return false;
                    }
                    let n = centre[nj as usize * w + ni as usize];
                    (0..3).any(|k| (n[k] - c0[k]).abs() > EDGE_CONTRAST)
                });
            let c = if edge {
                let mut acc = [0f32; 3];
                for b in 0..ss {
                    let v = j as f64 + (f64::from(b) + 0.5) / f64::from(ss);
                    for a in 0..ss {
                        let u = i as f64 + (f64::from(a) + 0.5) / f64::from(ss);
                        let s = clip(shade_ray(scene, cam.origin, cam.ray(u, v), fp_sub));
                        for k in 0..3 {
                            acc[k] += s[k];
                        }
                    }
                }
                [acc[0] * inv, acc[1] * inv, acc[2] * inv]
            } else {
                c0
            };
            finish(&scene.look, &cam, size, i as u32, j as u32, c, &mut row[i * 3..i * 3 + 3]);
        }
    });
    img
}

/// Clip each ray before averaging: a light panel saturates, its edge stays soft.
fn clip(c: Rgb) -> Rgb {
    [c[0].min(1.0), c[1].min(1.0), c[2].min(1.0)]
}

/// Camera response of one pixel: exposure and white balance, vignetting, sensor noise (a hash
/// of the pixel, not a random stream), rounding to 8 bits.
fn finish(look: &super::texture::Look, cam: &CameraFrame, size: ImageSize, i: u32, j: u32, c: Rgb, out: &mut [u8]) {
    let (cx, cy) = (cam.k.cx, cam.k.cy);
    let (du, dv) = (f64::from(i) + 0.5 - cx, f64::from(j) + 0.5 - cy);
    let vig = 1.0 - look.vignette * ((du * du + dv * dv) / (cx * cx + cy * cy)) as f32;
    let sigma6 = look.noise_sigma * 6f32.sqrt();
    let pixel_id = i64::from(j) * i64::from(size.width) + i64::from(i);
    for k in 0..3 {
        let mut x = c[k] * look.exposure * look.tint[k] * vig * 255.0;
        if sigma6 > 0.0 {
            // Triangular noise (sum of two uniforms) with the requested standard deviation.
            let n =
                hash01(look.noise_seed, pixel_id, 2 * k as i64) + hash01(look.noise_seed, pixel_id, 2 * k as i64 + 1);
            x += (n - 1.0) * sigma6;
        }
        out[k] = x.round().clamp(0.0, 255.0) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Look;
    use crate::truth::truth;
    use corridor_core::camera::Pixel;

    const FLOOR: f32 = 0.1;
    const WALL: f32 = 0.9;
    const CEILING: f32 = 0.5;

    fn plain_scene() -> Scene {
        Scene {
            width_m: 2.2,
            height_m: 2.6,
            length_m: 60.0,
            look: Look::plain([FLOOR; 3], [WALL; 3], [CEILING; 3]),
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

    /// Sub-pixel column where row `j` crosses the level between colours `a` and `b`, scanning
    /// from the left (`from_left`) or the right; pixel centres are at i + 0.5.
    fn crossing(img: &RgbImage, j: u32, a: f32, b: f32, from_left: bool) -> Option<f64> {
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

    fn dist_to_line(p: Pixel, a: Pixel, b: Pixel) -> f64 {
        let (dx, dy) = (b.u - a.u, b.v - a.v);
        ((p.u - a.u) * dy - (p.v - a.v) * dx).abs() / dx.hypot(dy)
    }

    /// The acceptance test: the four edges found in the rendered pixels (the sub-pixel
    /// wall/floor and wall/ceiling transitions of each row) lie within 1 px of the line through
    /// the ground-truth VP and the projection of a known 3-D point of that edge.
    #[test]
    fn rendered_edges_lie_on_lines_through_the_ground_truth_vp() {
        let size = ImageSize::new(320, 240);
        let scene = plain_scene();
        let hw = scene.width_m / 2.0;
        for p in [pose(0.0, 0.0, 0.0, 0.0), pose(0.35, 9.0, 6.0, 2.5), pose(-0.4, -12.0, -2.0, -3.0)] {
            let img = render_with(&scene, &p, size, 4);
            let t = truth(&scene, &p, size).unwrap();
            let cam = CameraFrame::new(&p, size);
            let on_edge = |x: f64, y: f64| cam.project(V3::new(x, y, p.z_m + 2.5)).unwrap();
            let e = t.edges;
            let cases = [
                ("floor-left", on_edge(-hw, 0.0), e.floor_left, WALL, FLOOR, true, 1.0),
                ("floor-right", on_edge(hw, 0.0), e.floor_right, WALL, FLOOR, false, 1.0),
                ("ceiling-left", on_edge(-hw, scene.height_m), e.ceiling_left, WALL, CEILING, true, -1.0),
                ("ceiling-right", on_edge(hw, scene.height_m), e.ceiling_right, WALL, CEILING, false, -1.0),
            ];
            for (name, known, seg, a, b, from_left, side) in cases {
                // The rows the edge spans inside the frame (from the geometry), less a margin.
                let seg = seg.unwrap();
                let (v_lo, v_hi) = (seg[1].min(seg[3]) + 1.0, seg[1].max(seg[3]) - 1.0);
                let mut checked = 0;
                let mut worst: f64 = 0.0;
                // A VP 3 px off must be caught: the check can fail.
                let wrong = Pixel::new(t.vp.u + 3.0, t.vp.v);
                let mut worst_wrong: f64 = 0.0;
                for j in 0..size.height {
                    let v = f64::from(j) + 0.5;
                    // Rows at least 25 px from the VP (away from the far end wall) towards the edge.
                    if (v - t.vp.v) * side < 25.0 || v < v_lo || v > v_hi {
                        continue;
                    }
                    let Some(u) = crossing(&img, j, a, b, from_left) else { continue };
                    let d = dist_to_line(Pixel::new(u, v), t.vp, known);
                    worst = worst.max(d);
                    worst_wrong = worst_wrong.max(dist_to_line(Pixel::new(u, v), wrong, known));
                    checked += 1;
                }
                assert!(checked >= 10, "{name}: only {checked} rows crossed the edge for {p:?}");
                assert!(worst < 1.0, "{name}: a rendered edge pixel is {worst:.3} px off the line ({p:?})");
                assert!(worst_wrong > 1.0, "{name}: a 3 px VP error went unnoticed ({worst_wrong:.3})");
                eprintln!("{name}: {checked} rows, worst {worst:.3} px (3 px VP error: {worst_wrong:.2} px)");
            }
        }
    }

    #[test]
    fn the_image_is_identical_at_any_thread_count() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let size = ImageSize::new(96, 72);
        let (scene, p) = crate::scene::sample(&mut rng, size, true, &corridor_schema::SynthRanges::default());
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let a = one.install(|| render(&scene, &p, size));
        let b = three.install(|| render(&scene, &p, size));
        assert_eq!(a.as_raw(), b.as_raw());
    }

    #[test]
    fn an_occluder_in_front_hides_the_corridor_behind_it() {
        let size = ImageSize::new(64, 48);
        let mut scene = plain_scene();
        let p = pose(0.0, 0.0, 0.0, 0.0);
        let before = render_with(&scene, &p, size, 1);
        scene.occluders.push(Occluder {
            x0: -0.25,
            x1: 0.25,
            z0: 5.0,
            z1: 5.3,
            height_m: 1.8,
            shirt: [1.0, 0.0, 0.0],
            trousers: [0.0, 0.0, 1.0],
            skin: [0.8, 0.6, 0.5],
        });
        let after = render_with(&scene, &p, size, 1);
        // The image centre looks at the person's torso (y = 1.1 m at 2 m distance): pure red.
        assert_eq!(after.get_pixel(32, 24).0, [255, 0, 0]);
        assert_ne!(before.get_pixel(32, 24), after.get_pixel(32, 24));
        // A corner pixel is unaffected.
        assert_eq!(before.get_pixel(0, 0), after.get_pixel(0, 0));
    }
}
