//! Procedural materials and lighting of the corridor: floor tiles, checkerboards or carpet with
//! glossy reflections of the ceiling lights, walls with skirting boards, two-tone paint, doors
//! and posters, a tiled ceiling with light panels, and person-sized occluders.
//!
//! Every pattern is a pure function of the world position (hashes, not a random stream), so a
//! pixel's colour never depends on which thread renders it. Fine periodic patterns are box-
//! filtered over the ray's footprint ([`line_coverage`]), which keeps tiles far down the corridor
//! from aliasing into moiré that a real camera would not show.

use super::vec3::V3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Linear-ish display colour, 1.0 = full scale (values above clip to white).
pub type Rgb = [f32; 3];

/// How the floor is patterned.
#[derive(Debug, Clone, PartialEq)]
pub enum FloorKind {
    /// One colour (for tests: maximal, clean contrast).
    Plain,
    /// Square tiles with grout lines; each tile's brightness jitters a little.
    Tiles { size_m: f64, grout_m: f64, grout: Rgb, jitter: f32 },
    /// Alternating tiles of two colours.
    Checker { size_m: f64, other: Rgb },
    /// Fine flecks on blotchy low-frequency variation.
    Carpet { fleck: f32, blotch: f32 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    pub kind: FloorKind,
    pub base: Rgb,
    /// Share of the ceiling lights' brightness mirrored by the floor.
    pub gloss: f32,
}

/// A door in a wall, from z0 to z1 along the corridor, from the floor up to `height_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct Door {
    pub z0: f64,
    pub z1: f64,
    pub height_m: f64,
    pub panel: Rgb,
    pub frame: Rgb,
    /// Handle near z1 (else near z0).
    pub handle_at_z1: bool,
}

/// A poster or notice board: a light margin around horizontal colour bands.
#[derive(Debug, Clone, PartialEq)]
pub struct Poster {
    pub z0: f64,
    pub z1: f64,
    pub y0: f64,
    pub y1: f64,
    pub colours: [Rgb; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub base: Rgb,
    /// Two-tone paint: below this height the wall has the second colour.
    pub lower: Option<(f64, Rgb)>,
    pub skirting_m: f64,
    pub skirting: Rgb,
    /// Sorted by z, not overlapping.
    pub doors: Vec<Door>,
    /// Sorted by z, not overlapping.
    pub posters: Vec<Poster>,
}

/// Rectangular light panels in the ceiling, one per `spacing_m` along each row.
#[derive(Debug, Clone, PartialEq)]
pub struct Lights {
    pub z0: f64,
    pub spacing_m: f64,
    pub count: u32,
    /// x of each row of panels.
    pub rows: Vec<f64>,
    pub half_along_m: f64,
    pub half_across_m: f64,
    pub emit: Rgb,
    /// Irradiance scale of each panel on the walls and floor.
    pub power: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Ceiling {
    pub base: Rgb,
    /// Ceiling tile size; 0 = no seams.
    pub tile_m: f64,
    pub seam: Rgb,
}

/// What closes the far end of the corridor.
#[derive(Debug, Clone, PartialEq)]
pub enum EndFeature {
    None,
    /// A bright window centred in the end wall.
    Window {
        half_width_m: f64,
        y0: f64,
        y1: f64,
    },
    /// A double door centred in the end wall.
    Door {
        half_width_m: f64,
        height_m: f64,
        panel: Rgb,
    },
}

/// The full look of a corridor.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    pub floor: Floor,
    pub left: Wall,
    pub right: Wall,
    pub ceiling: Ceiling,
    pub lights: Lights,
    pub end_wall: Rgb,
    pub end_feature: EndFeature,
    pub start_wall: Rgb,
    /// Light reaching every surface regardless of the panels.
    pub ambient: f32,
    /// Overall brightness and white balance of the camera.
    pub exposure: f32,
    pub tint: Rgb,
    /// Darkening towards the corners: factor 1 − vignette·r² (r = 1 at the corners).
    pub vignette: f32,
    /// Standard deviation of the sensor noise, in 8-bit levels.
    pub noise_sigma: f32,
    /// Seeds the per-pixel sensor noise and the wall's fine texture.
    pub noise_seed: u64,
    /// The realistic look (issue 14): when present it replaces every field above in rendering
    /// and brings the lens into the ground truth. `None` for the classic look.
    pub realistic: Option<Box<crate::real::RealLook>>,
}

impl Look {
    /// Untextured, evenly lit surfaces of three colours: for tests that find edges in pixels.
    pub fn plain(floor: Rgb, wall: Rgb, ceiling: Rgb) -> Look {
        let wall = Wall { base: wall, lower: None, skirting_m: 0.0, skirting: wall, doors: vec![], posters: vec![] };
        Look {
            floor: Floor { kind: FloorKind::Plain, base: floor, gloss: 0.0 },
            left: wall.clone(),
            right: wall,
            ceiling: Ceiling { base: ceiling, tile_m: 0.0, seam: ceiling },
            lights: Lights {
                z0: 0.0,
                spacing_m: 1.0,
                count: 0,
                rows: vec![],
                half_along_m: 0.0,
                half_across_m: 0.0,
                emit: [1.0; 3],
                power: 0.0,
            },
            end_wall: ceiling,
            end_feature: EndFeature::None,
            start_wall: ceiling,
            ambient: 1.0,
            exposure: 1.0,
            tint: [1.0; 3],
            vignette: 0.0,
            noise_sigma: 0.0,
            noise_seed: 0,
            realistic: None,
        }
    }

    /// A realistic look (the classic fields are plain placeholders: the renderer reads `real`).
    pub fn realistic(real: crate::real::RealLook) -> Look {
        Look { realistic: Some(Box::new(real)), ..Look::plain([0.5; 3], [0.5; 3], [0.5; 3]) }
    }

    /// The lens of the camera that sees this look (a pinhole for the classic look).
    pub fn lens(&self) -> crate::lens::Lens {
        self.realistic.as_ref().map_or(crate::lens::Lens::PINHOLE, |r| r.cam.lens)
    }
}

// ---------------------------------------------------------------------------------------------
// Hashing and filtering

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and two lattice coordinates, as a uniform value in [0, 1).
pub fn hash01(seed: u64, i: i64, j: i64) -> f32 {
    let h = mix64(seed ^ mix64((i as u64).wrapping_mul(0x1656_67B1_9E37_79F9) ^ (j as u64)));
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Bilinear value noise in [0, 1) on a unit lattice.
pub(crate) fn value_noise(seed: u64, x: f64, y: f64) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (tx, ty) = ((x - fx) as f32, (y - fy) as f32);
    let (i, j) = (fx as i64, fy as i64);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash01(seed, i, j) + (hash01(seed, i + 1, j) - hash01(seed, i, j)) * sx;
    let b = hash01(seed, i, j + 1) + (hash01(seed, i + 1, j + 1) - hash01(seed, i, j + 1)) * sx;
    a + (b - a) * sy
}

/// Share of the interval [x − f/2, x + f/2] covered by lines of width `w` repeating every `p`
/// (the lines occupy [k·p, k·p + w)): the exact box filter of a stripe pattern.
pub fn line_coverage(x: f64, p: f64, w: f64, footprint: f64) -> f32 {
    // Integral of the stripe indicator from 0 to t.
    let cum = |t: f64| {
        let k = (t / p).floor();
        k * w + (t - k * p).min(w)
    };
    let f = footprint.max(1e-6);
    (((cum(x + f / 2.0) - cum(x - f / 2.0)) / f) as f32).clamp(0.0, 1.0)
}

/// 0 outside, 1 inside, a linear ramp of width `soft` across the boundary (`d` = signed distance
/// inside).
pub(crate) fn ramp(d: f64, soft: f64) -> f32 {
    ((d / soft + 0.5) as f32).clamp(0.0, 1.0)
}

pub(crate) fn lerp(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

pub(crate) fn scale(c: Rgb, k: f32) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

// ---------------------------------------------------------------------------------------------
// Materials

impl Floor {
    /// Albedo at floor point (x, z); `fp` is the ray's footprint on the floor, m.
    pub fn albedo(&self, x: f64, z: f64, fp: f64, seed: u64) -> Rgb {
        match &self.kind {
            FloorKind::Plain => self.base,
            FloorKind::Tiles { size_m, grout_m, grout, jitter } => {
                let s = *size_m;
                let fade = (1.0 - (fp / s * 2.0) as f32).clamp(0.0, 1.0);
                let j = (hash01(seed, (x / s).floor() as i64, (z / s).floor() as i64) - 0.5) * 2.0 * jitter * fade;
                let tile = scale(self.base, 1.0 + j);
                let cx = line_coverage(x, s, *grout_m, fp);
                let cz = line_coverage(z, s, *grout_m, fp);
                lerp(tile, *grout, 1.0 - (1.0 - cx) * (1.0 - cz))
            }
            FloorKind::Checker { size_m, other } => {
                let s = *size_m;
                let sx = 2.0 * line_coverage(x, 2.0 * s, s, fp) - 1.0;
                let sz = 2.0 * line_coverage(z, 2.0 * s, s, fp) - 1.0;
                lerp(self.base, *other, 0.5 + 0.5 * sx * sz)
            }
            FloorKind::Carpet { fleck, blotch } => {
                let cell = 0.015;
                let fade = (1.0 - (fp / cell / 3.0) as f32).clamp(0.0, 1.0);
                let f = (hash01(seed, (x / cell).floor() as i64, (z / cell).floor() as i64) - 0.5) * 2.0 * fleck * fade;
                let b = (value_noise(seed ^ 0xB10C, x / 0.45, z / 0.45) - 0.5) * 2.0 * blotch;
                scale(self.base, 1.0 + f + b)
            }
        }
    }
}

impl Wall {
    /// Albedo at wall point (z along the corridor, y up); `fp` is the ray's footprint, m.
    pub fn albedo(&self, z: f64, y: f64, fp: f64, seed: u64) -> Rgb {
        let soft = fp.max(1e-4);
        let i = self.doors.partition_point(|d| d.z1 < z);
        if let Some(d) = self.doors.get(i).filter(|d| z >= d.z0 && y <= d.height_m) {
            let frame_m = 0.06;
            let inner = (z - d.z0).min(d.z1 - z).min(d.height_m - y);
            let mut c = lerp(d.frame, d.panel, ramp(inner - frame_m, soft));
            // Handle: a small dark-metal bar at hand height near one edge.
            let hz = if d.handle_at_z1 { d.z1 - 0.14 } else { d.z0 + 0.14 };
            let inside = ((0.05 - (z - hz).abs()).min(0.03 - (y - 1.0).abs())) as f32;
            if inside > -(soft as f32) {
                c = lerp(c, [0.12, 0.12, 0.13], ramp(f64::from(inside), soft));
            }
            return c;
        }
        let i = self.posters.partition_point(|p| p.z1 < z);
        if let Some(p) = self.posters.get(i).filter(|p| z >= p.z0 && y >= p.y0 && y <= p.y1) {
            let margin = 0.03;
            let inner = (z - p.z0).min(p.z1 - z).min(y - p.y0).min(p.y1 - y);
            let t = ((y - p.y0) / (p.y1 - p.y0) * 3.0).floor().clamp(0.0, 2.0) as usize;
            return lerp([0.92, 0.92, 0.9], p.colours[t], ramp(inner - margin, soft));
        }
        let mut c = self.base;
        if let Some((h, lower)) = self.lower {
            c = lerp(c, lower, ramp(h - y, soft));
        }
        if self.skirting_m > 0.0 {
            c = lerp(c, self.skirting, ramp(self.skirting_m - y, soft));
        }
        // Faint unevenness of paint and light.
        let n = value_noise(seed ^ 0x3A11, z / 0.7, y / 0.7) - 0.5;
        scale(c, 1.0 + 0.06 * n)
    }
}

impl Lights {
    /// How much of a ceiling point (x, z) is covered by a panel, with edges `soft` m wide.
    pub fn panel(&self, x: f64, z: f64, soft: f64) -> f32 {
        if self.count == 0 {
            return 0.0;
        }
        let k = ((z - self.z0) / self.spacing_m).round().clamp(0.0, f64::from(self.count - 1));
        let dz = self.half_along_m - (z - (self.z0 + k * self.spacing_m)).abs();
        let mut m = 0.0f32;
        for &rx in &self.rows {
            let dx = self.half_across_m - (x - rx).abs();
            m = m.max(ramp(dz, soft).min(ramp(dx, soft)));
        }
        m
    }

    /// Irradiance at a point p with unit normal n from the nearest three panels of each row.
    pub fn irradiance(&self, p: V3, n: V3, ceiling_y: f64) -> f32 {
        if self.count == 0 {
            return 0.0;
        }
        let k = ((p.z - self.z0) / self.spacing_m).round();
        let mut e = 0.0;
        for dk in -1..=1 {
            let kk = k + f64::from(dk);
            if kk < 0.0 || kk >= f64::from(self.count) {
                continue;
            }
            for &rx in &self.rows {
                let l = V3::new(rx, ceiling_y, self.z0 + kk * self.spacing_m) - p;
                let d2 = l.dot(l);
                let cos = n.dot(l) / d2.sqrt();
                if cos > 0.0 {
                    e += cos / (d2 + 1.0);
                }
            }
        }
        self.power * e as f32
    }
}

/// Random colour with each channel in [lo, hi].
pub fn random_colour(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> Rgb {
    [rng.random_range(lo..=hi), rng.random_range(lo..=hi), rng.random_range(lo..=hi)]
}

/// A colour near a palette entry: brightness and hue jittered.
pub(crate) fn near(rng: &mut ChaCha8Rng, palette: &[Rgb]) -> Rgb {
    let c = palette[rng.random_range(0..palette.len())];
    let k = rng.random_range(0.85f32..=1.15);
    [
        (c[0] * k + rng.random_range(-0.04..=0.04)).clamp(0.0, 1.0),
        (c[1] * k + rng.random_range(-0.04..=0.04)).clamp(0.0, 1.0),
        (c[2] * k + rng.random_range(-0.04..=0.04)).clamp(0.0, 1.0),
    ]
}

const WALL_PAINTS: &[Rgb] = &[
    [0.86, 0.85, 0.80],
    [0.80, 0.82, 0.84],
    [0.88, 0.82, 0.68],
    [0.72, 0.80, 0.74],
    [0.90, 0.88, 0.86],
    [0.70, 0.74, 0.82],
    [0.82, 0.70, 0.62],
];
const FLOOR_COLOURS: &[Rgb] = &[
    [0.55, 0.52, 0.48],
    [0.35, 0.33, 0.32],
    [0.62, 0.60, 0.56],
    [0.45, 0.30, 0.22],
    [0.28, 0.34, 0.42],
    [0.70, 0.66, 0.58],
    [0.22, 0.22, 0.24],
];
const DOOR_COLOURS: &[Rgb] =
    &[[0.52, 0.34, 0.20], [0.62, 0.46, 0.30], [0.30, 0.40, 0.58], [0.80, 0.80, 0.78], [0.55, 0.18, 0.15]];

fn sample_wall(rng: &mut ChaCha8Rng, base: Rgb, length_m: f64, height_m: f64, door_style: (Rgb, Rgb)) -> Wall {
    let lower = rng.random_bool(0.3).then(|| (rng.random_range(0.8..=1.2), near(rng, WALL_PAINTS)));
    let skirting_m = if rng.random_bool(0.8) { rng.random_range(0.06..=0.16) } else { 0.0 };
    let skirting = near(rng, &[[0.2, 0.2, 0.2], [0.45, 0.3, 0.2], [0.85, 0.85, 0.85], [0.35, 0.35, 0.4]]);
    let mut doors = Vec::new();
    let mut posters = Vec::new();
    let door_gap = rng.random_range(2.5..=9.0);
    let mut z = rng.random_range(0.3..=4.0);
    while z < length_m - 1.5 {
        let kind = rng.random_range(0.0..1.0);
        if kind < 0.55 {
            let w = rng.random_range(0.85..=1.25);
            let panel = if rng.random_bool(0.7) { near(rng, &[door_style.0]) } else { near(rng, DOOR_COLOURS) };
            doors.push(Door {
                z0: z,
                z1: z + w,
                height_m: rng.random_range(2.0..=2.2f64).min(height_m - 0.15),
                panel,
                frame: door_style.1,
                handle_at_z1: rng.random_bool(0.5),
            });
            z += w;
        } else if kind < 0.8 {
            let w = rng.random_range(0.4..=1.4);
            let y0 = rng.random_range(1.0..=1.4);
            let h = rng.random_range(0.4..=0.9);
            posters.push(Poster {
                z0: z,
                z1: z + w,
                y0,
                y1: (y0 + h).min(height_m - 0.2),
                colours: [random_colour(rng, 0.1, 0.95), random_colour(rng, 0.1, 0.95), random_colour(rng, 0.1, 0.95)],
            });
            z += w;
        }
        z += door_gap * rng.random_range(0.5..=1.5);
    }
    Wall { base, lower, skirting_m, skirting, doors, posters }
}

/// Draw the look of a corridor of the given size.
pub fn sample_look(rng: &mut ChaCha8Rng, width_m: f64, height_m: f64, length_m: f64) -> Look {
    let floor_base = near(rng, FLOOR_COLOURS);
    let kind = match rng.random_range(0..3) {
        0 => FloorKind::Tiles {
            size_m: rng.random_range(0.3..=0.6),
            grout_m: rng.random_range(0.004..=0.012),
            grout: scale(floor_base, rng.random_range(0.5..=1.3)),
            jitter: rng.random_range(0.02..=0.1),
        },
        1 => FloorKind::Checker { size_m: rng.random_range(0.3..=0.6), other: near(rng, FLOOR_COLOURS) },
        _ => FloorKind::Carpet { fleck: rng.random_range(0.05..=0.2), blotch: rng.random_range(0.03..=0.12) },
    };
    let gloss = if matches!(kind, FloorKind::Carpet { .. }) { 0.0 } else { rng.random_range(0.0..=0.35) };
    let wall_base = near(rng, WALL_PAINTS);
    let other_wall = if rng.random_bool(0.8) { wall_base } else { near(rng, WALL_PAINTS) };
    let door_style = (near(rng, DOOR_COLOURS), near(rng, &[[0.25, 0.25, 0.25], [0.85, 0.85, 0.85], [0.5, 0.35, 0.2]]));
    let left = sample_wall(rng, wall_base, length_m, height_m, door_style);
    let right = sample_wall(rng, other_wall, length_m, height_m, door_style);
    let spacing_m = rng.random_range(2.0..=4.0);
    let z0 = rng.random_range(0.5..=2.0);
    let rows = if width_m > 2.4 && rng.random_bool(0.4) { vec![-width_m / 4.0, width_m / 4.0] } else { vec![0.0] };
    let lights = Lights {
        z0,
        spacing_m,
        count: ((length_m - z0 - 0.5) / spacing_m).floor().max(0.0) as u32 + 1,
        rows,
        half_along_m: rng.random_range(0.3..=0.6),
        half_across_m: rng.random_range(0.15..=0.3),
        emit: [1.6, 1.6, rng.random_range(1.4..=1.6)],
        power: rng.random_range(1.2..=2.6),
    };
    let end_feature = match rng.random_range(0..3) {
        0 => EndFeature::None,
        1 => EndFeature::Window {
            half_width_m: (width_m / 2.0 - 0.2).min(rng.random_range(0.4..=1.2)),
            y0: rng.random_range(0.8..=1.2),
            y1: height_m - rng.random_range(0.3..=0.6),
        },
        _ => EndFeature::Door {
            half_width_m: (width_m / 2.0 - 0.15).min(rng.random_range(0.6..=1.0)),
            height_m: 2.1f64.min(height_m - 0.1),
            panel: near(rng, DOOR_COLOURS),
        },
    };
    Look {
        floor: Floor { kind, base: floor_base, gloss },
        left,
        right,
        ceiling: Ceiling {
            base: near(rng, &[[0.85, 0.85, 0.84], [0.78, 0.78, 0.76]]),
            tile_m: if rng.random_bool(0.7) { 0.6 } else { 0.0 },
            seam: [0.55, 0.55, 0.55],
        },
        lights,
        end_wall: near(rng, WALL_PAINTS),
        end_feature,
        start_wall: near(rng, WALL_PAINTS),
        ambient: rng.random_range(0.3..=0.6),
        exposure: rng.random_range(0.75..=1.1),
        tint: [rng.random_range(0.92..=1.08), 1.0, rng.random_range(0.88..=1.08)],
        vignette: rng.random_range(0.0..=0.35),
        noise_sigma: rng.random_range(0.5..=3.0),
        noise_seed: rng.random(),
        realistic: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_coverage_is_the_box_filter_of_the_stripes() {
        // Point sampling: inside a line, outside, exactly by the indicator.
        assert_eq!(line_coverage(0.005, 1.0, 0.01, 1e-9), 1.0);
        assert_eq!(line_coverage(0.5, 1.0, 0.01, 1e-9), 0.0);
        // A footprint of many periods sees the duty cycle w/p.
        assert!((line_coverage(0.37, 0.5, 0.05, 50.0) - 0.1).abs() < 1e-3);
        // Half of a footprint straddling a line edge, numerically integrated.
        let (x, f) = (0.01, 0.008);
        let n = 100_000;
        let num = (0..n)
            .filter(|i| {
                let t = x - f / 2.0 + f * (f64::from(*i) + 0.5) / f64::from(n);
                (t.rem_euclid(1.0)) < 0.01
            })
            .count() as f32
            / n as f32;
        assert!((line_coverage(x, 1.0, 0.01, f) - num).abs() < 1e-3, "{num}");
    }

    #[test]
    fn hashes_are_uniform_enough_and_deterministic() {
        let v: Vec<f32> = (0..10_000).map(|i| hash01(7, i, -i)).collect();
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert!(v.iter().all(|x| (0.0..1.0).contains(x)));
        assert_eq!(hash01(7, 3, 4), hash01(7, 3, 4));
        assert_ne!(hash01(7, 3, 4), hash01(8, 3, 4));
    }
}
