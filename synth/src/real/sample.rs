//! Draw a realistic corridor and a handheld camera in it.
//!
//! Everything comes from one ChaCha8 stream in a fixed order, so the scene is a pure function
//! of the stream; the per-pixel detail (textures, noise) is hashed from positions, not drawn.

use super::domain::{Domain, Family};
use super::props::{Mat, Prop, Props, Shape};
use super::*;
use crate::lens::Lens;
use crate::scene::{Pose, Scene, choose_yaw, ranges::WALL_CLEARANCE_M};
use crate::texture::{Look, Rgb, lerp, near, random_colour, scale};
use crate::vec3::V3;
use corridor_core::camera::ImageSize;
use corridor_schema::SynthRanges;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo { rng.random_range(lo..=hi) } else { lo }
}

fn uniform32(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f32 {
    uniform(rng, r) as f32
}

/// Pick one entry of the family's half of `list`.
fn pick<T: Copy>(rng: &mut ChaCha8Rng, fam: Family, list: &[T]) -> T {
    let allowed = fam.filter(list);
    allowed[rng.random_range(0..allowed.len())]
}

/// A colour near one entry of the family's half of a palette.
fn paint(rng: &mut ChaCha8Rng, fam: Family, palette: &[Rgb]) -> Rgb {
    let allowed = fam.filter(palette);
    near(rng, &allowed)
}

/// Index drawn with the given weights, restricted to the family's indices (renormalised; if
/// the family allows none with weight, its first allowed index).
fn weighted(rng: &mut ChaCha8Rng, fam: Family, weights: &[f64]) -> usize {
    let w: Vec<f64> = weights.iter().enumerate().map(|(i, &w)| if fam.allows(i) { w.max(0.0) } else { 0.0 }).collect();
    let total: f64 = w.iter().sum();
    if total <= 0.0 {
        return (0..weights.len()).find(|i| fam.allows(*i)).unwrap_or(0);
    }
    let mut x = rng.random_range(0.0..total);
    for (i, wi) in w.iter().enumerate() {
        if x < *wi {
            return i;
        }
        x -= wi;
    }
    w.len() - 1
}

/// RGB of a light of colour temperature `kelvin`, normalised to a luminance of 1 (a fit to the
/// Planckian locus in sRGB, after Tanner Helland's approximation).
pub fn kelvin_rgb(kelvin: f64) -> Rgb {
    let t = (kelvin / 100.0).clamp(10.0, 400.0);
    let r = if t <= 66.0 { 255.0 } else { 329.698_727_446 * (t - 60.0).powf(-0.133_204_759_2) };
    let g = if t <= 66.0 {
        99.470_802_586_1 * t.ln() - 161.119_568_166_1
    } else {
        288.122_169_528_3 * (t - 60.0).powf(-0.075_514_849_2)
    };
    let b = if t >= 66.0 {
        255.0
    } else if t <= 19.0 {
        0.0
    } else {
        138.517_731_223_1 * (t - 10.0).ln() - 305.044_792_730_7
    };
    let c = [r.clamp(0.0, 255.0) / 255.0, g.clamp(0.0, 255.0) / 255.0, b.clamp(0.0, 255.0) / 255.0];
    let lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    [(c[0] / lum) as f32, (c[1] / lum) as f32, (c[2] / lum) as f32]
}

const WALL_PAINTS: &[Rgb] = &[
    [0.88, 0.87, 0.83],
    [0.80, 0.82, 0.84],
    [0.90, 0.84, 0.70],
    [0.70, 0.79, 0.72],
    [0.93, 0.92, 0.90],
    [0.66, 0.72, 0.82],
    [0.84, 0.70, 0.62],
    [0.60, 0.60, 0.60],
    [0.95, 0.95, 0.93],
    [0.30, 0.38, 0.52],
    [0.78, 0.74, 0.66],
    [0.36, 0.48, 0.40],
    [0.92, 0.80, 0.55],
    [0.72, 0.72, 0.74],
    // Whites and light greys, the commonest corridor walls (both families get three).
    [0.90, 0.90, 0.88],
    [0.86, 0.86, 0.86],
    [0.92, 0.90, 0.85],
    [0.82, 0.83, 0.85],
    [0.95, 0.94, 0.92],
    [0.78, 0.78, 0.78],
];
const FLOOR_COLOURS: &[Rgb] = &[
    [0.55, 0.52, 0.48],
    [0.35, 0.33, 0.32],
    [0.62, 0.60, 0.56],
    [0.45, 0.30, 0.22],
    [0.28, 0.34, 0.42],
    [0.70, 0.66, 0.58],
    [0.22, 0.22, 0.24],
    [0.50, 0.44, 0.36],
    [0.40, 0.45, 0.40],
    [0.75, 0.74, 0.72],
    [0.58, 0.38, 0.30],
    [0.15, 0.15, 0.16],
];
const DOOR_COLOURS: &[Rgb] = &[
    [0.52, 0.34, 0.20],
    [0.62, 0.46, 0.30],
    [0.30, 0.40, 0.58],
    [0.80, 0.80, 0.78],
    [0.55, 0.18, 0.15],
    [0.25, 0.25, 0.27],
    [0.70, 0.58, 0.40],
    [0.35, 0.50, 0.40],
];
const LOCKER_COLOURS: &[Rgb] = &[
    [0.55, 0.58, 0.62],
    [0.20, 0.35, 0.60],
    [0.65, 0.20, 0.18],
    [0.30, 0.50, 0.35],
    [0.80, 0.78, 0.72],
    [0.85, 0.55, 0.20],
    [0.35, 0.36, 0.40],
    [0.70, 0.70, 0.30],
];
const CLOTHES: &[Rgb] = &[
    [0.10, 0.10, 0.12],
    [0.85, 0.85, 0.85],
    [0.15, 0.20, 0.40],
    [0.60, 0.10, 0.10],
    [0.30, 0.45, 0.30],
    [0.75, 0.65, 0.45],
    [0.40, 0.40, 0.42],
    [0.90, 0.70, 0.20],
    [0.20, 0.45, 0.70],
    [0.50, 0.30, 0.45],
];
const SKIN: &[Rgb] =
    &[[0.85, 0.66, 0.55], [0.70, 0.50, 0.38], [0.45, 0.30, 0.22], [0.92, 0.75, 0.65], [0.60, 0.42, 0.30]];
const HAIR: &[Rgb] =
    &[[0.08, 0.06, 0.05], [0.30, 0.20, 0.12], [0.55, 0.42, 0.25], [0.60, 0.60, 0.60], [0.15, 0.10, 0.08]];

/// Draw a realistic corridor, a camera pose in it whose (distorted) VP lies inside the frame
/// (`reliable`) or outside it, and the look.
pub fn sample(rng: &mut ChaCha8Rng, size: ImageSize, reliable: bool, r: &SynthRanges, dom: &Domain) -> (Scene, Pose) {
    let mut width_m = uniform(rng, r.corridor_width_m);
    let mut height_m = uniform(rng, r.corridor_height_m);
    // Drawn only when it can happen, so that wide_hall = 0 keeps every seed's stream.
    if dom.wide_hall > 0.0 && rng.random_bool(dom.wide_hall) {
        width_m = uniform(rng, dom.wide_hall_width_m);
        height_m = uniform(rng, dom.wide_hall_height_m);
    }
    let open_sky = dom.open_sky > 0.0 && rng.random_bool(dom.open_sky);
    if open_sky {
        width_m = uniform(rng, dom.open_sky_width_m);
        height_m = uniform(rng, dom.open_sky_height_m);
    }
    let mut length_m = uniform(rng, dom.length_m);
    let half_free = (width_m / 2.0 - WALL_CLEARANCE_M).max(0.0);
    let mut pose = Pose {
        x_m: rng.random_range(-half_free..=half_free) * dom.lateral_share,
        z_m: uniform(rng, dom.cam_z_m),
        height_m: uniform(rng, r.camera_height_m).min(height_m - 0.3),
        yaw_rad: 0.0,
        pitch_rad: uniform(rng, r.pitch_deg).to_radians(),
        roll_rad: uniform(rng, r.roll_deg).to_radians(),
        hfov_rad: uniform(rng, r.hfov_deg).to_radians(),
    };
    // (A street does not end in a wall a few metres ahead; the draw is kept for the stream.)
    if rng.random_bool(dom.end_near) && !open_sky {
        length_m = pose.z_m + uniform(rng, dom.end_ahead_m);
    }
    let lens = if rng.random_bool(dom.distortion) { Lens { k: uniform(rng, dom.distortion_k) } } else { Lens::PINHOLE };
    choose_yaw(rng, &mut pose, size, reliable, lens);
    let real = sample_look(rng, size, width_m, height_m, length_m, &pose, lens, dom, open_sky);
    (Scene { width_m, height_m, length_m, look: Look::realistic(real), occluders: vec![] }, pose)
}

/// What stands against a wall over [z0, z1] (features and props), to keep things apart.
#[derive(Default)]
struct Occupancy {
    spans: [Vec<(f64, f64)>; 2],
}

impl Occupancy {
    fn free(&self, side: usize, z0: f64, z1: f64) -> bool {
        self.spans[side].iter().all(|&(a, b)| z1 + 0.1 < a || z0 > b + 0.1)
    }
    fn take(&mut self, side: usize, z0: f64, z1: f64) {
        self.spans[side].push((z0, z1));
    }
}

#[allow(clippy::too_many_arguments)]
fn sample_look(
    rng: &mut ChaCha8Rng,
    size: ImageSize,
    width_m: f64,
    height_m: f64,
    length_m: f64,
    pose: &Pose,
    lens: Lens,
    dom: &Domain,
    open_sky: bool,
) -> RealLook {
    let fam = dom.family;
    let hw = width_m / 2.0;
    let seed: u64 = rng.random();

    // Floor.
    let floor_kind = weighted(rng, fam, &[1.0, 0.6, 0.5, 0.8, 0.7, 0.6, 0.9]);
    let base = paint(rng, fam, FLOOR_COLOURS);
    let alt =
        if rng.random_bool(0.5) { paint(rng, fam, FLOOR_COLOURS) } else { scale(base, rng.random_range(0.6..=1.3)) };
    let pattern = match floor_kind {
        0 => FloorPattern::Tiles {
            size_m: rng.random_range(0.3..=0.9),
            grout_m: rng.random_range(0.003..=0.012),
            jitter: rng.random_range(0.0..=0.12),
        },
        1 => FloorPattern::Checker { size_m: rng.random_range(0.3..=0.6) },
        2 => FloorPattern::Carpet { fleck: rng.random_range(0.05..=0.2), blotch: rng.random_range(0.03..=0.15) },
        3 => FloorPattern::Concrete { mottle: rng.random_range(0.05..=0.25) },
        4 => FloorPattern::Terrazzo { speck: rng.random_range(0.2..=0.6) },
        5 => FloorPattern::Planks { width_m: rng.random_range(0.12..=0.3), length_m: rng.random_range(0.8..=2.0) },
        _ => FloorPattern::Lino { mottle: rng.random_range(0.02..=0.1) },
    };
    let carpet = matches!(pattern, FloorPattern::Carpet { .. });
    let glossy = !carpet && rng.random_bool(dom.glossy_floor);
    let gloss = if glossy { uniform32(rng, dom.gloss) } else { rng.random_range(0.0..=0.08) };
    let mut guides = Vec::new();
    if !carpet && rng.random_bool(0.15) {
        let colour = near(rng, &[[0.85, 0.75, 0.2], [0.2, 0.4, 0.7], [0.85, 0.85, 0.85], [0.2, 0.55, 0.3]]);
        let x = rng.random_range(-hw * 0.5..=hw * 0.5);
        guides.push((x, rng.random_range(0.03..=0.08), colour));
        if rng.random_bool(0.4) {
            guides.push((x + rng.random_range(0.15..=0.3), rng.random_range(0.03..=0.06), colour));
        }
    }
    let floor = Floor {
        pattern,
        base,
        alt,
        gloss,
        f0: rng.random_range(0.03..=0.12),
        blur_m: rng.random_range(1.5..=15.0),
        roughness: rng.random_range(0.0..=0.06),
        guides,
    };

    // Lights.
    let k_main = uniform(rng, dom.light_kelvin);
    let mixed = rng.random_bool(dom.mixed_temperature);
    let k_alt = if mixed { uniform(rng, dom.light_kelvin) } else { k_main };
    let shape_kind = weighted(rng, fam, &[1.0 - dom.strip_lights - dom.spot_lights, dom.strip_lights, dom.spot_lights]);
    // Ceiling kinds: tiles 0, plain 1, exposed 2 (family a: tiles and exposed, b: plain).
    // (Drawn under the open sky too, so the rest of the stream stays the same.)
    let exposed = fam.allows(2) && rng.random_bool(dom.exposed_ceiling) && !open_sky;
    let (shape, spacing_m) = match shape_kind {
        0 => (
            LightShape::Panel {
                half_along_m: rng.random_range(0.3..=0.6),
                half_across_m: rng.random_range(0.15..=0.6),
            },
            rng.random_range(2.0..=4.5),
        ),
        1 => {
            let half_along_m = rng.random_range(0.5..=1.6);
            (
                LightShape::Strip { half_along_m, half_across_m: rng.random_range(0.03..=0.1) },
                half_along_m * 2.0 + rng.random_range(0.0..=2.5),
            )
        }
        _ => (LightShape::Spot { radius_m: rng.random_range(0.06..=0.15) }, rng.random_range(1.2..=3.0)),
    };
    let nrows = if width_m > 3.5 {
        rng.random_range(1..=3)
    } else if width_m > 2.4 {
        rng.random_range(1..=2)
    } else {
        1
    };
    let rows: Vec<f64> = if nrows == 1 {
        vec![if rng.random_bool(0.8) { 0.0 } else { rng.random_range(-hw * 0.5..=hw * 0.5) }]
    } else {
        (0..nrows).map(|i| -hw * 0.6 + 1.2 * hw * f64::from(i) / f64::from(nrows - 1)).collect()
    };
    let z0 = rng.random_range(0.3..=2.0);
    let emit_level = rng.random_range(2.0..=7.0f32);
    let lights = Lights {
        shape,
        rows,
        z0,
        spacing_m,
        count: if open_sky { 0 } else { ((length_m - z0 - 0.3) / spacing_m).floor().max(0.0) as u32 + 1 },
        emit: scale(kelvin_rgb(k_main), emit_level),
        emit_alt: scale(kelvin_rgb(k_alt), emit_level * rng.random_range(0.7..=1.2)),
        mixed: if mixed { rng.random_range(0.2..=0.6) } else { 0.0 },
        power: rng.random_range(0.35..=0.9) * if spacing_m < 2.0 { 0.7 } else { 1.0 },
        drop_m: if exposed { rng.random_range(0.2..=0.8) } else { 0.0 },
        off: uniform32(rng, dom.lights_off),
        seed: rng.random(),
        table: vec![],
    }
    .indexed();

    // Ceiling.
    let ceiling = if exposed {
        Ceiling {
            pattern: CeilingPattern::Exposed { beam_m: rng.random_range(2.5..=6.0) },
            base: near(rng, &[[0.18, 0.18, 0.19], [0.35, 0.35, 0.36], [0.55, 0.55, 0.55], [0.75, 0.75, 0.74]]),
        }
    } else if weighted(rng, fam, &[0.65, 0.35]) == 0 {
        Ceiling {
            pattern: CeilingPattern::Tiles { size_m: pick(rng, Family::All, &[0.6, 0.6, 1.2]), seam: [0.5, 0.5, 0.5] },
            base: near(rng, &[[0.86, 0.86, 0.85], [0.78, 0.78, 0.76]]),
        }
    } else {
        Ceiling {
            pattern: CeilingPattern::Plain,
            base: near(rng, &[[0.9, 0.9, 0.88], [0.82, 0.8, 0.76], [0.7, 0.72, 0.74]]),
        }
    };

    // Walls.
    let wall_base = paint(rng, fam, WALL_PAINTS);
    let other_base = if rng.random_bool(0.75) { wall_base } else { paint(rng, fam, WALL_PAINTS) };
    let wall_pattern = match weighted(rng, fam, &[1.0, 0.35, 0.25, 0.3]) {
        0 => WallPattern::Paint,
        1 => WallPattern::Blocks {
            w_m: rng.random_range(0.38..=0.42),
            h_m: rng.random_range(0.19..=0.21),
            mortar: scale(wall_base, 0.8),
        },
        2 => WallPattern::Panels { w_m: rng.random_range(0.6..=1.25), seam: scale(wall_base, 0.55) },
        _ => WallPattern::Tiles { size_m: rng.random_range(0.1..=0.3), grout: scale(wall_base, 0.85) },
    };
    let door_panel = paint(rng, fam, DOOR_COLOURS);
    let door_frame = near(rng, &[[0.25, 0.25, 0.25], [0.85, 0.85, 0.85], [0.5, 0.35, 0.2], [0.6, 0.6, 0.62]]);
    let glass_side = rng.random_bool(dom.glass_wall).then(|| rng.random_range(0..2usize));
    let lower = rng.random_bool(0.3).then(|| (rng.random_range(0.8..=1.3), paint(rng, fam, WALL_PAINTS)));
    let skirting_m = if rng.random_bool(0.8) { rng.random_range(0.05..=0.18) } else { 0.0 };
    let skirting = near(rng, &[[0.2, 0.2, 0.2], [0.45, 0.3, 0.2], [0.85, 0.85, 0.85], [0.35, 0.35, 0.4]]);
    let mut occ = Occupancy::default();
    let mut walls = Vec::with_capacity(2);
    let mut stairs_left = rng.random_bool(dom.stairs);
    for side in 0..2 {
        let base = if side == 0 { wall_base } else { other_base };
        let mut features = Vec::new();
        let mut glass_share = 0.0f32;
        if glass_side == Some(side) {
            // A glass walkway: glass from a low parapet to near the ceiling, end to end.
            let y0 = if rng.random_bool(0.4) { 0.0 } else { rng.random_range(0.3..=1.0) };
            let f = Feature {
                z0: 0.0,
                z1: length_m,
                kind: FeatureKind::Window {
                    y0,
                    y1: height_m - rng.random_range(0.0..=0.4),
                    mullion_m: rng.random_range(1.0..=3.0),
                    frame: near(rng, &[[0.2, 0.2, 0.22], [0.75, 0.75, 0.76], [0.5, 0.5, 0.52]]),
                },
            };
            occ.take(side, 0.0, length_m);
            features.push(f);
            glass_share = 0.9;
        } else {
            let windows = rng.random_bool(dom.windows);
            let openings = rng.random_bool(dom.openings);
            let open_doors = rng.random_bool(dom.open_doors);
            let boards = fam.allows(6) && rng.random_bool(dom.notice_boards);
            let posters = fam.allows(7) && rng.random_bool(dom.posters);
            let window_style = (
                rng.random_range(1.0..=2.5),
                rng.random_range(0.7..=1.1),
                height_m - rng.random_range(0.25..=0.6),
                rng.random_range(0.6..=1.5),
            );
            let gap = rng.random_range(1.5..=7.0);
            let mut z = rng.random_range(0.3..=4.0);
            let mut n_windows = 0;
            while z < length_m - 1.5 {
                let weights = [
                    0.9,
                    if open_doors { 0.35 } else { 0.0 },
                    if openings { 0.12 } else { 0.0 },
                    if posters { 0.35 } else { 0.0 },
                    if boards { 0.3 } else { 0.0 },
                    if windows { 1.2 } else { 0.0 },
                    if stairs_left { 0.15 } else { 0.0 },
                ];
                let kind = weighted(rng, Family::All, &weights);
                let (w, kind) = match kind {
                    0 | 1 => {
                        let w = rng.random_range(0.85..=1.3);
                        let y1 = rng.random_range(2.0..=2.3f64).min(height_m - 0.15);
                        if kind == 0 {
                            let panel = if rng.random_bool(0.7) {
                                near(rng, &[door_panel])
                            } else {
                                paint(rng, fam, DOOR_COLOURS)
                            };
                            (
                                w,
                                FeatureKind::Door {
                                    y1,
                                    panel,
                                    frame: door_frame,
                                    handle_at_z1: rng.random_bool(0.5),
                                    vision: rng.random_bool(0.3),
                                },
                            )
                        } else {
                            let grow = (rng.random_range(0.3..=3.0), rng.random_range(0.3..=3.0));
                            let side_def = Side {
                                kind: SideKind::Room,
                                depth_m: rng.random_range(2.5..=7.0),
                                z0: z - grow.0,
                                z1: z + w + grow.1,
                                height_m: rng.random_range(2.5..=3.2f64).max(y1 + 0.2),
                                floor: paint(rng, fam, FLOOR_COLOURS),
                                wall: paint(rng, fam, WALL_PAINTS),
                                ceiling: [0.85, 0.85, 0.84],
                                light: rng.random_range(0.2..=1.4),
                                leaf: Some((
                                    if rng.random_bool(0.7) {
                                        near(rng, &[door_panel])
                                    } else {
                                        paint(rng, fam, DOOR_COLOURS)
                                    },
                                    rng.random_bool(0.5),
                                )),
                                far_window: rng.random_bool(0.5),
                            };
                            (w, FeatureKind::Opening { y1, side: side_def })
                        }
                    }
                    2 | 6 => {
                        let stairs = kind == 6;
                        let w = if stairs {
                            rng.random_range(1.2..=2.5)
                        } else {
                            rng.random_range(1.4..=3.5f64).min(length_m / 6.0)
                        };
                        let depth_m = if stairs { rng.random_range(3.0..=6.0) } else { rng.random_range(4.0..=30.0) };
                        let kind_side = if stairs {
                            stairs_left = false;
                            SideKind::Stairs {
                                rise_m: rng.random_range(0.15..=0.18),
                                run_m: rng.random_range(0.26..=0.32),
                                steps: 14,
                            }
                        } else {
                            SideKind::Corridor
                        };
                        let side_def = Side {
                            kind: kind_side,
                            depth_m,
                            z0: z,
                            z1: z + w,
                            height_m: if stairs { height_m + 2.0 } else { height_m },
                            floor: if rng.random_bool(0.7) {
                                base_floor_like(rng, &floor)
                            } else {
                                paint(rng, fam, FLOOR_COLOURS)
                            },
                            wall: if rng.random_bool(0.6) { base } else { paint(rng, fam, WALL_PAINTS) },
                            ceiling: ceiling.base,
                            light: rng.random_range(0.4..=1.3),
                            leaf: None,
                            far_window: rng.random_bool(0.4),
                        };
                        (w, FeatureKind::Opening { y1: height_m, side: side_def })
                    }
                    3 => {
                        let w = rng.random_range(0.4..=1.2);
                        let y0: f64 = rng.random_range(1.0..=1.5);
                        let y1 = (y0 + rng.random_range(0.4..=0.9)).min(height_m - 0.2);
                        let colours = [
                            random_colour(rng, 0.1, 0.95),
                            random_colour(rng, 0.1, 0.95),
                            random_colour(rng, 0.1, 0.95),
                        ];
                        (w, FeatureKind::Poster { y0, y1, colours })
                    }
                    4 => {
                        let w = rng.random_range(0.8..=2.4);
                        let y0: f64 = rng.random_range(0.9..=1.2);
                        let y1 = (y0 + rng.random_range(0.6..=1.2)).min(height_m - 0.2);
                        let frame = near(rng, &[[0.45, 0.3, 0.18], [0.7, 0.7, 0.72], [0.2, 0.2, 0.22]]);
                        let cork =
                            near(rng, &[[0.62, 0.45, 0.28], [0.3, 0.36, 0.5], [0.35, 0.45, 0.3], [0.85, 0.85, 0.85]]);
                        (w, FeatureKind::Board { y0, y1, frame, cork, seed: rng.random() })
                    }
                    _ => {
                        n_windows += 1;
                        (
                            window_style.0,
                            FeatureKind::Window {
                                y0: window_style.1,
                                y1: window_style.2,
                                mullion_m: window_style.3,
                                frame: door_frame,
                            },
                        )
                    }
                };
                let z1 = (z + w).min(length_m - 0.5);
                features.push(Feature { z0: z, z1, kind });
                occ.take(side, z, z1);
                z = z1 + gap * rng.random_range(0.4..=1.6);
            }
            if n_windows > 0 {
                glass_share = (0.5 * f64::from(n_windows) * window_style.0 / length_m).min(0.5) as f32;
            }
        }
        walls.push(Wall { pattern: wall_pattern.clone(), base, lower, skirting_m, skirting, features, glass_share });
    }
    let walls: [Wall; 2] = [walls.remove(0), walls.remove(0)];

    // End of the corridor.
    let end = match weighted(rng, Family::All, &[1.0, 0.8, 0.6, 0.3]) {
        0 => End::Plain,
        1 => End::Window {
            half_width_m: (hw - 0.2).min(rng.random_range(0.4..=1.5)),
            y0: rng.random_range(0.6..=1.2),
            y1: height_m - rng.random_range(0.2..=0.6),
        },
        2 => End::Door {
            half_width_m: (hw - 0.15).min(rng.random_range(0.6..=1.0)),
            y1: 2.1f64.min(height_m - 0.1),
            panel: paint(rng, fam, DOOR_COLOURS),
        },
        _ => End::Glass { mullion_m: rng.random_range(0.8..=2.0) },
    };
    let overcast = rng.random_bool(0.5);
    let outside = Outside {
        sky: if overcast { [0.9, 0.92, 0.95] } else { [0.45, 0.62, 0.95] },
        horizon: [0.92, 0.93, 0.95],
        ground: near(rng, &[[0.35, 0.4, 0.3], [0.45, 0.45, 0.45], [0.55, 0.5, 0.42]]),
        brightness: uniform32(rng, dom.outside_brightness),
        seed: rng.random(),
    };

    let props = sample_props(rng, fam, dom, width_m, height_m, length_m, pose, &walls, &ceiling, &lights, &mut occ);

    let lum = |c: Rgb| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let light_colour = scale(lights.emit, 1.0 / lum(lights.emit).max(1e-3));
    let day = walls[0].glass_share.max(walls[1].glass_share);
    let ambient_level = rng.random_range(0.25..=0.55f32);
    let ambient = if open_sky {
        // Daylight from the sky: the facades a little darker than the sky itself.
        scale([0.9, 0.95, 1.05], outside.brightness * 2.0 * ambient_level)
    } else {
        scale(lerp(light_colour, [0.9, 0.95, 1.05], day), ambient_level)
    };

    // Camera. Auto white balance undoes most of the main lights' colour (a share `awb`), then
    // the white-balance error of the domain.
    let wb = |rng: &mut ChaCha8Rng| 2f32.powf(uniform32(rng, dom.white_balance));
    let awb = rng.random_range(0.6..=1.0f32);
    let lc = kelvin_rgb(k_main);
    let gain = |k: usize| (lc[1] / lc[k]).powf(awb);
    let w = f64::from(size.width) as f32;
    let cam = Camera {
        lens,
        exposure_ev: uniform32(rng, dom.exposure_ev),
        target: rng.random_range(0.34..=0.5),
        tint: [gain(0) * wb(rng), 1.0, gain(2) * wb(rng)],
        saturation: rng.random_range(0.7..=1.25),
        gamma: rng.random_range(0.85..=1.2),
        vignette: uniform32(rng, dom.vignette),
        read_sigma: uniform32(rng, dom.read_noise),
        shot: uniform32(rng, dom.shot_noise),
        chroma: rng.random_range(0.1..=0.6),
        defocus_px: uniform32(rng, dom.defocus) * w,
        bloom: uniform32(rng, dom.bloom),
        bloom_px: rng.random_range(0.01..=0.04) * w,
        noise_seed: rng.random(),
    };
    RealLook {
        floor,
        walls,
        ceiling,
        lights,
        end,
        end_wall: paint(rng, fam, WALL_PAINTS),
        start_wall: paint(rng, fam, WALL_PAINTS),
        outside,
        props,
        ambient,
        street: open_sky.then(|| Street {
            ground_m: rng.random_range(3.0..=5.0),
            storey_m: rng.random_range(2.9..=3.8),
            bay_m: rng.random_range(1.4..=4.0),
            window_w: rng.random_range(0.35..=0.8),
            window_h: rng.random_range(0.35..=0.7),
            glass: near(rng, &[[0.08, 0.1, 0.13], [0.18, 0.21, 0.26], [0.32, 0.37, 0.44]]),
            frame: near(rng, &[[0.15, 0.15, 0.16], [0.8, 0.8, 0.78], [0.45, 0.42, 0.38]]),
            seed: rng.random(),
        }),
        cam,
        seed,
    }
}

fn base_floor_like(rng: &mut ChaCha8Rng, f: &Floor) -> Rgb {
    scale(f.base, rng.random_range(0.85..=1.1))
}

/// Keep objects off the camera: nothing within `CAMERA_CLEARANCE_M` of its footprint.
const CAMERA_CLEARANCE_M: f64 = 0.45;

fn clear_of_camera(pose: &Pose, x0: f64, x1: f64, z0: f64, z1: f64) -> bool {
    let c = CAMERA_CLEARANCE_M;
    !(pose.x_m > x0 - c && pose.x_m < x1 + c && pose.z_m > z0 - c && pose.z_m < z1 + c)
}

#[allow(clippy::too_many_arguments)]
fn sample_props(
    rng: &mut ChaCha8Rng,
    fam: Family,
    dom: &Domain,
    width_m: f64,
    height_m: f64,
    length_m: f64,
    pose: &Pose,
    walls: &[Wall; 2],
    ceiling: &Ceiling,
    lights: &Lights,
    occ: &mut Occupancy,
) -> Props {
    let hw = width_m / 2.0;
    let mut items: Vec<Prop> = Vec::new();
    // Multi-part objects as ranges of `items`; every other item is an object of its own.
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let glass: [bool; 2] = [walls[0].glass_share > 0.8, walls[1].glass_share > 0.8];
    // x of the wall face on `side` and the direction into the corridor.
    let wall_x = |side: usize| if side == 0 { -hw } else { hw };
    let inward = |side: usize| if side == 0 { 1.0 } else { -1.0 };
    // A box against a wall from z0 to z1, `depth` deep, y from y0 to y1.
    let against = |side: usize, z0: f64, z1: f64, depth: f64, y0: f64, y1: f64| {
        let (a, b) = (wall_x(side), wall_x(side) + inward(side) * depth);
        Shape::Box { lo: V3::new(a.min(b), y0, z0), hi: V3::new(a.max(b), y1, z1) }
    };
    // Try to place something `len` long against a wall; returns (side, z0).
    let place = |rng: &mut ChaCha8Rng, occ: &mut Occupancy, len: f64, depth: f64, allow_glass: bool| {
        for _ in 0..12 {
            let side = rng.random_range(0..2usize);
            if glass[side] && !allow_glass {
                continue;
            }
            let z0 = rng.random_range(0.5..=(length_m - len - 1.0).max(0.6));
            let (x0, x1) = if side == 0 { (-hw, -hw + depth) } else { (hw - depth, hw) };
            if (allow_glass && glass[side] || occ.free(side, z0, z0 + len))
                && clear_of_camera(pose, x0, x1, z0, z0 + len)
            {
                occ.take(side, z0, z0 + len);
                return Some((side, z0));
            }
        }
        None
    };

    // Clutter kinds: lockers 0, cabinets 1, benches 2, plants 3, bins 4, pillars 5.
    if fam.allows(0) && rng.random_bool(dom.lockers) {
        let colour = paint(rng, fam, LOCKER_COLOURS);
        let tiers = rng.random_range(1..=3u32);
        let (door_m, depth, top) =
            (rng.random_range(0.3..=0.45), rng.random_range(0.35..=0.5), rng.random_range(1.7..=1.95));
        for _ in 0..rng.random_range(1..=4) {
            let len = door_m * f64::from(rng.random_range(4..=20));
            if let Some((side, z0)) = place(rng, occ, len, depth, false) {
                let plinth = rng.random_range(0.0..=0.12);
                items.push(Prop::new(
                    against(side, z0, z0 + len, depth, plinth, top),
                    Mat::Locker { base: colour, door_m, u0: z0, tiers, top },
                ));
            }
        }
    }
    if fam.allows(1) && rng.random_bool(dom.cabinets) {
        for _ in 0..rng.random_range(1..=3) {
            let colour = near(rng, &[[0.85, 0.84, 0.8], [0.55, 0.4, 0.25], [0.45, 0.46, 0.5], [0.7, 0.6, 0.45]]);
            let (len, depth, top) =
                (rng.random_range(0.8..=2.4), rng.random_range(0.4..=0.6), rng.random_range(0.8..=1.2));
            if let Some((side, z0)) = place(rng, occ, len, depth, false) {
                items.push(Prop::new(
                    against(side, z0, z0 + len, depth, 0.0, top),
                    Mat::Cabinet { base: colour, door_m: rng.random_range(0.4..=0.6), u0: z0, top },
                ));
            }
        }
    }
    if fam.allows(2) && rng.random_bool(dom.benches) {
        let colour = near(rng, &[[0.55, 0.38, 0.22], [0.3, 0.3, 0.32], [0.7, 0.7, 0.72], [0.2, 0.35, 0.55]]);
        for _ in 0..rng.random_range(1..=3) {
            let (len, depth, seat) =
                (rng.random_range(1.2..=2.6), rng.random_range(0.35..=0.5), rng.random_range(0.42..=0.48));
            if let Some((side, z0)) = place(rng, occ, len, depth, true) {
                let gap = rng.random_range(0.0..=0.1);
                let inset = |d: f64| wall_x(side) + inward(side) * d;
                let (xa, xb) = (inset(gap), inset(gap + depth));
                let (lo_x, hi_x) = (xa.min(xb), xa.max(xb));
                let g0 = items.len();
                items.push(Prop::new(
                    Shape::Box { lo: V3::new(lo_x, seat - 0.06, z0), hi: V3::new(hi_x, seat, z0 + len) },
                    Mat::Wood(colour),
                ));
                for zl in [z0 + 0.1, z0 + len - 0.16] {
                    items.push(Prop::new(
                        Shape::Box {
                            lo: V3::new(lo_x + 0.04, 0.0, zl),
                            hi: V3::new(hi_x - 0.04, seat - 0.06, zl + 0.06),
                        },
                        Mat::Metal([0.25, 0.25, 0.27]),
                    ));
                }
                groups.push((g0, items.len()));
            }
        }
    }
    if fam.allows(3) && rng.random_bool(dom.plants) {
        for _ in 0..rng.random_range(1..=4) {
            let r_pot = rng.random_range(0.14..=0.3);
            if let Some((side, z0)) = place(rng, occ, 2.0 * r_pot, 2.0 * r_pot, true) {
                let x = wall_x(side) + inward(side) * (r_pot + 0.05);
                let z = z0 + r_pot;
                let pot_h = rng.random_range(0.3..=0.6);
                let pot = near(rng, &[[0.6, 0.35, 0.25], [0.9, 0.9, 0.88], [0.2, 0.2, 0.2], [0.5, 0.5, 0.52]]);
                let g0 = items.len();
                items.push(Prop::new(Shape::CylY { x, z, r: r_pot, y0: 0.0, y1: pot_h }, Mat::Plain(pot)));
                let green = near(rng, &[[0.2, 0.4, 0.15], [0.15, 0.3, 0.12], [0.3, 0.45, 0.2]]);
                // A clump of leafy blobs above the pot.
                let spread = rng.random_range(0.15..=0.35);
                let tall = rng.random_range(0.3..=1.2);
                for k in 0..rng.random_range(3..=6) {
                    let rl = rng.random_range(0.12..=0.28);
                    let a = f64::from(k) * 2.4;
                    let c = V3::new(
                        x + spread * a.cos() * rng.random_range(0.3..=1.0),
                        pot_h + rl * 0.6 + tall * rng.random_range(0.0..=1.0),
                        z + spread * a.sin() * rng.random_range(0.3..=1.0),
                    );
                    items.push(Prop::new(
                        Shape::Sphere { c, r: rl },
                        Mat::Foliage(scale(green, rng.random_range(0.8..=1.25))),
                    ));
                }
                groups.push((g0, items.len()));
            }
        }
    }
    if fam.allows(4) && rng.random_bool(dom.bins) {
        for _ in 0..rng.random_range(1..=4) {
            let r = rng.random_range(0.16..=0.26);
            if let Some((side, z0)) = place(rng, occ, 2.0 * r, 2.0 * r, true) {
                let colour = near(
                    rng,
                    &[[0.3, 0.3, 0.32], [0.2, 0.45, 0.25], [0.2, 0.3, 0.6], [0.7, 0.7, 0.7], [0.8, 0.6, 0.1]],
                );
                let h = rng.random_range(0.55..=0.95);
                let x = wall_x(side) + inward(side) * (r + 0.03);
                if rng.random_bool(0.6) {
                    items.push(Prop::new(Shape::CylY { x, z: z0 + r, r, y0: 0.0, y1: h }, Mat::Metal(colour)));
                } else {
                    items.push(Prop::new(against(side, z0, z0 + 2.0 * r, 2.0 * r, 0.0, h), Mat::Plain(colour)));
                }
            }
        }
    }
    if fam.allows(5) && rng.random_bool(dom.pillars) {
        let spacing = rng.random_range(3.0..=8.0);
        let colour =
            if rng.random_bool(0.6) { walls[0].base } else { near(rng, &[[0.7, 0.7, 0.7], [0.85, 0.85, 0.82]]) };
        let free_standing = width_m > 3.2 && rng.random_bool(0.5);
        let (size, protrude) = (rng.random_range(0.3..=0.6), rng.random_range(0.15..=0.45));
        let round = rng.random_bool(0.35);
        let x_free = hw - rng.random_range(0.5..=1.0f64).min(hw * 0.4);
        let mut z = rng.random_range(1.0..=spacing);
        while z < length_m - 1.0 {
            for side in 0..2 {
                let (x0, x1) = if free_standing {
                    let xc = if side == 0 { -x_free } else { x_free };
                    (xc - size / 2.0, xc + size / 2.0)
                } else if side == 0 {
                    (-hw, -hw + protrude)
                } else {
                    (hw - protrude, hw)
                };
                if !clear_of_camera(pose, x0, x1, z, z + size) {
                    continue;
                }
                let shape = if round && free_standing {
                    Shape::CylY { x: (x0 + x1) / 2.0, z: z + size / 2.0, r: size / 2.0, y0: 0.0, y1: height_m }
                } else {
                    Shape::Box { lo: V3::new(x0, 0.0, z), hi: V3::new(x1, height_m, z + size) }
                };
                items.push(Prop::new(shape, Mat::Plain(colour)));
            }
            z += spacing;
        }
    }
    if rng.random_bool(dom.handrails) {
        let y = rng.random_range(0.85..=1.0);
        let colour = near(rng, &[[0.6, 0.45, 0.3], [0.7, 0.7, 0.72], [0.85, 0.85, 0.85]]);
        for (side, &is_glass) in glass.iter().enumerate() {
            if !is_glass && rng.random_bool(0.7) {
                let x = wall_x(side) + inward(side) * 0.07;
                items.push(Prop::new(Shape::CylZ { x, y, r: 0.025, z0: 0.2, z1: length_m - 0.2 }, Mat::Metal(colour)));
            }
        }
    }
    // Exposed ceiling: beams across, ducts and pipes along.
    if let CeilingPattern::Exposed { beam_m } = ceiling.pattern {
        let beam_h = rng.random_range(0.2..=0.5);
        let mut z = rng.random_range(0.5..=beam_m);
        while z < length_m {
            items.push(Prop {
                shape: Shape::Box { lo: V3::new(-hw, height_m - beam_h, z), hi: V3::new(hw, height_m, z + 0.3) },
                mat: Mat::Plain(scale(ceiling.base, 1.1)),
                shadow: false,
            });
            z += beam_m;
        }
        for _ in 0..rng.random_range(1..=2) {
            let (w, h) = (rng.random_range(0.3..=0.8), rng.random_range(0.2..=0.5));
            let x = rng.random_range(-hw + w / 2.0..=hw - w / 2.0);
            let top = height_m - beam_h - rng.random_range(0.0..=0.2);
            items.push(Prop {
                shape: Shape::Box { lo: V3::new(x - w / 2.0, top - h, 0.0), hi: V3::new(x + w / 2.0, top, length_m) },
                mat: Mat::Metal(near(rng, &[[0.7, 0.72, 0.74], [0.5, 0.5, 0.52], [0.25, 0.25, 0.27]])),
                shadow: false,
            });
        }
        for _ in 0..rng.random_range(1..=4) {
            let r = rng.random_range(0.025..=0.12);
            items.push(Prop {
                shape: Shape::CylZ {
                    x: rng.random_range(-hw + r..=hw - r),
                    y: height_m - beam_h - rng.random_range(0.05..=0.5),
                    r,
                    z0: 0.0,
                    z1: length_m,
                },
                mat: Mat::Metal(near(rng, &[[0.6, 0.6, 0.62], [0.7, 0.2, 0.15], [0.85, 0.85, 0.85], [0.2, 0.4, 0.25]])),
                shadow: false,
            });
        }
    }
    // Hanging light fittings (drawn as emissive boxes).
    if lights.drop_m > 0.0 {
        let (ha, hx) = match lights.shape {
            LightShape::Panel { half_along_m, half_across_m } | LightShape::Strip { half_along_m, half_across_m } => {
                (half_along_m, half_across_m.min(0.15))
            }
            LightShape::Spot { radius_m } => (radius_m, radius_m),
        };
        let y = height_m - lights.drop_m;
        for k in 0..lights.count {
            let zc = lights.z0 + f64::from(k) * lights.spacing_m;
            for (ri, &rx) in lights.rows.iter().enumerate() {
                let emit = lights.light(k, ri).unwrap_or([0.3, 0.3, 0.3]);
                items.push(Prop {
                    shape: Shape::Box { lo: V3::new(rx - hx, y - 0.06, zc - ha), hi: V3::new(rx + hx, y, zc + ha) },
                    mat: Mat::Emit(emit),
                    shadow: false,
                });
            }
        }
    }
    // Exit signs near the ceiling.
    if rng.random_bool(0.35) {
        let z = rng.random_range(3.0..=(length_m - 2.0).max(3.5));
        let y = height_m - rng.random_range(0.15..=0.4);
        items.push(Prop {
            shape: Shape::Box { lo: V3::new(-0.15, y - 0.12, z), hi: V3::new(0.15, y, z + 0.04) },
            mat: Mat::Emit([0.3, 2.2, 0.6]),
            shadow: false,
        });
    }
    // People: usually a few, rarely a crowd; log-uniform 2.5–45 m ahead (as many near as far),
    // one in twelve within arm's reach (1.2–2.5 m).
    if rng.random_bool(dom.people) && dom.people_max > 0 {
        let u: f64 = rng.random_range(0.0..1.0);
        let n = (1 + (u * u * f64::from(dom.people_max)) as u32).min(dom.people_max);
        for _ in 0..n {
            let (near_m, far_m) = if rng.random_bool(1.0 / 12.0) { (1.2f64, 2.5f64) } else { (2.5, 45.0) };
            let ahead = (near_m.ln() + rng.random_range(0.0..=1.0) * (far_m / near_m).ln()).exp();
            let z = pose.z_m + ahead;
            if z > length_m - 0.5 {
                continue;
            }
            let x = rng.random_range(-hw + 0.3..=(hw - 0.3).max(-hw + 0.31));
            if !clear_of_camera(pose, x - 0.3, x + 0.3, z - 0.2, z + 0.2) {
                continue;
            }
            let g0 = items.len();
            person(rng, fam, x, z, &mut items);
            groups.push((g0, items.len()));
        }
    }
    groups.retain(|g| g.1 > g.0);
    let mut objects: Vec<Vec<Prop>> = Vec::new();
    let mut next = 0;
    for (i, p) in items.into_iter().enumerate() {
        if next < groups.len() && i > groups[next].0 && i < groups[next].1 {
            objects.last_mut().expect("a group starts with its first item").push(p);
        } else {
            objects.push(vec![p]);
        }
        if next < groups.len() && i + 1 == groups[next].1 {
            next += 1;
        }
    }
    Props::new(objects, length_m)
}

/// A person: legs, torso, arms and head, facing along or across the corridor.
fn person(rng: &mut ChaCha8Rng, fam: Family, x: f64, z: f64, items: &mut Vec<Prop>) {
    let h = rng.random_range(1.5..=1.95);
    let (sw, dp) = (rng.random_range(0.38..=0.5), rng.random_range(0.22..=0.3));
    let along = rng.random_bool(0.75);
    // Axis sizes: across (a) and along the facing direction (f).
    let bx = |cx: f64, cz: f64, half_a: f64, half_f: f64, y0: f64, y1: f64| {
        let (hx, hz) = if along { (half_a, half_f) } else { (half_f, half_a) };
        Shape::Box { lo: V3::new(cx - hx, y0, cz - hz), hi: V3::new(cx + hx, y1, cz + hz) }
    };
    // Offsets across and along in world terms.
    let at = |da: f64, df: f64| if along { (x + da, z + df) } else { (x + df, z + da) };
    let top_colour = paint(rng, fam, CLOTHES);
    let top = if rng.random_bool(0.3) {
        Mat::Stripes { a: top_colour, b: paint(rng, fam, CLOTHES), period: rng.random_range(0.04..=0.15) }
    } else {
        Mat::Plain(top_colour)
    };
    let legs = if rng.random_bool(0.8) { paint(rng, fam, CLOTHES) } else { near(rng, &[[0.15, 0.2, 0.35]]) };
    let skin = near(rng, SKIN);
    let hair = near(rng, HAIR);
    let hip = 0.47 * h;
    let shoulder = 0.82 * h;
    let stride = rng.random_range(0.0..=0.25);
    for (s, sign) in [(-1.0, 1.0), (1.0, -1.0)] {
        let (cx, cz) = at(s * sw * 0.22, sign * stride / 2.0);
        items.push(Prop::new(bx(cx, cz, sw * 0.2, dp * 0.4, 0.0, hip), Mat::Plain(legs)));
        let (ax, az) = at(s * (sw / 2.0 + 0.045), -sign * stride / 3.0);
        items.push(Prop::new(bx(ax, az, 0.045, 0.05, hip * 0.95, shoulder), top.clone()));
    }
    let (cx, cz) = at(0.0, 0.0);
    items.push(Prop::new(bx(cx, cz, sw / 2.0, dp / 2.0, hip, shoulder), top));
    let r = 0.1 + 0.01 * (h - 1.5);
    items.push(Prop::new(Shape::Sphere { c: V3::new(cx, shoulder + 0.04 + r, cz), r }, Mat::Plain(skin)));
    // Hair: a slightly larger sphere shifted up and back, so the face shows below it.
    let (hx, hz) = at(0.0, if rng.random_bool(0.5) { 0.02 } else { -0.02 });
    items.push(Prop::new(Shape::Sphere { c: V3::new(hx, shoulder + 0.07 + r, hz), r: r * 0.98 }, Mat::Plain(hair)));
    if rng.random_bool(0.3) {
        // A backpack.
        let (bx_, bz) = at(0.0, -dp / 2.0 - 0.06);
        let bag = near(rng, &[[0.1, 0.1, 0.12], [0.2, 0.25, 0.4], [0.35, 0.15, 0.12], [0.3, 0.3, 0.3]]);
        items.push(Prop::new(bx(bx_, bz, sw * 0.3, 0.06, hip + 0.15, shoulder - 0.05), Mat::Plain(bag)));
    }
}
