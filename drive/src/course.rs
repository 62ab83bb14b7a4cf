//! The corridor and starting pose of each run, drawn from a stream seeded by (seed, run).

use super::chair::ChairState;
use corridor_synth::texture::{random_colour, sample_look};
use corridor_synth::{Occluder, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Ranges the runs are drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct CourseRanges {
    pub width_m: (f64, f64),
    pub height_m: (f64, f64),
    pub length_m: (f64, f64),
    /// Largest |starting heading| to the corridor axis, degrees (90 = facing a wall).
    pub max_start_heading_deg: f64,
    /// The axle starts within this share of the free half-width from the centre line.
    pub start_offset_share: f64,
    /// Starting distance from the start wall, m.
    pub start_z_m: f64,
    /// People standing along the walls (visual occluders; the chair does not collide with them).
    pub max_people: u32,
}

impl Default for CourseRanges {
    fn default() -> Self {
        CourseRanges {
            width_m: (1.8, 3.0),
            height_m: (2.4, 3.0),
            length_m: (15.0, 25.0),
            max_start_heading_deg: 60.0,
            start_offset_share: 0.6,
            start_z_m: 1.5,
            max_people: 2,
        }
    }
}

/// Stream for run `run`: independent of every other run and of the processing order.
pub fn run_rng(seed: u64, run: u32) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&0xD21E_u64.to_le_bytes());
    key[16..20].copy_from_slice(&run.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// Draw run `run`'s corridor and the chair's start.
pub fn sample_course(seed: u64, run: u32, r: &CourseRanges, chair_half_width_m: f64) -> (Scene, ChairState) {
    let mut rng = run_rng(seed, run);
    let width_m = rng.random_range(r.width_m.0..=r.width_m.1);
    let height_m = rng.random_range(r.height_m.0..=r.height_m.1);
    let length_m = rng.random_range(r.length_m.0..=r.length_m.1);
    let look = sample_look(&mut rng, width_m, height_m, length_m);
    let mut occluders = Vec::new();
    for _ in 0..rng.random_range(0..=r.max_people) {
        // Against a wall, leaving the middle free.
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let (w, d) = (rng.random_range(0.4..=0.5), rng.random_range(0.25..=0.35));
        let x_out = width_m / 2.0 - 0.02;
        let (x0, x1) = if side > 0.0 { (x_out - w, x_out) } else { (-x_out, -x_out + w) };
        let z0 = rng.random_range(r.start_z_m + 4.0..=(length_m - 1.0).max(r.start_z_m + 4.5));
        occluders.push(Occluder {
            x0,
            x1,
            z0,
            z1: z0 + d,
            height_m: rng.random_range(1.55..=1.9),
            shirt: random_colour(&mut rng, 0.15, 0.85),
            trousers: random_colour(&mut rng, 0.08, 0.35),
            skin: [0.7, 0.55, 0.45],
        });
    }
    let free = (width_m / 2.0 - chair_half_width_m).max(0.0) * r.start_offset_share;
    let x_m = rng.random_range(-free..=free);
    let mag = rng.random_range(0.0..=r.max_start_heading_deg.to_radians());
    let heading_rad = if rng.random_bool(0.5) { mag } else { -mag };
    (Scene { width_m, height_m, length_m, look, occluders }, ChairState { x_m, z_m: r.start_z_m, heading_rad })
}
