//! Objects in the corridor — lockers, cabinets, benches, plants, bins, pillars, people, pipes,
//! ducts, hanging lights — as a few analytic primitives with a material, and a 1-D grid along
//! the corridor so a ray tests only the objects near the stretch of corridor it crosses.

use crate::texture::Rgb;
use crate::vec3::V3;

/// An analytic shape (world metres).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Axis-aligned box.
    Box {
        lo: V3,
        hi: V3,
    },
    /// Vertical cylinder (axis along Y) from `y0` to `y1`.
    CylY {
        x: f64,
        z: f64,
        r: f64,
        y0: f64,
        y1: f64,
    },
    /// Cylinder along the corridor (axis along Z): pipes, handrails.
    CylZ {
        x: f64,
        y: f64,
        r: f64,
        z0: f64,
        z1: f64,
    },
    Sphere {
        c: V3,
        r: f64,
    },
}

/// How an object's surface looks.
#[derive(Debug, Clone, PartialEq)]
pub enum Mat {
    Plain(Rgb),
    /// A bank of lockers: door seams every `door_m` along its long axis from `u0`, `tiers`
    /// rows of doors, vents and handles.
    Locker {
        base: Rgb,
        door_m: f64,
        u0: f64,
        tiers: u32,
        top: f64,
    },
    /// Cupboard fronts: doors and a drawer row.
    Cabinet {
        base: Rgb,
        door_m: f64,
        u0: f64,
        top: f64,
    },
    /// Wood grain along the long axis.
    Wood(Rgb),
    /// Leaves: a noisy mix of dark and light greens.
    Foliage(Rgb),
    /// Horizontal stripes (shirts, jumpers).
    Stripes {
        a: Rgb,
        b: Rgb,
        period: f64,
    },
    /// Light emitted, not reflected (HDR): hanging light tubes, exit signs.
    Emit(Rgb),
    /// Brushed metal: brighter at grazing angles.
    Metal(Rgb),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Prop {
    pub shape: Shape,
    pub mat: Mat,
    /// Darkens the floor around its footprint (contact shadow).
    pub shadow: bool,
}

impl Prop {
    pub fn new(shape: Shape, mat: Mat) -> Self {
        Prop { shape, mat, shadow: true }
    }

    /// Footprint on the floor (x0, x1, z0, z1) and the height of its underside, for contact
    /// shadows; `None` when it does not come near the floor.
    pub fn footprint(&self) -> Option<([f64; 4], f64)> {
        match self.shape {
            Shape::Box { lo, hi } if lo.y < 0.6 => Some(([lo.x, hi.x, lo.z, hi.z], lo.y)),
            Shape::CylY { x, z, r, y0, .. } if y0 < 0.6 => Some(([x - r, x + r, z - r, z + r], y0)),
            _ => None,
        }
    }
}

/// Objects made of props (a person is eight parts, a bench three), each with its bounding box,
/// and a grid of `bin_m`-long bins along Z; objects longer than `LONG_M` sit in `long` and are
/// tested by every ray. A ray tests an object's parts only when it meets its bounding box.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Props {
    pub items: Vec<Prop>,
    objects: Vec<Object>,
    long: Vec<u32>,
    bins: Vec<Vec<u32>>,
    bin_m: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Object {
    lo: V3,
    hi: V3,
    first: u32,
    end: u32,
}

const LONG_M: f64 = 6.0;

/// Bounding box of a shape.
fn bounds(s: &Shape) -> (V3, V3) {
    match *s {
        Shape::Box { lo, hi } => (lo, hi),
        Shape::CylY { x, z, r, y0, y1 } => (V3::new(x - r, y0, z - r), V3::new(x + r, y1, z + r)),
        Shape::CylZ { x, y, r, z0, z1 } => (V3::new(x - r, y - r, z0), V3::new(x + r, y + r, z1)),
        Shape::Sphere { c, r } => (V3::new(c.x - r, c.y - r, c.z - r), V3::new(c.x + r, c.y + r, c.z + r)),
    }
}

/// The ray's (entry, exit) t through the box [lo, hi]'s x, y and z slabs.
fn slabs(lo: V3, hi: V3, o: V3, d: V3) -> [(f64, f64); 3] {
    let slab = |lo: f64, hi: f64, o: f64, d: f64| {
        let inv = 1.0 / d;
        let (t1, t2) = ((lo - o) * inv, (hi - o) * inv);
        if t1 < t2 { (t1, t2) } else { (t2, t1) }
    };
    [slab(lo.x, hi.x, o.x, d.x), slab(lo.y, hi.y, o.y, d.y), slab(lo.z, hi.z, o.z, d.z)]
}

/// Whether the ray meets the box [lo, hi] for some t in (0, t_max).
fn meets_box(lo: V3, hi: V3, o: V3, d: V3, t_max: f64) -> bool {
    let [(xa, xb), (ya, yb), (za, zb)] = slabs(lo, hi, o, d);
    let enter = xa.max(ya).max(za).max(0.0);
    let exit = xb.min(yb).min(zb).min(t_max);
    enter <= exit
}

impl Props {
    /// Index `objects` (each a list of parts) for a corridor of length `length_m`.
    pub fn new(objects: Vec<Vec<Prop>>, length_m: f64) -> Props {
        let bin_m = 1.0;
        let n = (length_m / bin_m).ceil().max(1.0) as usize;
        let mut bins = vec![Vec::new(); n];
        let mut long = Vec::new();
        let mut items = Vec::new();
        let mut objs = Vec::new();
        for parts in objects.into_iter().filter(|p| !p.is_empty()) {
            let first = items.len() as u32;
            let (mut lo, mut hi) = bounds(&parts[0].shape);
            for p in &parts {
                let (a, b) = bounds(&p.shape);
                lo = V3::new(lo.x.min(a.x), lo.y.min(a.y), lo.z.min(a.z));
                hi = V3::new(hi.x.max(b.x), hi.y.max(b.y), hi.z.max(b.z));
            }
            items.extend(parts);
            let oi = objs.len() as u32;
            objs.push(Object { lo, hi, first, end: items.len() as u32 });
            if hi.z - lo.z > LONG_M {
                long.push(oi);
                continue;
            }
            let b0 = ((lo.z / bin_m).floor().max(0.0) as usize).min(n - 1);
            let b1 = ((hi.z / bin_m).floor().max(0.0) as usize).min(n - 1);
            for b in &mut bins[b0..=b1] {
                b.push(oi);
            }
        }
        Props { items, objects: objs, long, bins, bin_m }
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The nearest part along o + t·d with t in (0, t_max): (t, index, outward normal).
    pub fn hit(&self, o: V3, d: V3, t_max: f64) -> Option<(f64, u32, V3)> {
        let mut best: Option<(f64, u32, V3)> = None;
        let consider = |oi: u32, best: &mut Option<(f64, u32, V3)>| {
            let ob = &self.objects[oi as usize];
            let lim = best.map_or(t_max, |b| b.0);
            if !meets_box(ob.lo, ob.hi, o, d, lim) {
                return;
            }
            for i in ob.first..ob.end {
                let lim = best.map_or(t_max, |b| b.0);
                if let Some((t, n)) = intersect(&self.items[i as usize].shape, o, d, lim) {
                    *best = Some((t, i, n));
                }
            }
        };
        for &i in &self.long {
            consider(i, &mut best);
        }
        if self.bins.is_empty() {
            return best;
        }
        // Walk the bins the ray crosses, nearest first, and stop once a hit is closer than the
        // next bin's entry.
        let n = self.bins.len() as i64;
        let z_end = o.z + d.z * t_max;
        let b_start = (o.z / self.bin_m).floor() as i64;
        let b_end = (z_end / self.bin_m).floor() as i64;
        let step = if b_end >= b_start { 1 } else { -1 };
        let mut b = b_start;
        loop {
            if (0..n).contains(&b) {
                for &i in &self.bins[b as usize] {
                    consider(i, &mut best);
                }
            }
            if b == b_end {
                break;
            }
            // t where the ray leaves bin b.
            let edge = if step > 0 { (b + 1) as f64 * self.bin_m } else { b as f64 * self.bin_m };
            let t_exit = (edge - o.z) / d.z;
            if best.is_some_and(|h| h.0 <= t_exit) {
                break;
            }
            if (step > 0 && b >= n) || (step < 0 && b < 0) {
                break;
            }
            b += step;
        }
        best
    }

    /// Parts of the objects whose z extent may contain `z` (for contact shadows).
    pub fn near(&self, z: f64) -> impl Iterator<Item = u32> + '_ {
        let bin: &[u32] = if self.bins.is_empty() {
            &[]
        } else {
            &self.bins[((z / self.bin_m).floor().max(0.0) as usize).min(self.bins.len() - 1)]
        };
        bin.iter().flat_map(|&oi| {
            let ob = &self.objects[oi as usize];
            ob.first..ob.end
        })
    }
}

/// Entry t in (1e-9, t_max) and outward normal of a ray against a shape.
pub fn intersect(s: &Shape, o: V3, d: V3, t_max: f64) -> Option<(f64, V3)> {
    const EPS: f64 = 1e-9;
    match *s {
        Shape::Box { lo, hi } => {
            let [(xa, xb), (ya, yb), (za, zb)] = slabs(lo, hi, o, d);
            let enter = xa.max(ya).max(za);
            let exit = xb.min(yb).min(zb);
            if !(enter <= exit && enter > EPS && enter < t_max) {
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
        Shape::CylY { x, z, r, y0, y1 } => {
            // Side: (ox + t dx − x)² + (oz + t dz − z)² = r².
            let (px, pz) = (o.x - x, o.z - z);
            let a = d.x * d.x + d.z * d.z;
            let mut best: Option<(f64, V3)> = None;
            if a > 1e-18 {
                let b = px * d.x + pz * d.z;
                let c = px * px + pz * pz - r * r;
                let disc = b * b - a * c;
                if disc >= 0.0 {
                    let t = (-b - disc.sqrt()) / a;
                    let y = o.y + d.y * t;
                    if t > EPS && t < t_max && y >= y0 && y <= y1 {
                        let n = V3::new((px + d.x * t) / r, 0.0, (pz + d.z * t) / r);
                        best = Some((t, n));
                    }
                }
            }
            // Caps.
            if d.y != 0.0 {
                for (yc, ny) in [(y1, 1.0), (y0, -1.0)] {
                    let t = (yc - o.y) / d.y;
                    if t > EPS && t < best.map_or(t_max, |b| b.0) && (ny > 0.0) == (d.y < 0.0) {
                        let (hx, hz) = (px + d.x * t, pz + d.z * t);
                        if hx * hx + hz * hz <= r * r {
                            best = Some((t, V3::new(0.0, ny, 0.0)));
                        }
                    }
                }
            }
            best
        }
        Shape::CylZ { x, y, r, z0, z1 } => {
            let (px, py) = (o.x - x, o.y - y);
            let a = d.x * d.x + d.y * d.y;
            if a < 1e-18 {
                return None;
            }
            let b = px * d.x + py * d.y;
            let c = px * px + py * py - r * r;
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / a;
            let z = o.z + d.z * t;
            (t > EPS && t < t_max && z >= z0 && z <= z1)
                .then(|| (t, V3::new((px + d.x * t) / r, (py + d.y * t) / r, 0.0)))
        }
        Shape::Sphere { c, r } => {
            let q = o - c;
            let a = d.dot(d);
            let b = q.dot(d);
            let cc = q.dot(q) - r * r;
            let disc = b * b - a * cc;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / a;
            (t > EPS && t < t_max).then(|| (t, (q + d * t) * (1.0 / r)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each shape against a ray whose hit is known by hand.
    #[test]
    fn shapes_are_hit_where_the_geometry_says() {
        let o = V3::new(0.0, 1.0, 0.0);
        let d = V3::new(0.0, 0.0, 1.0);
        let b = Shape::Box { lo: V3::new(-0.5, 0.0, 4.0), hi: V3::new(0.5, 2.0, 5.0) };
        let (t, n) = intersect(&b, o, d, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-12 && n == V3::new(0.0, 0.0, -1.0));
        assert!(intersect(&b, o, d, 3.9).is_none());
        // Vertical cylinder of radius 0.5 centred 6 m ahead: entered at z = 5.5.
        let c = Shape::CylY { x: 0.0, z: 6.0, r: 0.5, y0: 0.0, y1: 2.0 };
        let (t, n) = intersect(&c, o, d, 100.0).unwrap();
        assert!((t - 5.5).abs() < 1e-12 && (n.z + 1.0).abs() < 1e-12);
        // A ray from above hits its top cap.
        let (t, n) = intersect(&c, V3::new(0.1, 3.0, 6.0), V3::new(0.0, -1.0, 0.0), 100.0).unwrap();
        assert!((t - 1.0).abs() < 1e-12 && n == V3::new(0.0, 1.0, 0.0));
        // Pipe along Z 1 m to the right at the ray's height: a ray going right meets it at 0.9 m.
        let p = Shape::CylZ { x: 1.0, y: 1.0, r: 0.1, z0: 0.0, z1: 10.0 };
        let (t, n) = intersect(&p, o, V3::new(1.0, 0.0, 0.0), 100.0).unwrap();
        assert!((t - 0.9).abs() < 1e-12 && (n.x + 1.0).abs() < 1e-12);
        // Sphere: a ray 0.3 off-centre of a radius-0.5 sphere enters at depth 3 − √(0.25 − 0.09).
        let s = Shape::Sphere { c: V3::new(0.3, 1.0, 3.0), r: 0.5 };
        let (t, _) = intersect(&s, o, d, 100.0).unwrap();
        assert!((t - (3.0 - 0.16f64.sqrt())).abs() < 1e-12);
    }

    /// The binned search finds exactly what testing every object finds.
    #[test]
    fn the_grid_agrees_with_brute_force() {
        let mut items = Vec::new();
        for k in 0..40 {
            let z = 0.7 * f64::from(k) + 0.3;
            let x = ((k * 37) % 11) as f64 / 10.0 - 0.5;
            items.push(Prop::new(
                Shape::Box { lo: V3::new(x - 0.2, 0.0, z), hi: V3::new(x + 0.2, 1.5, z + 0.4) },
                Mat::Plain([0.5; 3]),
            ));
        }
        items.push(Prop::new(Shape::CylZ { x: 0.8, y: 2.0, r: 0.1, z0: 0.0, z1: 30.0 }, Mat::Plain([0.2; 3])));
        // Objects of one to three parts.
        let objects: Vec<Vec<Prop>> = items.chunks(3).map(|c| c.to_vec()).collect();
        let props = Props::new(objects, 30.0);
        assert_eq!(props.items, items);
        for k in 0..500 {
            let a = f64::from(k) * 0.013;
            let o = V3::new(0.05 * a.sin(), 1.2, 0.1 + (k % 7) as f64 * 3.0);
            let d = V3::new(a.cos() * 0.4, -0.2 + 0.5 * (a * 3.0).sin(), if k % 5 == 0 { -1.0 } else { 1.0 });
            let brute = items
                .iter()
                .enumerate()
                .filter_map(|(i, p)| intersect(&p.shape, o, d, 50.0).map(|(t, _)| (t, i as u32)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let grid = props.hit(o, d, 50.0).map(|(t, i, _)| (t, i));
            assert_eq!(grid, brute, "ray {k}");
        }
    }
}
