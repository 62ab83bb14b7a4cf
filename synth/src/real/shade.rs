//! Tracing and shading one ray through a realistic corridor (HDR colour, 1.0 = display white
//! before exposure). Every value is a pure function of the scene and the ray: textures are
//! hashes of world positions, so no pixel depends on the thread that renders it.

use super::props::{Mat, Shape, intersect};
use super::*;
use crate::scene::Scene;
use crate::texture::{hash01, lerp, line_coverage, ramp, scale, value_noise};
use crate::vec3::V3;

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    Floor,
    Ceiling,
    /// 0 = left wall, 1 = right wall.
    Wall(usize),
    End,
    Start,
    Prop(u32),
    /// Inside the space behind wall `wall`'s feature `feat`.
    Side {
        wall: usize,
        feat: usize,
        part: SidePart,
    },
    /// Through glass: the outside, seen along the ray's direction.
    Outside,
    Nothing,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SidePart {
    Floor,
    Ceiling,
    Far,
    /// The side walls at z0 and z1 of the space.
    NearZ,
    FarZ,
    Step,
}

#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f64,
    pub kind: Kind,
    /// Unit normal facing the ray.
    pub n: V3,
}

/// The scene and its realistic look, with the half-width at hand.
pub struct Ctx<'a> {
    pub scene: &'a Scene,
    pub r: &'a RealLook,
    pub hw: f64,
}

impl<'a> Ctx<'a> {
    pub fn new(scene: &'a Scene, r: &'a RealLook) -> Self {
        Ctx { scene, r, hw: scene.width_m / 2.0 }
    }
}

/// Mullions and frames are this wide, m.
const MULLION_M: f64 = 0.05;

fn feature_at(w: &Wall, z: f64) -> Option<(usize, &Feature)> {
    let i = w.features.partition_point(|f| f.z1 < z);
    w.features.get(i).filter(|f| z >= f.z0).map(|f| (i, f))
}

/// Whether (z, y) of a window [z0, z1] × [y0, y1] with mullions every `m` lies on glass.
fn on_glass(z: f64, y: f64, z0: f64, z1: f64, y0: f64, y1: f64, m: f64) -> bool {
    let u = z - z0;
    let frame = y - y0 < MULLION_M || y1 - y < MULLION_M || u < MULLION_M || z1 - z < MULLION_M;
    let n = ((z1 - z0) / m).round().max(1.0);
    let pitch = (z1 - z0) / n;
    let off = u.rem_euclid(pitch);
    !(frame || off < MULLION_M / 2.0 || pitch - off < MULLION_M / 2.0)
}

/// The first surface along o + t·d (t > 0).
pub fn trace(c: &Ctx, o: V3, d: V3) -> Hit {
    let s = c.scene;
    let hw = c.hw;
    let mut best = Hit { t: f64::INFINITY, kind: Kind::Nothing, n: V3::new(0.0, 1.0, 0.0) };
    let mut consider = |t: f64, kind: Kind, n: V3| {
        if t > 0.0 && t < best.t {
            best = Hit { t, kind, n };
        }
    };
    if d.y < 0.0 {
        consider(-o.y / d.y, Kind::Floor, V3::new(0.0, 1.0, 0.0));
    } else if d.y > 0.0 {
        let top = if c.r.street.is_some() { Kind::Outside } else { Kind::Ceiling };
        consider((s.height_m - o.y) / d.y, top, V3::new(0.0, -1.0, 0.0));
    }
    if d.x < 0.0 {
        consider((-hw - o.x) / d.x, Kind::Wall(0), V3::new(1.0, 0.0, 0.0));
    } else if d.x > 0.0 {
        consider((hw - o.x) / d.x, Kind::Wall(1), V3::new(-1.0, 0.0, 0.0));
    }
    if d.z > 0.0 {
        consider((s.length_m - o.z) / d.z, Kind::End, V3::new(0.0, 0.0, -1.0));
    } else if d.z < 0.0 {
        consider(-o.z / d.z, Kind::Start, V3::new(0.0, 0.0, 1.0));
    }
    if let Some((t, i, n)) = c.r.props.hit(o, d, best.t) {
        return Hit { t, kind: Kind::Prop(i), n };
    }
    match best.kind {
        Kind::Wall(side) => {
            let p = o + d * best.t;
            if let Some((i, f)) = feature_at(&c.r.walls[side], p.z) {
                match &f.kind {
                    FeatureKind::Window { y0, y1, mullion_m, .. }
                        if on_glass(p.z, p.y, f.z0, f.z1, *y0, *y1, *mullion_m) =>
                    {
                        return Hit { kind: Kind::Outside, ..best };
                    }
                    FeatureKind::Opening { y1, side: sd } if p.y < *y1 => {
                        return trace_side(c, o, d, best.t, side, i, sd);
                    }
                    _ => {}
                }
            }
        }
        Kind::End => {
            let p = o + d * best.t;
            let glass = match c.r.end {
                End::Window { half_width_m, y0, y1 } => {
                    on_glass(p.x, p.y, -half_width_m, half_width_m, y0, y1, half_width_m * 2.0 / 3.0)
                }
                End::Glass { mullion_m } => on_glass(p.x, p.y, -hw, hw, 0.0, s.height_m, mullion_m),
                _ => false,
            };
            if glass {
                return Hit { kind: Kind::Outside, ..best };
            }
        }
        _ => {}
    }
    best
}

/// Continue a ray that went through an opening at t_w into the box behind the wall.
fn trace_side(c: &Ctx, o: V3, d: V3, t_w: f64, wall: usize, feat: usize, sd: &Side) -> Hit {
    let sg = if wall == 0 { -1.0 } else { 1.0 };
    let far_x = sg * (c.hw + sd.depth_m);
    let mut best = Hit { t: f64::INFINITY, kind: Kind::Nothing, n: V3::new(0.0, 1.0, 0.0) };
    let mut consider = |t: f64, part: SidePart, n: V3| {
        if t > t_w && t < best.t {
            best = Hit { t, kind: Kind::Side { wall, feat, part }, n };
        }
    };
    if d.y < 0.0 {
        consider(-o.y / d.y, SidePart::Floor, V3::new(0.0, 1.0, 0.0));
    } else if d.y > 0.0 {
        consider((sd.height_m - o.y) / d.y, SidePart::Ceiling, V3::new(0.0, -1.0, 0.0));
    }
    if d.x != 0.0 {
        consider((far_x - o.x) / d.x, SidePart::Far, V3::new(-sg, 0.0, 0.0));
    }
    if d.z < 0.0 {
        consider((sd.z0 - o.z) / d.z, SidePart::NearZ, V3::new(0.0, 0.0, 1.0));
    } else if d.z > 0.0 {
        consider((sd.z1 - o.z) / d.z, SidePart::FarZ, V3::new(0.0, 0.0, -1.0));
    }
    if let SideKind::Stairs { rise_m, run_m, steps } = sd.kind {
        for k in 1..=steps {
            let xa = sg * (c.hw + f64::from(k) * run_m);
            let lo = V3::new(xa.min(far_x), 0.0, sd.z0);
            let hi = V3::new(xa.max(far_x), f64::from(k) * rise_m, sd.z1);
            if let Some((t, n)) = intersect(&Shape::Box { lo, hi }, o, d, best.t)
                && t > t_w
            {
                best = Hit { t, kind: Kind::Side { wall, feat, part: SidePart::Step }, n };
            }
        }
    }
    if best.kind == Kind::Nothing {
        best = Hit { t: t_w, kind: Kind::Wall(wall), n: V3::new(-sg, 0.0, 0.0) };
    }
    // A side street has the sky above it too.
    if c.r.street.is_some() && best.kind == (Kind::Side { wall, feat, part: SidePart::Ceiling }) {
        best.kind = Kind::Outside;
    }
    best
}

fn lum(c: Rgb) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

fn mul3(a: Rgb, b: Rgb) -> Rgb {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn add3(a: Rgb, b: Rgb) -> Rgb {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Irradiance (RGB) at p with unit normal n from the nearest lights of each row and the
/// daylight through glass walls.
pub fn irradiance(c: &Ctx, p: V3, n: V3) -> Rgb {
    let l = &c.r.lights;
    let mut e = [0f32; 3];
    if l.count > 0 && l.power > 0.0 {
        let y = c.scene.height_m - l.drop_m - 0.05;
        let k = ((p.z - l.z0) / l.spacing_m).round();
        let reach: i32 = if l.spacing_m < 2.0 { 3 } else { 2 };
        let spot = matches!(l.shape, LightShape::Spot { .. });
        let inv_lum = 1.0 / lum(l.emit).max(1e-3);
        for dk in -reach..=reach {
            let kk = k + f64::from(dk);
            if kk < 0.0 || kk >= f64::from(l.count) {
                continue;
            }
            let ki = kk as u32;
            for (ri, &rx) in l.rows.iter().enumerate() {
                let Some(col) = l.light(ki, ri) else { continue };
                let v = V3::new(rx, y, l.z0 + kk * l.spacing_m) - p;
                let d2 = v.dot(v);
                let dist = d2.sqrt();
                let cos = n.dot(v) / dist;
                if cos <= 0.0 {
                    continue;
                }
                let mut w = cos / (d2 + 0.8);
                if spot {
                    let down = v.y / dist;
                    w *= down * down * 1.6;
                }
                let w = (w as f32) * l.power * inv_lum;
                e = add3(e, scale(col, w));
            }
        }
    }
    for (side, wall) in c.r.walls.iter().enumerate() {
        if wall.glass_share <= 0.0 {
            continue;
        }
        let sg = if side == 0 { -1.0 } else { 1.0 };
        let to_wall = (n.x * sg).max(0.0);
        let gap = (c.hw - sg * p.x).max(0.0);
        let day = scale(c.r.outside.horizon, c.r.outside.brightness.min(4.0) * 0.2 * wall.glass_share);
        let k = 0.5 * to_wall as f32 + 0.35 * (n.y.max(0.0) as f32) * (-(gap / 2.5) as f32).exp();
        e = add3(e, scale(day, k));
    }
    e
}

/// Colour of the outside along the unit direction `d`: sky, a skyline, the ground.
pub fn outside(o: &Outside, d: V3) -> Rgb {
    let e = d.y;
    let az = d.x.atan2(d.z);
    let bin = (az / 0.06).floor() as i64;
    let h = hash01(o.seed, bin, 0);
    let top = if h < 0.55 { 0.01 + 0.22 * f64::from(hash01(o.seed, bin, 1)) } else { -1.0 };
    let b = o.brightness;
    let c = if e < 0.0 {
        scale(o.ground, b * 0.55)
    } else if e < top {
        let grey = 0.45 + 0.4 * hash01(o.seed, bin, 2);
        let rows = line_coverage(e, 0.03, 0.012, 1e-3) * 0.3;
        scale([grey, grey, grey * 1.03], b * 0.75 * (1.0 - rows))
    } else {
        scale(lerp(o.horizon, o.sky, (e.sqrt() as f32).min(1.0)), b)
    };
    // Glass: slightly green, 85 % transmission.
    [c[0] * 0.84, c[1] * 0.86, c[2] * 0.85]
}

fn floor_albedo(c: &Ctx, x: f64, z: f64, fp: f64) -> Rgb {
    let f = &c.r.floor;
    let seed = c.r.seed;
    let mut a = match f.pattern {
        FloorPattern::Tiles { size_m: s, grout_m, jitter } => {
            let fade = (1.0 - (fp / s * 2.0) as f32).clamp(0.0, 1.0);
            let j = (hash01(seed, (x / s).floor() as i64, (z / s).floor() as i64) - 0.5) * 2.0 * jitter * fade;
            let tile = scale(f.base, 1.0 + j);
            let cx = line_coverage(x, s, grout_m, fp);
            let cz = line_coverage(z, s, grout_m, fp);
            lerp(tile, scale(lerp(f.base, f.alt, 0.5), 0.8), 1.0 - (1.0 - cx) * (1.0 - cz))
        }
        FloorPattern::Checker { size_m: s } => {
            let sx = 2.0 * line_coverage(x, 2.0 * s, s, fp) - 1.0;
            let sz = 2.0 * line_coverage(z, 2.0 * s, s, fp) - 1.0;
            lerp(f.base, f.alt, 0.5 + 0.5 * sx * sz)
        }
        FloorPattern::Carpet { fleck, blotch } => {
            let cell = 0.015;
            let fade = (1.0 - (fp / cell / 3.0) as f32).clamp(0.0, 1.0);
            let fl = (hash01(seed, (x / cell).floor() as i64, (z / cell).floor() as i64) - 0.5) * 2.0 * fleck * fade;
            let b = (value_noise(seed ^ 0xB10C, x / 0.45, z / 0.45) - 0.5) * 2.0 * blotch;
            scale(f.base, 1.0 + fl + b)
        }
        FloorPattern::Concrete { mottle } => {
            let n1 = value_noise(seed ^ 0xC0C, x / 1.7, z / 1.7) - 0.5;
            let fade = (1.0 - (fp / 0.25) as f32).clamp(0.0, 1.0);
            let n2 = (value_noise(seed ^ 0xC0D, x / 0.2, z / 0.2) - 0.5) * fade;
            scale(f.base, 1.0 + mottle * (1.6 * n1 + 0.6 * n2))
        }
        FloorPattern::Terrazzo { speck } => {
            let cell = 0.02;
            let fade = (1.0 - (fp / cell / 3.0) as f32).clamp(0.0, 1.0);
            let (i, j) = ((x / cell).floor() as i64, (z / cell).floor() as i64);
            let h = hash01(seed, i, j);
            let chip = if h < speck * 0.5 {
                f.alt
            } else if h > 1.0 - speck * 0.25 {
                scale(f.base, 0.55)
            } else {
                f.base
            };
            // Far away the chips average out.
            let mean = lerp(lerp(f.base, f.alt, speck * 0.5), scale(f.base, 0.55), speck * 0.25);
            lerp(mean, chip, fade)
        }
        FloorPattern::Planks { width_m, length_m } => {
            let ix = (x / width_m).floor() as i64;
            let off = f64::from(hash01(seed, ix, 7)) * length_m;
            let iz = ((z + off) / length_m).floor() as i64;
            let fade = (1.0 - (fp / width_m * 2.0) as f32).clamp(0.0, 1.0);
            let j = (hash01(seed, ix, iz) - 0.5) * 0.3 * fade;
            let grain = (value_noise(seed ^ 0x6A1, x / 0.01, z / 0.4) - 0.5) * 0.12 * fade;
            let plank = lerp(f.base, f.alt, 0.3 * hash01(seed ^ 3, ix, iz) * fade);
            let seam = 1.0
                - (1.0 - line_coverage(x, width_m, 0.004, fp)) * (1.0 - line_coverage(z + off, length_m, 0.004, fp));
            lerp(scale(plank, 1.0 + j + grain), scale(f.base, 0.45), seam)
        }
        FloorPattern::Lino { mottle } => {
            let n = value_noise(seed ^ 0x1170, x / 0.3, z / 0.3) - 0.5;
            scale(f.base, 1.0 + mottle * 2.0 * n)
        }
    };
    let soft = fp.max(1e-3);
    for &(gx, half, colour) in &f.guides {
        a = lerp(a, colour, ramp(half - (x - gx).abs(), soft));
    }
    a
}

fn wall_surface(w: &Wall, z: f64, y: f64, fp: f64, seed: u64) -> Rgb {
    let soft = fp.max(1e-4);
    let mut c = match &w.pattern {
        WallPattern::Paint => w.base,
        WallPattern::Blocks { w_m, h_m, mortar } => {
            let row = (y / h_m).floor();
            let shift = if row as i64 % 2 == 0 { 0.0 } else { w_m / 2.0 };
            let cy = line_coverage(y, *h_m, 0.01, fp);
            let cz = line_coverage(z + shift, *w_m, 0.01, fp);
            lerp(w.base, *mortar, 1.0 - (1.0 - cy) * (1.0 - cz))
        }
        WallPattern::Panels { w_m, seam } => lerp(w.base, *seam, line_coverage(z, *w_m, 0.008, fp)),
        WallPattern::Tiles { size_m, grout } => {
            let cy = line_coverage(y, *size_m, 0.004, fp);
            let cz = line_coverage(z, *size_m, 0.004, fp);
            lerp(w.base, *grout, 1.0 - (1.0 - cy) * (1.0 - cz))
        }
    };
    if let Some((h, lower)) = w.lower {
        c = lerp(c, lower, ramp(h - y, soft));
    }
    if w.skirting_m > 0.0 {
        c = lerp(c, w.skirting, ramp(w.skirting_m - y, soft));
    }
    let n = value_noise(seed ^ 0x3A11, z / 0.7, y / 0.7) - 0.5;
    scale(c, 1.0 + 0.06 * n)
}

/// A notice board's face: frame, cork, pinned sheets with lines of text.
#[allow(clippy::too_many_arguments)] // a flat shading kernel: the rectangle, two colours, seed, footprint
fn board(z: f64, y: f64, z0: f64, z1: f64, y0: f64, y1: f64, frame: Rgb, cork: Rgb, seed: u64, fp: f64) -> Rgb {
    let soft = fp.max(1e-4);
    let inner = (z - z0).min(z1 - z).min(y - y0).min(y1 - y);
    let (cz, cy) = (0.24, 0.3);
    let (i, j) = (((z - z0) / cz).floor() as i64, ((y - y0) / cy).floor() as i64);
    let mut c = cork;
    if hash01(seed, i, j) < 0.75 {
        let (u, v) = ((z - z0) - i as f64 * cz, (y - y0) - j as f64 * cy);
        let m = 0.02 + 0.03 * f64::from(hash01(seed, i, j + 99));
        let d = (u - m).min(cz - m - u).min(v - m).min(cy - m - v);
        let paper = [[0.95, 0.95, 0.93], [0.95, 0.9, 0.55], [0.75, 0.85, 0.95], [0.95, 0.75, 0.75]]
            [(hash01(seed, i, j + 7) * 4.0) as usize % 4];
        let text = line_coverage(v, 0.02, 0.006, fp) * (1.0 - (fp / 0.01) as f32).clamp(0.0, 1.0) * 0.6;
        let sheet =
            lerp(paper, [0.15, 0.15, 0.18], if u > 0.04 && u < cz - 0.05 && v < cy - 0.06 { text } else { 0.0 });
        c = lerp(c, sheet, ramp(d, soft));
    }
    lerp(frame, c, ramp(inner - 0.03, soft))
}

fn wall_albedo(c: &Ctx, side: usize, z: f64, y: f64, fp: f64) -> Rgb {
    let w = &c.r.walls[side];
    let seed = c.r.seed ^ side as u64;
    let soft = fp.max(1e-4);
    if let Some((_, f)) = feature_at(w, z) {
        match &f.kind {
            FeatureKind::Door { y1, panel, frame, handle_at_z1, vision } if y <= *y1 => {
                let inner = (z - f.z0).min(f.z1 - z).min(y1 - y);
                let mut col = lerp(*frame, *panel, ramp(inner - 0.06, soft));
                if *vision {
                    let d = (z - f.z0 - 0.22).min(f.z1 - z - 0.22).min(y - 1.25).min(1.85 - y);
                    col = lerp(col, [0.08, 0.09, 0.1], ramp(d, soft));
                }
                let hz = if *handle_at_z1 { f.z1 - 0.14 } else { f.z0 + 0.14 };
                let inside = (0.06 - (z - hz).abs()).min(0.025 - (y - 1.0).abs());
                return lerp(col, [0.7, 0.7, 0.72], ramp(inside, soft));
            }
            FeatureKind::Poster { y0, y1, colours } if y >= *y0 && y <= *y1 => {
                let inner = (z - f.z0).min(f.z1 - z).min(y - y0).min(y1 - y);
                let t = ((y - y0) / (y1 - y0) * 3.0).floor().clamp(0.0, 2.0) as usize;
                return lerp([0.92, 0.92, 0.9], colours[t], ramp(inner - 0.03, soft));
            }
            FeatureKind::Board { y0, y1, frame, cork, seed } if y >= *y0 && y <= *y1 => {
                return board(z, y, f.z0, f.z1, *y0, *y1, *frame, *cork, *seed, fp);
            }
            FeatureKind::Window { y0, y1, frame, .. } if y >= *y0 - MULLION_M && y <= *y1 + MULLION_M => {
                return *frame;
            }
            FeatureKind::Opening { y1, side: sd } if sd.leaf.is_some() && y < *y1 + 0.06 => {
                // A door frame around a room's doorway.
                return sd.leaf.map_or(w.base, |_| [0.8, 0.8, 0.8]);
            }
            _ => {}
        }
    }
    let base = wall_surface(w, z, y, fp, seed);
    match &c.r.street {
        Some(st) if y > st.ground_m => facade(st, side, z, y - st.ground_m, base, fp),
        _ => base,
    }
}

/// A street's building front above its ground storey (`Street`): window `(i, j)` of bay i and
/// storey j, a frame around its glass; some windows lit or blinded (a lighter pane).
pub(super) fn facade(st: &Street, side: usize, z: f64, h: f64, wall: Rgb, fp: f64) -> Rgb {
    let soft = fp.max(1e-4);
    let (i, j) = ((z / st.bay_m).floor(), (h / st.storey_m).floor());
    let (u, v) = (z - i * st.bay_m, h - j * st.storey_m);
    let (ww, wh) = (st.window_w * st.bay_m, st.window_h * st.storey_m);
    let (u0, v0) = ((st.bay_m - ww) / 2.0, (st.storey_m - wh) / 2.0);
    let outer = (u - u0).min(u0 + ww - u).min(v - v0).min(v0 + wh - v);
    let mut pane = st.glass;
    let x = hash01(st.seed ^ side as u64, i as i64, j as i64);
    if x < 0.15 {
        pane = lerp(pane, [0.75, 0.72, 0.62], 0.6);
    }
    let window = lerp(st.frame, pane, ramp(outer - 0.06, soft));
    lerp(wall, window, ramp(outer, soft))
}

fn ceiling_albedo(c: &Ctx, x: f64, z: f64, fp: f64) -> Rgb {
    let ce = &c.r.ceiling;
    match ce.pattern {
        CeilingPattern::Tiles { size_m, seam } => {
            let sx = line_coverage(x + c.hw, size_m, 0.015, fp);
            let sz = line_coverage(z, size_m, 0.015, fp);
            lerp(ce.base, seam, 1.0 - (1.0 - sx) * (1.0 - sz))
        }
        CeilingPattern::Plain => ce.base,
        CeilingPattern::Exposed { .. } => {
            let n = value_noise(c.r.seed ^ 0xCE1, x / 0.5, z / 0.5) - 0.5;
            scale(ce.base, 1.0 + 0.15 * n)
        }
    }
}

/// Flush light fittings on the ceiling: share of (x, z) covered by a lit fitting and its
/// colour, or the dim face of a fitting that is off.
fn ceiling_light(c: &Ctx, x: f64, z: f64, soft: f64) -> Option<(f32, Rgb)> {
    let l = &c.r.lights;
    if l.count == 0 || l.drop_m > 0.0 {
        return None;
    }
    let kf = ((z - l.z0) / l.spacing_m).round().clamp(0.0, f64::from(l.count - 1));
    let k = kf as u32;
    let dzc = z - (l.z0 + kf * l.spacing_m);
    let mut best: Option<(f32, Rgb)> = None;
    for (ri, &rx) in l.rows.iter().enumerate() {
        let m = match l.shape {
            LightShape::Panel { half_along_m, half_across_m } | LightShape::Strip { half_along_m, half_across_m } => {
                ramp(half_along_m - dzc.abs(), soft).min(ramp(half_across_m - (x - rx).abs(), soft))
            }
            LightShape::Spot { radius_m } => ramp(radius_m - (x - rx).hypot(dzc), soft),
        };
        if m > best.map_or(0.0, |b| b.0) {
            let col = l.light(k, ri).unwrap_or([0.75, 0.75, 0.75]);
            best = Some((m, col));
        }
    }
    best
}

fn prop_albedo(m: &Mat, p: V3, n: V3, fp: f64, view_cos: f64, seed: u64) -> (Rgb, bool) {
    let soft = fp.max(1e-4);
    let front = n.x.abs() > 0.5;
    match m {
        Mat::Plain(c) => (*c, false),
        Mat::Emit(c) => (*c, true),
        Mat::Metal(c) => (scale(*c, 0.75 + 0.6 * ((1.0 - view_cos) * (1.0 - view_cos)) as f32), false),
        Mat::Wood(c) => {
            let g = value_noise(seed ^ 0x77, p.z * 1.5, (p.x + p.y) * 30.0) - 0.5;
            (scale(*c, 1.0 + 0.2 * g), false)
        }
        Mat::Foliage(c) => {
            let a = value_noise(seed ^ 0xF01, p.x * 14.0 + p.y * 9.0, p.z * 14.0 - p.y * 6.0);
            let b = value_noise(seed ^ 0xF02, p.x * 40.0, p.z * 40.0 + p.y * 40.0);
            let fade = (1.0 - (fp / 0.03) as f32).clamp(0.0, 1.0);
            (scale(*c, 0.45 + 1.1 * a + (b - 0.5) * 0.5 * fade), false)
        }
        Mat::Stripes { a, b, period } => (lerp(*a, *b, line_coverage(p.y, *period, period / 2.0, fp)), false),
        Mat::Locker { base, door_m, u0, tiers, top } => {
            if !front {
                return (scale(*base, 0.9), false);
            }
            let u = p.z - u0;
            let seam = line_coverage(u, *door_m, 0.008, fp);
            let tier_h = top / f64::from(*tiers);
            let tseam = line_coverage(p.y, tier_h, 0.008, fp);
            let (du, dy) = (u.rem_euclid(*door_m) / door_m, p.y.rem_euclid(tier_h) / tier_h);
            let vent = if (0.25..0.75).contains(&du) && (0.72..0.9).contains(&dy) {
                line_coverage(p.y, 0.02, 0.008, fp) * 0.8
            } else {
                0.0
            };
            let handle = ramp((0.03 - (du - 0.85).abs() * door_m).min(0.04 - (dy - 0.5).abs() * tier_h), soft);
            let mut c = lerp(*base, scale(*base, 0.35), 1.0 - (1.0 - seam) * (1.0 - tseam));
            c = lerp(c, scale(*base, 0.3), vent);
            (lerp(c, [0.75, 0.75, 0.77], handle), false)
        }
        Mat::Cabinet { base, door_m, u0, top } => {
            if !front {
                return (*base, false);
            }
            let u = p.z - u0;
            let seam = line_coverage(u, *door_m, 0.006, fp);
            let drawer = line_coverage(p.y - (top - 0.18), 10.0, 0.006, fp);
            let du = u.rem_euclid(*door_m) / door_m;
            let knob = ramp((0.02 - (du - 0.88).abs() * door_m).min(0.05 - (p.y - (top - 0.3)).abs()), soft);
            let c = lerp(*base, scale(*base, 0.4), 1.0 - (1.0 - seam) * (1.0 - drawer));
            (lerp(c, [0.3, 0.3, 0.3], knob), false)
        }
    }
}

/// Colour (HDR) and distance along one ray. `fp0` is the texture footprint at the ray's
/// origin, `fp_per_m` its growth per metre; `bounce` allows one floor reflection.
pub fn shade(c: &Ctx, o: V3, d: V3, fp0: f64, fp_per_m: f64, bounce: bool) -> (Rgb, f64) {
    let hit = trace(c, o, d);
    let dl = d.norm();
    let dn = d * (1.0 / dl);
    let dist = hit.t * dl;
    if hit.kind == Kind::Nothing {
        return ([0.0; 3], f64::INFINITY);
    }
    if hit.kind == Kind::Outside {
        return (outside(&c.r.outside, dn), dist);
    }
    let p = o + d * hit.t;
    let n = hit.n;
    let cos_inc = dn.dot(n).abs().max(0.05);
    let fp = fp0 + dist * fp_per_m / cos_inc;
    let soft = fp.max(1e-3);
    let r = c.r;
    let mut emission: Option<Rgb> = None;
    let mut ao = 1.0f32;
    let albedo = match hit.kind {
        Kind::Floor => {
            let dw = (c.hw - p.x.abs()).max(0.0);
            ao = 1.0 - 0.35 * (-(dw / 0.2) as f32).exp();
            ao *= floor_shadow(c, p);
            floor_albedo(c, p.x, p.z, fp)
        }
        Kind::Ceiling => {
            let a = ceiling_albedo(c, p.x, p.z, fp);
            if let Some((m, col)) = ceiling_light(c, p.x, p.z, soft) {
                emission = Some(scale(col, m));
                scale(a, 1.0 - m)
            } else {
                a
            }
        }
        Kind::Wall(side) => {
            ao = (1.0 - 0.3 * (-(p.y / 0.12) as f32).exp())
                * (1.0 - 0.2 * (-((c.scene.height_m - p.y) / 0.15) as f32).exp());
            wall_albedo(c, side, p.z, p.y, fp)
        }
        Kind::End => {
            let base = r.end_wall;
            match r.end {
                End::Door { half_width_m, y1, panel } => {
                    let inside = (half_width_m - p.x.abs()).min(y1 - p.y);
                    let split = 1.0 - line_coverage(p.x + 0.01, 10.0 * half_width_m, 0.02, fp);
                    lerp(base, scale(panel, 0.4 + 0.6 * split), ramp(inside, soft))
                }
                End::Window { .. } | End::Glass { .. } => [0.3, 0.3, 0.32],
                End::Plain => base,
            }
        }
        Kind::Start => r.start_wall,
        Kind::Prop(i) => {
            let prop = &r.props.items[i as usize];
            let (a, emits) = prop_albedo(&prop.mat, p, n, fp, cos_inc, r.seed ^ u64::from(i));
            if emits {
                return (a, dist);
            }
            a
        }
        Kind::Side { wall, feat, part } => {
            return (shade_side(c, p, n, wall, feat, part, dn), dist);
        }
        Kind::Outside | Kind::Nothing => [0.0; 3],
    };
    let light = if r.street.is_some() {
        // Sky light: the full dome on the ground, about half of it on a facade.
        scale(r.ambient, 0.55 + 0.45 * n.y.max(0.0) as f32)
    } else {
        add3(r.ambient, irradiance(c, p, n))
    };
    let mut col = scale(mul3(albedo, light), ao);
    if let Some(e) = emission {
        col = add3(col, e);
    }
    if bounce && hit.kind == Kind::Floor && r.floor.gloss > 0.0 {
        let cos_i = dn.y.abs() as f32;
        let f = &r.floor;
        let fres = f.gloss * (f.f0 + (1.0 - f.f0) * (1.0 - cos_i).powi(5));
        if fres > 0.004 {
            let rd = V3::new(d.x, -d.y, d.z);
            let (rc, rdist) = shade(c, p + V3::new(0.0, 1e-7, 0.0), rd, fp, fp_per_m + f.roughness, false);
            let w = fres * (-(rdist / f.blur_m) as f32).exp();
            col = lerp(col, rc, w);
        }
    }
    (col, dist)
}

/// Contact shadows of objects standing near the floor point p.
fn floor_shadow(c: &Ctx, p: V3) -> f32 {
    let props = &c.r.props;
    if props.is_empty() {
        return 1.0;
    }
    let mut f = 1.0f32;
    for z in [p.z - 0.5, p.z + 0.5] {
        for i in props.near(z) {
            let prop = &props.items[i as usize];
            if !prop.shadow {
                continue;
            }
            if let Some((b, y0)) = prop.footprint() {
                let dx = (b[0] - p.x).max(p.x - b[1]).max(0.0);
                let dz = (b[2] - p.z).max(p.z - b[3]).max(0.0);
                let d = dx.hypot(dz);
                let k = if y0 > 0.05 {
                    // Raised (bench seats): a soft shadow under and around.
                    1.0 - 0.45 * (-(d / 0.25) as f32).exp()
                } else {
                    1.0 - 0.5 * (-(d / 0.1) as f32).exp()
                };
                f = f.min(k);
            }
        }
    }
    f
}

/// Shading inside the space behind an opening: flat colours, darker deeper in, a bright
/// window in the far wall, an open door leaf, stairs with lit treads and darker risers.
fn shade_side(c: &Ctx, p: V3, n: V3, wall: usize, feat: usize, part: SidePart, dn: V3) -> Rgb {
    let FeatureKind::Opening { side: sd, .. } = &c.r.walls[wall].features[feat].kind else {
        return [0.0; 3];
    };
    let sg = if wall == 0 { -1.0 } else { 1.0 };
    let behind = (sg * p.x - c.hw).max(0.0);
    let dim = (-(behind / (sd.depth_m * 0.8 + 1.0)) as f32).exp();
    let light = scale(add3(c.r.ambient, scale(c.r.lights.emit, 0.08 * c.r.lights.power)), sd.light * dim);
    let albedo = match part {
        SidePart::Floor => sd.floor,
        SidePart::Ceiling => sd.ceiling,
        SidePart::Far => {
            if sd.far_window && p.y > 0.8 && p.y < sd.height_m - 0.4 && (p.z - sd.z0).min(sd.z1 - p.z) > 0.25 {
                return outside(&c.r.outside, dn);
            }
            sd.wall
        }
        SidePart::NearZ | SidePart::FarZ => {
            if let Some((leaf, at_z0)) = sd.leaf {
                let on_leaf = (part == SidePart::NearZ) == at_z0 && behind < 0.9 && p.y < 2.05;
                if on_leaf {
                    return mul3(leaf, scale(light, 1.2));
                }
            }
            sd.wall
        }
        SidePart::Step => {
            if n.y > 0.5 {
                scale(sd.floor, 1.1)
            } else {
                scale(sd.floor, 0.6)
            }
        }
    };
    mul3(albedo, light)
}
