//! The `realistic` look (issue 14): domain randomization that covers what real corridor photos
//! show and the classic box corridor lacks — glossy floors mirroring walls and lights, glass walls
//! and windows onto a bright outside, lockers, cabinets, benches, plants, bins, notice boards,
//! side openings and junctions, open doors, pillars, stairs, textured people at many distances,
//! exposed ceilings with pipes and ducts, strip and spot lights of mixed colour temperatures,
//! over-exposed windows that bloom, and the camera's own marks (auto exposure, white balance,
//! vignetting, barrel distortion, defocus, sensor noise).
//!
//! The geometry that defines the ground truth is unchanged: the corridor is still the box
//! x ∈ [−w/2, w/2], y ∈ [0, h], z ∈ [0, L] (openings are holes in its walls, objects stand inside
//! it), so the vanishing point is the image of (0, 0, 1) and the median line the image of the floor's
//! centre line, both through the lens ([`crate::lens`]).
//!
//! - [`domain`]: the chances and ranges each element is drawn with (recorded in synth.json) and
//!   the look families for held-out-look tests;
//! - [`sample`]: draw a scene;
//! - [`shade`]: trace and shade one ray;
//! - [`post`]: render an image and put it through the camera.

pub mod domain;
pub mod post;
pub mod props;
pub mod sample;
pub mod shade;

use crate::lens::Lens;
use crate::texture::Rgb;
pub use domain::{Domain, Family};
pub use props::{Mat, Prop, Props, Shape};

/// Floor patterns.
#[derive(Debug, Clone, PartialEq)]
pub enum FloorPattern {
    Tiles {
        size_m: f64,
        grout_m: f64,
        jitter: f32,
    },
    Checker {
        size_m: f64,
    },
    Carpet {
        fleck: f32,
        blotch: f32,
    },
    /// Polished concrete / screed: large soft mottling.
    Concrete {
        mottle: f32,
    },
    /// Fine speckles of the second colour.
    Terrazzo {
        speck: f32,
    },
    /// Wood or vinyl planks along the corridor.
    Planks {
        width_m: f64,
        length_m: f64,
    },
    /// Sheet vinyl, faint mottling (hospital and school corridors).
    Lino {
        mottle: f32,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    pub pattern: FloorPattern,
    pub base: Rgb,
    pub alt: Rgb,
    /// Mirror reflectance at grazing incidence (Schlick's F at 90°), 0 = matte.
    pub gloss: f32,
    /// Reflectance at normal incidence, as a share of `gloss`.
    pub f0: f32,
    /// Reflections fade over this distance from the floor, m (rough floors: short).
    pub blur_m: f64,
    /// Widening of the reflected ray's texture filter per metre (blurred reflections).
    pub roughness: f64,
    /// Guide lines along the corridor: (x centre, half width, colour).
    pub guides: Vec<(f64, f64, Rgb)>,
}

/// Wall surface patterns.
#[derive(Debug, Clone, PartialEq)]
pub enum WallPattern {
    Paint,
    /// Painted concrete blocks in running bond.
    Blocks {
        w_m: f64,
        h_m: f64,
        mortar: Rgb,
    },
    /// Vertical panels (wood, laminate) with seams.
    Panels {
        w_m: f64,
        seam: Rgb,
    },
    /// Square wall tiles.
    Tiles {
        size_m: f64,
        grout: Rgb,
    },
}

/// Something on or in a wall between z0 and z1.
#[derive(Debug, Clone, PartialEq)]
pub enum FeatureKind {
    /// A closed door, optionally with a glass vision panel showing the dark room behind.
    Door { y1: f64, panel: Rgb, frame: Rgb, handle_at_z1: bool, vision: bool },
    /// A poster: a light margin around three colour bands.
    Poster { y0: f64, y1: f64, colours: [Rgb; 3] },
    /// A notice board: frame, cork and pinned sheets of paper.
    Board { y0: f64, y1: f64, frame: Rgb, cork: Rgb, seed: u64 },
    /// Glass onto the outside between y0 and y1, with mullions every `mullion_m`.
    Window { y0: f64, y1: f64, mullion_m: f64, frame: Rgb },
    /// A hole up to `y1`: a side corridor, a room behind an open door, stairs.
    Opening { y1: f64, side: Side },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    pub z0: f64,
    pub z1: f64,
    pub kind: FeatureKind,
}

/// The space seen through an opening: a box behind the wall.
#[derive(Debug, Clone, PartialEq)]
pub struct Side {
    pub kind: SideKind,
    /// How far it reaches behind the wall, m.
    pub depth_m: f64,
    /// Its extent along the corridor (contains the opening's).
    pub z0: f64,
    pub z1: f64,
    pub height_m: f64,
    pub floor: Rgb,
    pub wall: Rgb,
    pub ceiling: Rgb,
    /// Brightness of its lighting relative to the corridor's.
    pub light: f32,
    /// An open door leaf against the near side (z0 when `.1`), colour.
    pub leaf: Option<(Rgb, bool)>,
    /// A bright window in the far wall.
    pub far_window: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SideKind {
    Room,
    Corridor,
    /// A flight of `steps` steps going up away from the corridor.
    Stairs {
        rise_m: f64,
        run_m: f64,
        steps: u32,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub pattern: WallPattern,
    pub base: Rgb,
    /// Two-tone paint: below this height the second colour.
    pub lower: Option<(f64, Rgb)>,
    pub skirting_m: f64,
    pub skirting: Rgb,
    /// Sorted by z0, not overlapping.
    pub features: Vec<Feature>,
    /// Share of the wall's length that is glass (daylight from this side).
    pub glass_share: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub enum CeilingPattern {
    /// Suspended tiles with seams.
    Tiles {
        size_m: f64,
        seam: Rgb,
    },
    Plain,
    /// Exposed slab: dark, with beams across, ducts and pipes (props).
    Exposed {
        beam_m: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Ceiling {
    pub pattern: CeilingPattern,
    pub base: Rgb,
}

#[derive(Debug, Clone, PartialEq)]
pub enum LightShape {
    /// Rectangular panels.
    Panel { half_along_m: f64, half_across_m: f64 },
    /// Long narrow tubes.
    Strip { half_along_m: f64, half_across_m: f64 },
    /// Round downlights.
    Spot { radius_m: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Lights {
    pub shape: LightShape,
    /// x of each row.
    pub rows: Vec<f64>,
    pub z0: f64,
    pub spacing_m: f64,
    pub count: u32,
    /// Emitted colour (HDR, > 1) of most lights and of the others.
    pub emit: Rgb,
    pub emit_alt: Rgb,
    /// Share of lights with `emit_alt` (mixed colour temperatures).
    pub mixed: f32,
    /// Irradiance scale on surfaces.
    pub power: f32,
    /// Hanging this far below the ceiling (drawn as emissive objects) instead of flush.
    pub drop_m: f64,
    /// Share of lights that are off.
    pub off: f32,
    /// Which lights are off and which have the other colour (hashed per light).
    pub seed: u64,
    /// Emitted colour of light k of row r at `k · rows + r`, `None` when it is off (filled by
    /// [`Lights::indexed`] from the fields above).
    pub table: Vec<Option<Rgb>>,
}

impl Lights {
    /// Fill `table`: which lights are off and each one's colour, hashed from `seed`.
    pub fn indexed(mut self) -> Lights {
        let rows = self.rows.len();
        self.table = (0..self.count as usize * rows)
            .map(|i| {
                let (k, r) = ((i / rows) as i64, (i % rows) as i64);
                let off = self.off > 0.0 && crate::texture::hash01(self.seed, k, r) < self.off;
                let alt = self.mixed > 0.0 && crate::texture::hash01(self.seed ^ 0xC0105, k, r) < self.mixed;
                (!off).then_some(if alt { self.emit_alt } else { self.emit })
            })
            .collect();
        self
    }

    /// Colour of light k of row r, `None` when it is off.
    pub fn light(&self, k: u32, r: usize) -> Option<Rgb> {
        self.table.get(k as usize * self.rows.len() + r).copied().flatten()
    }
}

/// What closes the far end.
#[derive(Debug, Clone, PartialEq)]
pub enum End {
    Plain,
    Window {
        half_width_m: f64,
        y0: f64,
        y1: f64,
    },
    Door {
        half_width_m: f64,
        y1: f64,
        panel: Rgb,
    },
    /// The whole end is glass onto the outside (with mullions).
    Glass {
        mullion_m: f64,
    },
}

/// The bright world behind windows and glass walls (a function of direction only).
#[derive(Debug, Clone, PartialEq)]
pub struct Outside {
    pub sky: Rgb,
    pub horizon: Rgb,
    pub ground: Rgb,
    /// HDR multiplier (over-exposed windows: > 1 after exposure).
    pub brightness: f32,
    pub seed: u64,
}

/// The camera's own marks, applied after rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub lens: Lens,
    /// Exposure relative to auto exposure, stops.
    pub exposure_ev: f32,
    /// Auto exposure brings the mean to this (0..1 display scale).
    pub target: f32,
    /// White-balance gains per channel.
    pub tint: Rgb,
    pub saturation: f32,
    /// Display gamma applied after the highlight shoulder (contrast).
    pub gamma: f32,
    pub vignette: f32,
    /// Read noise σ and shot-noise scale (σ = read + shot·√level), in 8-bit levels.
    pub read_sigma: f32,
    pub shot: f32,
    /// Share of the noise that differs between channels (chroma noise).
    pub chroma: f32,
    /// Gaussian defocus σ, px.
    pub defocus_px: f32,
    /// Bloom strength and radius (σ, px).
    pub bloom: f32,
    pub bloom_px: f32,
    pub noise_seed: u64,
}

/// A street's building fronts: above a ground storey, a grid of windows, a row per storey
/// and one per bay. Painted on the wall plane, so every window edge along the street runs
/// exactly to the street's VP (the facade lines a photo of a street is full of).
#[derive(Debug, Clone, PartialEq)]
pub struct Street {
    pub ground_m: f64,
    pub storey_m: f64,
    pub bay_m: f64,
    /// Window width and height, shares of the bay and of the storey.
    pub window_w: f64,
    pub window_h: f64,
    /// The glass (dark, some of the sky in it) and the window frames.
    pub glass: Rgb,
    pub frame: Rgb,
    pub seed: u64,
}

/// Everything about a realistic corridor beyond its box.
#[derive(Debug, Clone, PartialEq)]
pub struct RealLook {
    pub floor: Floor,
    /// Left (x = −w/2) and right wall.
    pub walls: [Wall; 2],
    pub ceiling: Ceiling,
    pub lights: Lights,
    pub end: End,
    pub end_wall: Rgb,
    pub start_wall: Rgb,
    pub outside: Outside,
    pub props: Props,
    /// Coloured ambient light (daylight from the sky in a street).
    pub ambient: Rgb,
    /// A street (`Domain::open_sky`): no ceiling, the sky above, building fronts for walls.
    pub street: Option<Street>,
    pub cam: Camera,
    pub seed: u64,
}

impl RealLook {
    /// Untextured, evenly lit surfaces of three colours seen by an ideal camera (no exposure
    /// control, noise, bloom, defocus or vignetting) through `lens`: for tests that find edges
    /// in pixels.
    pub fn plain(floor: Rgb, wall: Rgb, ceiling: Rgb, lens: Lens) -> RealLook {
        let wall = Wall {
            pattern: WallPattern::Paint,
            base: wall,
            lower: None,
            skirting_m: 0.0,
            skirting: wall,
            features: vec![],
            glass_share: 0.0,
        };
        RealLook {
            floor: Floor {
                pattern: FloorPattern::Lino { mottle: 0.0 },
                base: floor,
                alt: floor,
                gloss: 0.0,
                f0: 0.0,
                blur_m: 1.0,
                roughness: 0.0,
                guides: vec![],
            },
            walls: [wall.clone(), wall],
            ceiling: Ceiling { pattern: CeilingPattern::Plain, base: ceiling },
            lights: Lights {
                shape: LightShape::Spot { radius_m: 0.1 },
                rows: vec![],
                z0: 0.0,
                spacing_m: 1.0,
                count: 0,
                emit: [1.0; 3],
                emit_alt: [1.0; 3],
                mixed: 0.0,
                power: 0.0,
                drop_m: 0.0,
                off: 0.0,
                seed: 0,
                table: vec![],
            },
            end: End::Plain,
            end_wall: ceiling,
            start_wall: ceiling,
            outside: Outside { sky: [1.0; 3], horizon: [1.0; 3], ground: [0.5; 3], brightness: 1.0, seed: 0 },
            props: Props::default(),
            ambient: [1.0; 3],
            street: None,
            cam: Camera {
                lens,
                exposure_ev: 0.0,
                target: 0.0,
                tint: [1.0; 3],
                saturation: 1.0,
                gamma: 1.0,
                vignette: 0.0,
                read_sigma: 0.0,
                shot: 0.0,
                chroma: 0.0,
                defocus_px: 0.0,
                bloom: 0.0,
                bloom_px: 1.0,
                noise_seed: 0,
            },
            seed: 0,
        }
    }
}

#[cfg(test)]
mod tests;
