//! The chances and ranges of every element of the realistic look: one documented struct,
//! recorded in synth.json under `domain`, each field settable from the command line with
//! `--set NAME=VALUE` (a chance, or a range as `LOW,HIGH`).
//!
//! [`Family`] splits every categorical choice (floor, wall and ceiling patterns, light shapes,
//! palettes, which kinds of clutter) into two disjoint halves, so a model trained on family `a`
//! can be tested on family `b`, a look it has never seen (the held-out-looks proxy of issue 14.5).

use serde::{Deserialize, Serialize};

/// Which half of each categorical choice a run draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    #[default]
    All,
    A,
    B,
}

impl Family {
    /// Whether option `i` (of a list of choices) belongs to this family: `a` takes the even
    /// ones, `b` the odd ones.
    pub fn allows(self, i: usize) -> bool {
        match self {
            Family::All => true,
            Family::A => i.is_multiple_of(2),
            Family::B => !i.is_multiple_of(2),
        }
    }

    /// The options of `list` this family may draw.
    pub fn filter<T: Copy>(self, list: &[T]) -> Vec<T> {
        list.iter().enumerate().filter(|(i, _)| self.allows(*i)).map(|(_, x)| *x).collect()
    }
}

/// Chances (0..1) that an element appears in an image and ranges its sizes are drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Domain {
    pub family: Family,
    /// Corridor length, m.
    pub length_m: [f64; 2],
    /// Lateral offset as a share of the free half-width (1 = anywhere across the width).
    pub lateral_share: f64,
    /// Camera distance from the start wall, m.
    pub cam_z_m: [f64; 2],
    /// Chance that the corridor ends close ahead, and how far ahead its end wall then stands, m.
    /// Photos often show an end wall, door or window a few metres away, and every `corridor
    /// drive` run ends 2 m short of one; without these the nearest end wall was 15 m away and
    /// the CNN's error grew fourfold in the last 10 m (models/synth/README.md).
    pub end_near: f64,
    pub end_ahead_m: [f64; 2],
    /// Chance of a wide hall instead of a corridor of the `--corridor-width` / `--corridor-height`
    /// ranges (a concourse, an atrium, a station or mall walkway: held-out 640×480 renders of
    /// 8–14 m halls scored R² 0.63 and 90 % of turn directions with a model that had seen
    /// corridors up to 6 m only, against 0.90 and 100 % on corridors), and its width and height,
    /// m. 0 by default, so that a seed draws the corridors it drew before; models/synth's
    /// recipe sets it.
    pub wide_hall: f64,
    pub wide_hall_width_m: [f64; 2],
    pub wide_hall_height_m: [f64; 2],
    /// Chance of a street between buildings instead: no ceiling, the sky above and daylight
    /// from it (brighter on the ground than on the facades), the walls building fronts with a
    /// window per bay and storey (`Street`), the street this wide, m, the fronts this high, m.
    /// The held-out photos of issue 15 are urban as well as indoor, and TVS had been measured
    /// on corridors and halls only. 0 by default (a seed draws what it drew before).
    pub open_sky: f64,
    pub open_sky_width_m: [f64; 2],
    pub open_sky_height_m: [f64; 2],
    /// Polished floor mirroring walls and lights, and its grazing reflectance.
    pub glossy_floor: f64,
    pub gloss: [f64; 2],
    /// One wall mostly glass onto a bright outside (a glass walkway).
    pub glass_wall: f64,
    /// Windows along a wall.
    pub windows: f64,
    /// Brightness of the outside (HDR; over-exposed well above 1).
    pub outside_brightness: [f64; 2],
    pub lockers: f64,
    pub cabinets: f64,
    pub benches: f64,
    pub plants: f64,
    pub bins: f64,
    pub notice_boards: f64,
    pub posters: f64,
    /// Side openings: junctions, side corridors.
    pub openings: f64,
    /// Doors standing open onto rooms.
    pub open_doors: f64,
    pub pillars: f64,
    /// A staircase going up through a side opening.
    pub stairs: f64,
    pub handrails: f64,
    /// Chance of people, and how many at most (1..=max), 1.2–45 m ahead.
    pub people: f64,
    pub people_max: u32,
    /// Exposed ceiling with beams, ducts and pipes (else tiles or plaster).
    pub exposed_ceiling: f64,
    /// Light shapes: strips and spots (else panels).
    pub strip_lights: f64,
    pub spot_lights: f64,
    /// Two colour temperatures among the lights.
    pub mixed_temperature: f64,
    /// Colour temperature of the lights, K.
    pub light_kelvin: [f64; 2],
    /// Share of lights switched off.
    pub lights_off: [f64; 2],
    /// Camera: exposure offset from auto exposure, stops.
    pub exposure_ev: [f64; 2],
    /// White balance error: log2 of the red and blue gains.
    pub white_balance: [f64; 2],
    pub vignette: [f64; 2],
    /// Barrel distortion (division-model k, ≤ 0) and the chance an image has any.
    pub distortion: f64,
    pub distortion_k: [f64; 2],
    /// Defocus σ as a share of the image width.
    pub defocus: [f64; 2],
    /// Sensor read noise σ and shot-noise scale, 8-bit levels.
    pub read_noise: [f64; 2],
    pub shot_noise: [f64; 2],
    /// Bloom strength (glow around over-exposed areas).
    pub bloom: [f64; 2],
}

impl Default for Domain {
    fn default() -> Self {
        Domain {
            family: Family::All,
            length_m: [25.0, 110.0],
            lateral_share: 1.0,
            cam_z_m: [1.0, 10.0],
            end_near: 0.3,
            end_ahead_m: [2.5, 20.0],
            wide_hall: 0.0,
            wide_hall_width_m: [7.0, 14.0],
            wide_hall_height_m: [3.5, 8.0],
            open_sky: 0.0,
            open_sky_width_m: [8.0, 20.0],
            open_sky_height_m: [8.0, 25.0],
            glossy_floor: 0.55,
            gloss: [0.25, 0.9],
            glass_wall: 0.15,
            windows: 0.25,
            outside_brightness: [1.5, 6.0],
            lockers: 0.25,
            cabinets: 0.15,
            benches: 0.2,
            plants: 0.2,
            bins: 0.25,
            notice_boards: 0.35,
            posters: 0.45,
            openings: 0.45,
            open_doors: 0.35,
            pillars: 0.2,
            stairs: 0.1,
            handrails: 0.12,
            people: 0.5,
            people_max: 8,
            exposed_ceiling: 0.2,
            strip_lights: 0.3,
            spot_lights: 0.2,
            mixed_temperature: 0.3,
            light_kelvin: [2700.0, 6500.0],
            lights_off: [0.0, 0.25],
            exposure_ev: [-0.8, 0.6],
            white_balance: [-0.25, 0.25],
            vignette: [0.0, 0.5],
            distortion: 0.5,
            distortion_k: [-0.09, -0.005],
            defocus: [0.0, 0.0035],
            read_noise: [0.3, 3.0],
            shot_noise: [0.0, 0.6],
            bloom: [0.05, 0.6],
        }
    }
}

impl Domain {
    /// Set one field from `NAME=VALUE` (a number, `LOW,HIGH`, or a family name).
    pub fn set(&mut self, assignment: &str) -> Result<(), String> {
        let (name, value) =
            assignment.split_once('=').ok_or_else(|| format!("--set {assignment}: expected NAME=VALUE"))?;
        let mut doc = serde_json::to_value(&*self).map_err(|e| e.to_string())?;
        let map = doc.as_object_mut().ok_or("domain is not an object")?;
        let old = map.get(name).ok_or_else(|| {
            let names: Vec<&str> = map.keys().map(|k| k.as_str()).collect();
            format!("--set {name}: unknown element; one of {}", names.join(", "))
        })?;
        let new: serde_json::Value = if old.is_array() {
            let parts: Vec<&str> = value.split(',').collect();
            let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.trim().parse::<f64>()).collect();
            match nums {
                Ok(v) if v.len() == 2 => serde_json::json!(v),
                _ => return Err(format!("--set {name}={value}: expected LOW,HIGH")),
            }
        } else if old.is_string() {
            serde_json::Value::String(value.to_string())
        } else {
            let x: f64 = value.parse().map_err(|_| format!("--set {name}={value}: expected a number"))?;
            if old.is_u64() { serde_json::json!(x as u64) } else { serde_json::json!(x) }
        };
        map.insert(name.to_string(), new);
        let next: Domain = serde_json::from_value(doc).map_err(|e| format!("--set {name}={value}: {e}"))?;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Chances in [0, 1], ranges finite and ordered, physical limits kept.
    pub fn validate(&self) -> Result<(), String> {
        let chances = [
            ("end_near", self.end_near),
            ("wide_hall", self.wide_hall),
            ("open_sky", self.open_sky),
            ("glossy_floor", self.glossy_floor),
            ("glass_wall", self.glass_wall),
            ("windows", self.windows),
            ("lockers", self.lockers),
            ("cabinets", self.cabinets),
            ("benches", self.benches),
            ("plants", self.plants),
            ("bins", self.bins),
            ("notice_boards", self.notice_boards),
            ("posters", self.posters),
            ("openings", self.openings),
            ("open_doors", self.open_doors),
            ("pillars", self.pillars),
            ("stairs", self.stairs),
            ("handrails", self.handrails),
            ("people", self.people),
            ("exposed_ceiling", self.exposed_ceiling),
            ("strip_lights", self.strip_lights),
            ("spot_lights", self.spot_lights),
            ("mixed_temperature", self.mixed_temperature),
            ("distortion", self.distortion),
            ("lateral_share", self.lateral_share),
        ];
        for (name, p) in chances {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("domain {name} = {p}: must be in [0, 1]"));
            }
        }
        if self.strip_lights + self.spot_lights > 1.0 {
            return Err("domain strip_lights + spot_lights must be at most 1".into());
        }
        let ranges = [
            ("length_m", self.length_m, 8.0, 1000.0),
            ("cam_z_m", self.cam_z_m, 0.3, 100.0),
            ("end_ahead_m", self.end_ahead_m, 2.0, 1000.0),
            ("wide_hall_width_m", self.wide_hall_width_m, 1.0, 60.0),
            ("wide_hall_height_m", self.wide_hall_height_m, 2.0, 30.0),
            ("open_sky_width_m", self.open_sky_width_m, 1.0, 60.0),
            ("open_sky_height_m", self.open_sky_height_m, 2.0, 100.0),
            ("gloss", self.gloss, 0.0, 1.0),
            ("outside_brightness", self.outside_brightness, 0.0, 100.0),
            ("light_kelvin", self.light_kelvin, 1500.0, 12000.0),
            ("lights_off", self.lights_off, 0.0, 1.0),
            ("exposure_ev", self.exposure_ev, -4.0, 4.0),
            ("white_balance", self.white_balance, -2.0, 2.0),
            ("vignette", self.vignette, 0.0, 1.0),
            ("distortion_k", self.distortion_k, -0.3, 0.0),
            ("defocus", self.defocus, 0.0, 0.05),
            ("read_noise", self.read_noise, 0.0, 50.0),
            ("shot_noise", self.shot_noise, 0.0, 10.0),
            ("bloom", self.bloom, 0.0, 4.0),
        ];
        for (name, [lo, hi], min, max) in ranges {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                return Err(format!("domain {name} {lo},{hi}: need {min} <= LOW <= HIGH <= {max}"));
            }
        }
        if self.cam_z_m[1] + 2.0 > self.length_m[0] {
            return Err("domain cam_z_m: the camera must stay 2 m short of the shortest corridor's end".into());
        }
        if self.people_max > 40 {
            return Err(format!("domain people_max = {}: at most 40", self.people_max));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_changes_one_field_and_names_bad_input() {
        let mut d = Domain::default();
        d.set("glossy_floor=0").unwrap();
        assert_eq!(d.glossy_floor, 0.0);
        d.set("distortion_k=-0.05,-0.01").unwrap();
        assert_eq!(d.distortion_k, [-0.05, -0.01]);
        d.set("people_max=3").unwrap();
        assert_eq!(d.people_max, 3);
        d.set("family=b").unwrap();
        assert_eq!(d.family, Family::B);
        let rest =
            Domain { glossy_floor: 0.0, distortion_k: [-0.05, -0.01], people_max: 3, family: Family::B, ..d.clone() };
        assert_eq!(d, rest);
        assert!(d.set("glosy_floor=1").unwrap_err().contains("unknown element"));
        assert!(d.set("lockers=1.5").unwrap_err().contains("[0, 1]"));
        assert!(d.set("gloss=0.5").unwrap_err().contains("LOW,HIGH"));
        assert!(d.set("bloom=2,1").unwrap_err().contains("bloom 2,1"));
        assert!(d.set("family=c").is_err());
        assert!(d.set("lockers").unwrap_err().contains("NAME=VALUE"));
    }

    #[test]
    fn families_split_every_list_into_disjoint_halves() {
        let list = [10, 11, 12, 13, 14];
        assert_eq!(Family::A.filter(&list), vec![10, 12, 14]);
        assert_eq!(Family::B.filter(&list), vec![11, 13]);
        assert_eq!(Family::All.filter(&list), list.to_vec());
    }
}
