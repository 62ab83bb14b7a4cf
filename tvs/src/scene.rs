//! A minimal perspective corridor drawn in image space, with a known VP and median line: the
//! fixture TVS is tested and benchmarked on without depending on the full renderer (`synth`).
//!
//! The corridor is a box seen by a level camera: the far end wall is the rectangle
//! `[u₀ − left, u₀ + right] × [v₀ − up, v₀ + down]` around the VP (u₀, v₀), and the four walls are
//! the cones from the VP through its corners. A point r (relative to the VP) outside the
//! rectangle belongs to the face through which the ray VP→r leaves the rectangle. Doors are
//! quads on a side wall between two depths (vertical sides, top and bottom on rays through the
//! VP); clutter is random lines and vertical blobs (people, bins). Pixels are 3×3 supersampled so
//! edges are anti-aliased like a photograph's.
//!
//! Truth: the floor–wall edges are the rays through (−left, down) and (right, down), so at the
//! row v₀ + down the floor's centre is at u₀ + (right − left)/2 — a point of the median line.

use corridor_core::camera::Pixel;
use image::{Rgb, RgbImage};
use rand::Rng;

/// A door on a side wall, between depths `near` ≥ `far` ≥ 1 (in units of the end wall's
/// distance: 1 is the end wall, 2 twice as close to the camera), `height` a fraction of the
/// wall's height.
#[derive(Debug, Clone, PartialEq)]
pub struct Door {
    pub left_wall: bool,
    pub far: f64,
    pub near: f64,
    pub height: f64,
    pub grey: u8,
}

/// A corridor picture and its exact features.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub width: u32,
    pub height: u32,
    pub vp: Pixel,
    /// End-wall extents around the VP: left, right, up, down (px, all > 0).
    pub end_wall: [f64; 4],
    /// Greys of floor, ceiling, left wall, right wall, end wall.
    pub greys: [u8; 5],
    pub doors: Vec<Door>,
    /// Clutter lines `[u1, v1, u2, v2]` and their grey.
    pub lines: Vec<([f64; 4], u8)>,
    /// Clutter blobs `[u_min, v_min, u_max, v_max]` and their grey.
    pub blobs: Vec<([f64; 4], u8)>,
}

#[derive(Clone, Copy)]
enum Face {
    Floor,
    Ceiling,
    Left,
    Right,
    End,
}

impl Scene {
    /// A random corridor with its VP at `vp` (which may lie outside the frame), a few doors and
    /// `clutter` random lines and blobs. Sizes scale with the image.
    pub fn random(width: u32, height: u32, vp: Pixel, clutter: usize, rng: &mut impl Rng) -> Self {
        let (w, h) = (f64::from(width), f64::from(height));
        let end_wall = [
            rng.random_range(0.03..0.09) * w,
            rng.random_range(0.03..0.09) * w,
            rng.random_range(0.04..0.10) * h,
            rng.random_range(0.04..0.10) * h,
        ];
        // Distinct greys so every face boundary is an edge: floor dark, ceiling light.
        let greys = [
            rng.random_range(40..90),
            rng.random_range(200..240),
            rng.random_range(120..160),
            rng.random_range(150..190),
            rng.random_range(90..120),
        ];
        let doors = (0..rng.random_range(1..4))
            .map(|_| {
                let far = rng.random_range(1.3..3.0);
                Door {
                    left_wall: rng.random_bool(0.5),
                    far,
                    near: far * rng.random_range(1.15..1.4),
                    height: rng.random_range(0.6..0.8),
                    grey: rng.random_range(20..250),
                }
            })
            .collect();
        let lines = (0..clutter)
            .map(|_| {
                let (u, v) = (rng.random_range(0.0..w), rng.random_range(0.0..h));
                let a: f64 = rng.random_range(0.0..std::f64::consts::PI);
                let l = rng.random_range(0.03..0.12) * w;
                ([u, v, u + l * a.cos(), v + l * a.sin()], rng.random_range(0..=255))
            })
            .collect();
        let blobs = (0..clutter / 3)
            .map(|_| {
                let (u, v) = (rng.random_range(0.0..w), rng.random_range(0.3 * h..0.8 * h));
                let (bw, bh) = (rng.random_range(0.03..0.08) * w, rng.random_range(0.15..0.4) * h);
                ([u, v, u + bw, v + bh], rng.random_range(0..=255))
            })
            .collect();
        Scene { width, height, vp, end_wall, greys, doors, lines, blobs }
    }

    /// A second point of the median line (the floor's centre line), below the VP.
    pub fn median_point(&self) -> Pixel {
        let [l, r, _, d] = self.end_wall;
        Pixel::new(self.vp.u + (r - l) / 2.0, self.vp.v + d)
    }

    fn grey_at(&self, u: f64, v: f64) -> u8 {
        for (b, g) in &self.blobs {
            if (b[0]..=b[2]).contains(&u) && (b[1]..=b[3]).contains(&v) {
                return *g;
            }
        }
        let (rx, ry) = (u - self.vp.u, v - self.vp.v);
        let [l, r, up, down] = self.end_wall;
        let tx = if rx > 0.0 {
            r / rx
        } else if rx < 0.0 {
            -l / rx
        } else {
            f64::INFINITY
        };
        let ty = if ry > 0.0 {
            down / ry
        } else if ry < 0.0 {
            -up / ry
        } else {
            f64::INFINITY
        };
        let face = if tx.min(ty) >= 1.0 {
            Face::End
        } else if tx < ty {
            if rx < 0.0 { Face::Left } else { Face::Right }
        } else if ry > 0.0 {
            Face::Floor
        } else {
            Face::Ceiling
        };
        if let Face::Left | Face::Right = face {
            // Depth z = 1/tx (1 at the end wall); the wall spans ry ∈ [−up·z, down·z].
            let z = 1.0 / tx;
            let left = matches!(face, Face::Left);
            for d in self.doors.iter().filter(|d| d.left_wall == left) {
                if (d.far..=d.near).contains(&z) && ry >= (down - d.height * (up + down)) * z {
                    return d.grey;
                }
            }
        }
        let i = match face {
            Face::Floor => 0,
            Face::Ceiling => 1,
            Face::Left => 2,
            Face::Right => 3,
            Face::End => 4,
        };
        self.greys[i]
    }

    /// Draw the picture (3×3 supersampled faces, then 1-px clutter lines).
    pub fn render(&self) -> RgbImage {
        let mut img = RgbImage::from_fn(self.width, self.height, |x, y| {
            let mut acc = 0u32;
            for sy in 0..3 {
                for sx in 0..3 {
                    let u = f64::from(x) + (f64::from(sx) + 0.5) / 3.0;
                    let v = f64::from(y) + (f64::from(sy) + 0.5) / 3.0;
                    acc += u32::from(self.grey_at(u, v));
                }
            }
            let g = ((acc + 4) / 9) as u8;
            Rgb([g, g, g])
        });
        for (s, g) in &self.lines {
            let c = Rgb([*g, *g, *g]);
            imageproc::drawing::draw_line_segment_mut(
                &mut img,
                (s[0] as f32, s[1] as f32),
                (s[2] as f32, s[3] as f32),
                c,
            );
        }
        img
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn faces_are_where_the_geometry_puts_them() {
        let s = Scene {
            width: 320,
            height: 240,
            vp: Pixel::new(160.0, 120.0),
            end_wall: [20.0, 30.0, 15.0, 10.0],
            greys: [10, 20, 30, 40, 50],
            doors: vec![],
            lines: vec![],
            blobs: vec![],
        };
        assert_eq!(s.grey_at(160.0, 120.0), 50); // end wall
        assert_eq!(s.grey_at(160.0, 230.0), 10); // straight down: floor
        assert_eq!(s.grey_at(160.0, 5.0), 20); // straight up: ceiling
        assert_eq!(s.grey_at(5.0, 120.0), 30); // left wall
        assert_eq!(s.grey_at(315.0, 120.0), 40); // right wall
        // Just either side of the left floor–wall edge (the ray through (−20, 10)): at u = 60,
        // 100 px left of the VP, the edge is 50 px below it.
        assert_eq!(s.grey_at(60.0, 169.0), 30);
        assert_eq!(s.grey_at(60.0, 171.0), 10);
        assert_eq!(s.median_point(), Pixel::new(165.0, 130.0));
    }

    #[test]
    fn doors_sit_on_their_wall_between_their_depths() {
        let mut s = Scene::random(320, 240, Pixel::new(160.0, 120.0), 0, &mut ChaCha8Rng::seed_from_u64(1));
        s.end_wall = [20.0, 20.0, 20.0, 20.0];
        s.blobs.clear();
        s.doors = vec![Door { left_wall: true, far: 2.0, near: 3.0, height: 0.75, grey: 1 }];
        // Depth 2.5 on the left wall is 50 px left of the VP; the floor edge there is 50 px
        // below it and the door top 0.75·(40·2.5) = 75 px above the floor.
        assert_eq!(s.grey_at(110.0, 165.0), 1);
        assert_eq!(s.grey_at(110.0, 97.0), 1);
        assert_ne!(s.grey_at(110.0, 85.0), 1);
        assert_ne!(s.grey_at(210.0, 165.0), 1); // not on the right wall
    }
}
