//! corridor-tvs: the traditional visual-servoing baseline (TVS) the paper compares its CNN with:
//! line segments (LSD) → the corridor's vanishing point x_v → the median line's angle θ_v → the
//! control law (paper eq. 1–4). It answers NIL where the features cannot be found, as the paper's
//! TVS does on noisy, occluded and unreliable (VP outside the frame) images.
//!
//! Stages, one file each: [`segments`] (LSD + orientation/length filters), [`vp`] (exhaustive
//! RANSAC, least-squares refinement, the choice of the corridor's VP among candidates),
//! [`median`] (the two floor–wall edges and the midpoint locus between them), [`overlay`]
//! (drawing the result). With the `test-support` feature, `scene` draws simple corridors with
//! known features (the fixture of the tests and of `corridor bench tvs`) and `bench` measures.
//!
//! Must never depend on: burn, plotters, clap, or the renderer (corridor-synth): the annotator
//! links this crate for its proposals.
//!
//! ```
//! # #[cfg(feature = "test-support")] {
//! use corridor_tvs::{TvsConfig, scene::Scene, tvs};
//! use rand::SeedableRng;
//! let s = Scene::random(320, 240, corridor_core::Pixel::new(170.0, 110.0), 0, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
//! let f = tvs(&s.render(), &TvsConfig::default()).expect("a clean corridor is answered");
//! assert!((f.vp.u - 170.0).abs() < 2.0 && (f.vp.v - 110.0).abs() < 2.0);
//! # }
//! ```

#[cfg(any(test, feature = "test-support"))]
pub mod bench;
pub mod manhattan;
pub mod median;
pub mod overlay;
#[cfg(any(test, feature = "test-support"))]
pub mod scene;
pub mod segments;
pub mod vp;

use corridor_core::camera::{ImageSize, Intrinsics, Pixel};
use corridor_core::control::{ControlError, LabelProfile, OmegaCw, label_pixels};
use image::RgbImage;
use serde::Serialize;
use std::fmt;

pub use overlay::draw_overlay;

/// Every knob of TVS. Defaults are chosen for real corridor photographs (any resolution: lengths
/// are relative to the image diagonal, detection runs at a fixed working width).
#[derive(Debug, Clone, PartialEq)]
pub struct TvsConfig {
    /// LSD runs on the image scaled to at most this width (and never above the article's 0.8
    /// scale): speed at any resolution, and a guard against sensor noise and JPEG blocks.
    pub detect_width: u32,
    /// Coarser retries (half, quarter `detect_width`) when a pass finds no corridor.
    pub coarse_levels: usize,
    /// Segments shorter than this fraction of the image diagonal are dropped.
    pub min_length_frac: f64,
    /// Segments within this many degrees of vertical are dropped (door frames, people, corners).
    pub vertical_reject_deg: f64,
    /// Segments within this many degrees of horizontal are dropped (lateral edges, the end wall).
    pub horizontal_reject_deg: f64,
    /// At most this many segments (the longest) vote.
    pub max_segments: usize,
    /// A segment supports a VP when its angle to the line from its midpoint to the VP is below this.
    pub inlier_deg: f64,
    /// VP hypotheses are all pairs of this many longest segments.
    pub hypothesis_segments: usize,
    /// Candidate VPs found by sequential RANSAC before the corridor's is chosen.
    pub max_candidates: usize,
    /// A VP needs this many distinct supporting lines …
    pub min_lines: usize,
    /// … and this much supporting length, as a fraction of the image diagonal.
    pub min_support_frac: f64,
    /// Where no pass finds a VP with `min_support_frac` (NIL, no consistent VP), the search is
    /// run again with this lower floor, and its answer kept only where the VP has
    /// `weak_min_lines` distinct lines spread over `weak_min_spread_deg` around it
    /// ([`analyse`]; calibrated, the same for the pixel search beside the frame,
    /// [`pixel_beside_the_frame`]). The 0.45 floor was set on clean drawn corridors; a dim, defocused
    /// photograph may show four short edges that all meet at its VP and still sum to less.
    pub weak_support_frac: f64,
    /// … this many distinct lines (one more than `min_lines`: three short lines meet by chance
    /// in a room corner or on a plant pot's rim; at three, a 640×480 wall-hall render got a VP
    /// 34° off and an unreliable eye-height render an answer 45° off) …
    pub weak_min_lines: usize,
    /// … around the VP over at least this angle (degrees; the smallest sector holding every
    /// inlier's direction from the VP): a corridor's edges come from two or more of its
    /// surfaces, while the stripes of one shirt or one locker front, parallel in 3-D and so
    /// concurrent, fill a narrow wedge (9° on the unreliable render it answered without this).
    pub weak_min_spread_deg: f64,
    /// The grey levels LSD sees are multiplied by this (clipped at 255; 1 on the first look).
    /// LSD's gradient threshold is fixed (2 / sin 22.5° ≈ 5.2 levels per pixel), so a gain
    /// lowers it in effect: a dim photograph's 10–15-level steps between wall and floor
    /// become edges it follows through the noise.
    pub grey_gain: f64,
    /// Where every pass found no VP (too few segments, or no consistent VP even at the weak
    /// floor), the passes again at this [`TvsConfig::grey_gain`] and the usual support floor,
    /// kept only where [`convincing`] ([`analyse`]). Applied to every image, a gain of 1.5 found
    /// more VPs but changed answered ones and answered unreliable renders (stop 33, README); as
    /// a retry of NILs only, with the usual floor, it answered 19 more reliable renders of 16
    /// proxy sets, all within 2°, and no unreliable one (stop 34; at the weak floor it answered
    /// 38, three of them 5–32° off and an unreliable render 30° off).
    pub dim_retry_gain: f64,
    /// Where the whole look (every retry above) still answers NIL with the VP not outside the
    /// frame, TVS again on the image's grey levels equalized tile by tile (CLAHE, OpenCV's
    /// clipLimit, on [`CLAHE_TILES`]² tiles of at least [`CLAHE_MIN_TILE_PX`]): a dim hall's
    /// floor–wall and ceiling edges, too faint for LSD at any gain, become edges. Equalizing
    /// also lifts a flat wall's noise, so the answer is kept only when it is full (a floor–wall
    /// pair, not partial) and four lines meet from over 20° around its VP ([`convincing`]):
    /// partial answers kept too answered two unreliable renders (a blank wall's noise at
    /// 320×240 among them). 0 turns it off. Stop 40, 18 proxy sets of 640×480 renders: 31
    /// more reliable renders answered uncalibrated (median 0.34° off, two 11° and 16°), 18
    /// calibrated (all within 2°), no answer changed; AUC@10 halls 0.844 / 0.870 → 0.850 /
    /// 0.885, streets 0.893 / 0.916 → 0.905 / 0.934 (uncalibrated / calibrated).
    pub clahe_retry_clip: f64,
    /// Width (fraction of the image height, around its middle row) of the horizon prior.
    pub horizon_sigma_frac: f64,
    /// Half-width in degrees of the ray cluster that forms one floor–wall edge.
    pub edge_cluster_deg: f64,
    /// The profile ω is computed with (the paper's by default).
    pub profile: LabelProfile,
    /// Camera intrinsics: when known, the corridor's VP comes from the calibrated Manhattan-world
    /// search ([`manhattan::search`]); without, from the pixel-domain search of [`vp`], with the
    /// uncalibrated Manhattan search ([`manhattan::search_uncalibrated`]) as its fallback and
    /// its self-calibration ([`TvsConfig::self_calibrate`]).
    pub intrinsics: Option<Intrinsics>,
    /// Answer `partial` (VP, ω from x_v with θ_v = 0) where the VP is found but the median line is
    /// not, instead of NIL.
    pub partial: bool,
    /// At most this many segments (the longest, any orientation) enter the Manhattan search.
    pub manhattan_segments: usize,
    /// First-direction hypotheses are all pairs of this many longest segments.
    pub manhattan_hypothesis_segments: usize,
    /// Sphere-angle tolerance (degrees) of the hypothesis stage's cheap score.
    pub manhattan_sphere_deg: f64,
    /// Hypotheses (best by the cheap score) scored exactly and refined.
    pub manhattan_keep: usize,
    /// The corridor's axis needs this much supporting length (fraction of the image diagonal).
    pub manhattan_min_support_frac: f64,
    /// The horizontal direction nearest the optical axis is the corridor's even without lines of
    /// its own when its VP is inside the image and within this many degrees of the optical axis
    /// (`manhattan::search`, step 5; 0 turns it off). Calibrated AUC@10 on 640×480 renders:
    /// realistic 0.920 → 0.925 and 0.948 → 0.960, eye height at 51° 0.904 → 0.908, wide halls
    /// 0.861 → 0.870, clutter 0.881 → 0.887, synth and wide unchanged; uncalibrated eye height
    /// 0.891 → 0.895 (a self-calibrated frame), the rest unchanged; no unreliable image newly
    /// answered. The same figures from 20° to 30°; at 35° and 45° unreliable renders yawed
    /// 55–58° at a 70° field of view got their lateral VP, inside the frame, as the corridor's.
    pub manhattan_implied_axis_deg: f64,
    /// Focal lengths (× image width) the uncalibrated Manhattan search tries.
    pub focal_grid: Vec<f64>,
    /// Without calibration, the Manhattan fallback's corridor VP needs this much supporting
    /// length (fraction of the image diagonal) — less than a pixel-domain
    /// VP's `min_support_frac` and `min_lines`, since two more directions orthogonal to it
    /// constrain it (realistic renders, uncalibrated AUC@10: 0.798 → 0.834 at 0.3; 0.2 gave
    /// 0.852 but answered one motion-blurred unreliable image of tests/tvs_synth.rs).
    pub estimated_min_support_frac: f64,
    /// … and this many distinct lines (2; the pixel-domain search's `min_lines` before).
    pub estimated_min_lines: usize,
    /// A pixel-domain VP without a median line is answered partial with support on one side
    /// only (all above, or all below) when this many distinct lines meet there; with fewer it
    /// needs both sides ([`corridor_like`]). At 4 (2026-12-17), realistic renders, uncalibrated
    /// AUC@10: 0.834 → 0.841 and 0.891 → 0.909, no unreliable image answered. At 3 (stop 33:
    /// the pixel search's own `min_lines`, so its side no longer matters), on 640×480 renders:
    /// realistic seed 77 0.909 → 0.921, streets 0.858 → 0.870, wide halls 0.811 → 0.814, the
    /// rest unchanged (synth, wide, clutter, eye height and the 320×240 noise sets
    /// byte-identical; realistic 2026 one partial answer 0.33° → 0.15° off); five more answers,
    /// 0.1–0.6° off; no unreliable image answered. The images it answers show one side of the
    /// corridor only: a street's kerb, skirting and wall foot below the horizon, or a hall's
    /// ceiling edges above it.
    pub partial_one_sided_lines: usize,
    /// Calibrated, where the Manhattan frame puts the VP inside the image but TVS has no answer
    /// for it (no floor–wall pair and the frame's gates for a partial answer not met), take the
    /// pixel-domain search's answer when its VP lies within 3 % of the diagonal of the frame's
    /// ([`pixel_beside_the_frame`]). Calibrated AUC@10 on 640×480 renders: realistic 0.914 →
    /// 0.920 and 0.942 → 0.948, eye-height at a 51° field of view 0.898 → 0.904, wide 0.973 →
    /// 0.981, synth and clutter unchanged; no unreliable image answered.
    pub calibrated_pixel_fallback: bool,
    /// Without intrinsics, where the pixel-domain search has no full answer, let the image
    /// calibrate itself: the uncalibrated Manhattan frame whose focal length two of its own
    /// finite orthogonal VPs imply ((v₁ − c)·(v₂ − c) = −f², within 2–4 % of the true f in the
    /// median on 640×480 renders) and whose vertical direction has lines of its own answers as
    /// the calibrated search would, where that ranks higher (full over partial, any over NIL).
    /// At the finest pass only. A frame fixed by two horizontal directions alone gave a blank
    /// wall yawed 54° its lateral VP (320×240 synth, mild blur and motion blur). Uncalibrated
    /// AUC@10 on 640×480 renders: realistic 0.841 → 0.871 (0.909 unchanged on the second
    /// seed), eye height at 51° 0.873 → 0.891, clutter 0.871 → 0.889, synth and wide unchanged;
    /// no unreliable image answered; TVS's speed on synth images unchanged (it runs only where
    /// there is no full answer: +8–12 % of the time on the realistic sets).
    pub self_calibrate: bool,
}

impl Default for TvsConfig {
    fn default() -> Self {
        TvsConfig {
            detect_width: 320,
            coarse_levels: 2,
            min_length_frac: 0.02,
            vertical_reject_deg: 10.0,
            horizontal_reject_deg: 8.0,
            max_segments: 200,
            inlier_deg: 2.0,
            hypothesis_segments: 40,
            max_candidates: 4,
            min_lines: 3,
            min_support_frac: 0.45,
            weak_support_frac: 0.25,
            weak_min_lines: 4,
            weak_min_spread_deg: 20.0,
            grey_gain: 1.0,
            dim_retry_gain: 1.5,
            clahe_retry_clip: 2.0,
            horizon_sigma_frac: 0.35,
            edge_cluster_deg: 2.0,
            profile: LabelProfile::paper(),
            intrinsics: None,
            partial: true,
            manhattan_segments: 150,
            manhattan_hypothesis_segments: 30,
            manhattan_sphere_deg: 1.5,
            manhattan_keep: 6,
            manhattan_min_support_frac: 0.15,
            manhattan_implied_axis_deg: 30.0,
            focal_grid: vec![0.6, 0.8, 1.05, 1.4],
            estimated_min_support_frac: 0.3,
            estimated_min_lines: 2,
            partial_one_sided_lines: 3,
            calibrated_pixel_fallback: true,
            self_calibrate: true,
        }
    }
}

/// The segments behind an answer, `[u1, v1, u2, v2]` in pixels, in the shape of an annotation's
/// `segments` (DESIGN §4) plus the other inliers of the VP (ceiling–wall edges, door tops …).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SupportSegments {
    /// The left floor–wall edge (possibly several collinear pieces). Empty when that edge was
    /// out of view and inferred from the ceiling–wall edges (see `median::infer_slope`).
    pub left: Vec<[f64; 4]>,
    /// The right floor–wall edge (empty when inferred, as for `left`).
    pub right: Vec<[f64; 4]>,
    /// Every other segment through the VP.
    pub other: Vec<[f64; 4]>,
}

/// How complete an answer is (`corridor tvs --json`'s `status`, DESIGN §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// VP and median line found: θ_v and ω from both.
    Ok,
    /// The VP is found, the median line is not (the reason says why): ω from x_v alone with
    /// θ_v = 0, the median line taken vertical through the VP.
    Partial(NilReason),
}

impl Status {
    /// `ok` or `partial` (the `status` of `corridor tvs --json`).
    pub fn key(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Partial(_) => "partial",
        }
    }

    pub fn is_partial(self) -> bool {
        matches!(self, Status::Partial(_))
    }
}

/// Where the corridor's VP came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VpSource {
    /// Pixel-domain voting over oblique segments ([`vp`]).
    Pixel,
    /// The Manhattan frame with the given intrinsics ([`manhattan::search`]).
    Calibrated,
    /// The Manhattan frame with an estimated focal length ([`manhattan::search_uncalibrated`]).
    EstimatedFocal,
}

/// What TVS measured on an image.
#[derive(Debug, Clone, PartialEq)]
pub struct TvsFeatures {
    /// The corridor's vanishing point (inside the frame).
    pub vp: Pixel,
    /// A second point of the median line, on the bottom row of the image (straight below the
    /// VP for a partial answer).
    pub median_point: Pixel,
    /// θ_v of the median line in the profile's units (paper units by default); 0 when partial.
    pub theta_v: f64,
    /// ω from the control law, clockwise-positive.
    pub omega: OmegaCw,
    pub segments: SupportSegments,
    /// `Ok`, or `Partial` with the reason the median line is missing.
    pub status: Status,
    pub vp_source: VpSource,
    /// The focal length (px) the Manhattan search used: given, or estimated without intrinsics.
    pub focal_px: Option<f64>,
}

/// Why TVS gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NilReason {
    /// Fewer oblique segments than a corridor needs.
    TooFewSegments,
    /// No point gathers enough distinct, long-enough segments.
    NoConsistentVp,
    /// The corridor's VP lies outside the frame (an unreliable image).
    VpOutsideFrame,
    /// No floor–wall edge on one side of the VP that is seen or can be inferred (or the pair
    /// gives no median line).
    NoFloorWallPair,
}

impl NilReason {
    /// A stable snake_case key (the `reason` of `corridor tvs --json`).
    pub fn key(self) -> &'static str {
        match self {
            NilReason::TooFewSegments => "too_few_segments",
            NilReason::NoConsistentVp => "no_consistent_vp",
            NilReason::VpOutsideFrame => "vp_outside_frame",
            NilReason::NoFloorWallPair => "no_floor_wall_pair",
        }
    }
}

impl fmt::Display for NilReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NilReason::TooFewSegments => "too few segments",
            NilReason::NoConsistentVp => "no consistent vanishing point",
            NilReason::VpOutsideFrame => "vanishing point outside the frame",
            NilReason::NoFloorWallPair => "no floor–wall edge pair",
        })
    }
}

/// TVS's NIL: no features on this image, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nil {
    pub reason: NilReason,
    /// The VP that was found, for `VpOutsideFrame` (an unreliable image: no ω, but the
    /// direction is known).
    pub vp: Option<Pixel>,
}

impl fmt::Display for Nil {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "NIL: {}", self.reason)
    }
}

impl std::error::Error for Nil {}

impl From<NilReason> for Nil {
    fn from(reason: NilReason) -> Self {
        Nil { reason, vp: None }
    }
}

/// Everything TVS saw on an image, for the overlay and for diagnosis.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Every LSD segment, `[u1, v1, u2, v2]`.
    pub detected: Vec<[f64; 4]>,
    /// The segments that passed the filters (the voters).
    pub kept: Vec<segments::Seg>,
    /// Candidate VPs.
    pub candidates: Vec<vp::Candidate>,
    /// The candidate chosen as the corridor's direction, refined over all segments.
    pub chosen: Option<vp::Candidate>,
    /// The Manhattan frame, where one was searched for (calibrated mode, or the uncalibrated
    /// fallback), over segments of every orientation.
    pub frame: Option<manhattan::Frame>,
    /// Where `chosen` came from.
    pub source: VpSource,
    pub result: Result<TvsFeatures, Nil>,
}

/// A pass that needs no coarser retry: a full answer, or a VP outside the frame.
fn settled(r: &Result<TvsFeatures, Nil>) -> bool {
    match r {
        Ok(f) => f.status == Status::Ok,
        Err(nil) => nil.reason == NilReason::VpOutsideFrame,
    }
}

/// Run TVS with all intermediate results kept.
///
/// If the working scale finds no full answer (too few segments, no consistent VP, no floor–wall
/// pair), it retries at half and then a quarter of `detect_width` (at most `coarse_levels`
/// retries): strong blur, motion blur and JPEG blocking break an oblique edge into pieces LSD
/// rejects at fine scale but follows whole at a coarser one. A VP found outside the frame is a
/// definite answer and is not retried (a coarser pass could only add clutter VPs inside). When
/// no pass gives a full answer, the finest partial one is returned.
///
/// Where every pass found no VP, two retries, each kept only for a pixel-domain answer whose VP
/// enough lines meet from enough directions ([`convincing`]): the passes again at the weaker
/// support floor [`TvsConfig::weak_support_frac`] (where they found no consistent VP), then at
/// the usual floor with the grey levels LSD sees raised by [`TvsConfig::dim_retry_gain`] (no
/// consistent VP, or too few segments). Last, a NIL whose VP is not outside the frame is
/// retried on the equalized grey levels ([`TvsConfig::clahe_retry_clip`]), a full answer
/// kept. Only NILs are retried, so no answer of the first look ever changes.
pub fn analyse(img: &RgbImage, cfg: &TvsConfig) -> Analysis {
    let a = analyse_look(img, cfg);
    match &a.result {
        Err(nil) if nil.reason != NilReason::VpOutsideFrame && cfg.clahe_retry_clip > 0.0 => {
            match equalized(img, cfg.clahe_retry_clip).map(|eq| analyse_look(&eq, cfg)) {
                Some(b)
                    if b.result.as_ref().is_ok_and(|f| f.status == Status::Ok)
                        && b.chosen.as_ref().is_some_and(|c| convincing(c, &b.kept, cfg)) =>
                {
                    b
                }
                _ => a,
            }
        }
        _ => a,
    }
}

/// [`TvsConfig::clahe_retry_clip`]'s grid: OpenCV's default 8 × 8, as models/synth's input.
pub const CLAHE_TILES: u32 = 8;
/// Smaller tiles are not equalized (as `corridor_trainer::contrast::MIN_TILE_PX`: sparse
/// histograms, JPEG blocks a third of a tile).
pub const CLAHE_MIN_TILE_PX: u32 = 24;

/// The image's Rec. 601 luma equalized by CLAHE, as a grey RGB image (whose luma, what LSD
/// sees, is the equalized luma: the weights sum to 1); `None` where its tiles would be under
/// [`CLAHE_MIN_TILE_PX`].
fn equalized(img: &RgbImage, clip: f64) -> Option<RgbImage> {
    let (w, h) = img.dimensions();
    if w.min(h) < CLAHE_MIN_TILE_PX * CLAHE_TILES {
        return None;
    }
    let luma = image::GrayImage::from_fn(w, h, |x, y| image::Luma([segments::luma_u8(img.get_pixel(x, y).0)]));
    let t = CLAHE_TILES as usize;
    let eq = clahe::clahe_u8_to_u8(t, t, clip as f32, &luma).ok()?;
    Some(RgbImage::from_fn(w, h, |x, y| {
        let v = eq.get_pixel(x, y)[0];
        image::Rgb([v, v, v])
    }))
}

/// [`analyse`] without the equalized retry: the first look and its retries.
fn analyse_look(img: &RgbImage, cfg: &TvsConfig) -> Analysis {
    // The first look's segments, which the weak floor's retry looks at again.
    let mut seen = Detections::new();
    let first = analyse_levels(img, cfg, &mut seen);
    let reason = match &first.result {
        Err(nil) if matches!(nil.reason, NilReason::NoConsistentVp | NilReason::TooFewSegments) => nil.reason,
        _ => return first,
    };
    let retry = |again: TvsConfig, seen: &mut Detections| {
        let a = analyse_levels(img, &again, seen);
        let kept = a.result.is_ok()
            && a.source == VpSource::Pixel
            && a.chosen.as_ref().is_some_and(|c| convincing(c, &a.kept, cfg));
        kept.then_some(a)
    };
    let weak = (reason == NilReason::NoConsistentVp && cfg.weak_support_frac < cfg.min_support_frac)
        .then(|| retry(TvsConfig { min_support_frac: cfg.weak_support_frac, ..cfg.clone() }, &mut seen))
        .flatten();
    // Other grey levels, other segments.
    let brighter = || {
        (cfg.dim_retry_gain > cfg.grey_gain)
            .then(|| retry(TvsConfig { grey_gain: cfg.dim_retry_gain, ..cfg.clone() }, &mut Detections::new()))
            .flatten()
    };
    weak.or_else(brighter).unwrap_or(first)
}

/// LSD's segments of one image at one grey gain, per working width (`detect_width`): a retry
/// that changes only what is done with the segments detects them once (LSD is nine tenths of
/// TVS's time).
type Detections = Vec<(u32, Vec<[f64; 4]>)>;

/// [`analyse`] at one support floor: the working scale, then the coarser retries. `seen` holds
/// the segments already detected at `cfg.grey_gain` and gains those detected here.
fn analyse_levels(img: &RgbImage, cfg: &TvsConfig, seen: &mut Detections) -> Analysis {
    let mut pass = |level_cfg: &TvsConfig| {
        let width = level_cfg.detect_width;
        let detected = match seen.iter().find(|(w, _)| *w == width) {
            Some((_, d)) => d.clone(),
            None => {
                let d = segments::detect(img, level_cfg);
                seen.push((width, d.clone()));
                d
            }
        };
        analyse_at(img, detected, level_cfg)
    };
    let mut first = pass(cfg);
    // Self-calibration at the finest pass only: a coarser one kept at its focal length moved a
    // clutter render's VP from a NIL inside the image to a partial answer at another point.
    let mut level_cfg = TvsConfig { self_calibrate: false, ..cfg.clone() };
    for _ in 0..cfg.coarse_levels {
        if settled(&first.result) {
            break;
        }
        level_cfg.detect_width /= 2;
        if level_cfg.detect_width < 64 {
            break;
        }
        let next = pass(&level_cfg);
        match &next.result {
            Ok(f) if f.status == Status::Ok => return next,
            // A partial answer beats a NIL of a finer pass.
            Ok(_) if first.result.is_err() => first = next,
            // A coarse pass that sees the VP outside the frame says so.
            Err(nil) if nil.reason == NilReason::VpOutsideFrame => first = next,
            _ => {}
        }
    }
    first
}

/// One pass of TVS on the segments LSD `detected` at `cfg.detect_width`.
fn analyse_at(img: &RgbImage, detected: Vec<[f64; 4]>, cfg: &TvsConfig) -> Analysis {
    let (w, h) = img.dimensions();
    let kept = segments::filter(&detected, w, h, cfg);
    let mut a = Analysis {
        detected,
        kept,
        candidates: Vec::new(),
        chosen: None,
        frame: None,
        source: VpSource::Pixel,
        result: Err(NilReason::TooFewSegments.into()),
    };
    // The uncalibrated frame, searched at most once: for the fallback and the self-calibration.
    let uncalibrated =
        |detected: &[[f64; 4]]| manhattan::search_uncalibrated(&segments::filter_any(detected, w, h, cfg), w, h, cfg);
    let mut own: Option<Option<manhattan::Frame>> = None;
    if let Some(k) = &cfg.intrinsics {
        a.frame = manhattan::search(&segments::filter_any(&a.detected, w, h, cfg), k, ImageSize::new(w, h), cfg);
        if let Some(framed) = from_the_frame(&a, VpSource::Calibrated, w, h, cfg) {
            return framed;
        }
        // A calibrated frame that holds no corridor direction leaves the VP to the pixel-domain
        // search.
        pixel_search(&mut a, w, h, cfg);
    } else {
        pixel_search(&mut a, w, h, cfg);
        if a.chosen.is_none() {
            // No pixel-domain VP: the Manhattan frame with an estimated focal length may still
            // fix one from fewer lines (its three directions constrain each other).
            a.frame = own.get_or_insert_with(|| uncalibrated(&a.detected)).clone();
            // An estimated focal length makes the frame's orthogonality a weaker constraint
            // than a calibrated one: the corridor's VP still needs lines and support of its
            // own, if less than a pixel-domain candidate (`estimated_min_*`).
            let min_support = cfg.estimated_min_support_frac * f64::from(w).hypot(f64::from(h));
            if let Some(c) =
                frame_candidate(&a, h, cfg).filter(|c| c.lines >= cfg.estimated_min_lines && c.support >= min_support)
            {
                a.source = VpSource::EstimatedFocal;
                a.candidates.push(c.clone());
                a.chosen = Some(c);
            }
        }
    }
    if a.chosen.is_some() || a.kept.len() >= cfg.min_lines.max(3) {
        a.result = features(&a, ImageSize::new(w, h), cfg);
    }
    // Without intrinsics and without a full answer, the frame the image calibrates itself with
    // (`self_calibrate`), where its answer ranks higher: full over partial, any over NIL.
    let rank = |r: &Result<TvsFeatures, Nil>| match r {
        Ok(f) if f.status == Status::Ok => 2,
        Ok(_) => 1,
        Err(_) => 0,
    };
    if cfg.intrinsics.is_none()
        && cfg.self_calibrate
        && rank(&a.result) < 2
        && let Some(fr) = own.get_or_insert_with(|| uncalibrated(&a.detected)).clone()
        && fr.focal_implied
        && fr.inliers[fr.vertical].len() >= 2
        && let Some(framed) =
            from_the_frame(&Analysis { frame: Some(fr), ..a.clone() }, VpSource::EstimatedFocal, w, h, cfg)
        && rank(&framed.result) > rank(&a.result)
    {
        return framed;
    }
    a
}

/// The answer of the Manhattan frame in `a.frame` (found with the given intrinsics, or with a
/// focal length the frame's own orthogonal VPs implied): its corridor direction as the chosen
/// VP, and, where a calibrated frame has no answer, the pixel-domain search's beside it
/// ([`TvsConfig::calibrated_pixel_fallback`]; a self-calibrated frame is only ever weighed
/// against this pass's own pixel-domain answer, which that would repeat). `None` when the frame
/// has no corridor direction.
fn from_the_frame(a: &Analysis, source: VpSource, w: u32, h: u32, cfg: &TvsConfig) -> Option<Analysis> {
    let c = frame_candidate(a, h, cfg)?;
    let mut f = Analysis { source, candidates: vec![c.clone()], chosen: Some(c), ..a.clone() };
    f.result = features(&f, ImageSize::new(w, h), cfg);
    if source == VpSource::Calibrated
        && cfg.calibrated_pixel_fallback
        && let Some(p) = pixel_beside_the_frame(&f, w, h, cfg)
    {
        return Some(p);
    }
    Some(f)
}

/// The pixel-domain VP search over `a.kept`: its candidates and the corridor's among them. A
/// corridor needs two floor–wall edges and a third line to fix the VP, so fewer segments leave
/// both empty.
fn pixel_search(a: &mut Analysis, w: u32, h: u32, cfg: &TvsConfig) {
    if a.kept.len() >= cfg.min_lines.max(3) {
        a.candidates = vp::candidates(&a.kept, w, h, cfg);
        a.chosen = vp::choose(&a.kept, &a.candidates, h, cfg);
    }
}

/// Where the calibrated frame put the VP inside the image but answered NIL (no floor–wall pair,
/// and its partial-answer gates not met), the pixel-domain search's answer, if it has one whose VP
/// agrees with the frame's within 3 % of the diagonal ([`TvsConfig::calibrated_pixel_fallback`]).
/// The pixel search's own gates for a partial answer ([`corridor_like`]: lines above and below
/// the VP, or four on one side) pass where the frame's (the lateral direction's support) do
/// not. Never where the frame's VP is outside the image: that is an unreliable image, and the
/// pixel search answered one such (a clutter point inside the frame) when it was asked there.
/// Where the pixel search finds no VP over `min_support_frac`, its search at
/// `weak_support_frac` is taken under the same agreement, if [`convincing`] (stop 34: calibrated
/// AUC@10 eye height 0.908 → 0.914, streets 0.904 → 0.916; eight more answers on 20 proxy sets,
/// all within 1.7°, no unreliable image answered).
fn pixel_beside_the_frame(a: &Analysis, w: u32, h: u32, cfg: &TvsConfig) -> Option<Analysis> {
    if a.result.as_ref().err()?.reason == NilReason::VpOutsideFrame {
        return None;
    }
    let framed = a.chosen.as_ref()?.pixel()?;
    let near = 0.03 * f64::from(w).hypot(f64::from(h));
    let beside = |floor_cfg: &TvsConfig| -> Option<Analysis> {
        let mut p =
            Analysis { frame: None, source: VpSource::Pixel, candidates: Vec::new(), chosen: None, ..a.clone() };
        pixel_search(&mut p, w, h, floor_cfg);
        p.chosen.as_ref()?;
        p.result = features(&p, ImageSize::new(w, h), cfg);
        let vp = p.result.as_ref().ok()?.vp;
        ((vp.u - framed.u).hypot(vp.v - framed.v) <= near).then_some(p)
    };
    beside(cfg).or_else(|| {
        if cfg.weak_support_frac >= cfg.min_support_frac {
            return None;
        }
        // None over the support floor: the weak floor's, if convincing — the frame's VP
        // already vouches for the place, the lines for the pixel search's own.
        beside(&TvsConfig { min_support_frac: cfg.weak_support_frac, ..cfg.clone() })
            .filter(|p| p.chosen.as_ref().is_some_and(|c| convincing(c, &p.kept, cfg)))
    })
}

/// Whether a VP the weak support floor found has the lines to be believed: at least
/// [`TvsConfig::weak_min_lines`] distinct ones, from over [`TvsConfig::weak_min_spread_deg`]
/// around it.
fn convincing(c: &vp::Candidate, kept: &[segments::Seg], cfg: &TvsConfig) -> bool {
    c.lines >= cfg.weak_min_lines
        && c.pixel().is_some_and(|p| vp::spread_deg(kept, &c.inliers, p) >= cfg.weak_min_spread_deg)
}

/// The corridor direction of `a.frame` as a pixel-domain candidate over the oblique segments
/// (the floor–wall search works on those), `None` without one.
fn frame_candidate(a: &Analysis, height: u32, cfg: &TvsConfig) -> Option<vp::Candidate> {
    let fr = a.frame.as_ref()?;
    let mut hv = fr.image(fr.corridor?);
    if hv[2].abs() > 0.0 {
        hv = [hv[0] / hv[2], hv[1] / hv[2], 1.0];
    }
    Some(vp::candidate_at(&a.kept, hv, height, cfg))
}

fn features(a: &Analysis, size: ImageSize, cfg: &TvsConfig) -> Result<TvsFeatures, Nil> {
    let chosen = a.chosen.as_ref().ok_or(NilReason::NoConsistentVp)?;
    let vp0 = chosen.pixel().ok_or(NilReason::VpOutsideFrame)?;
    if !size.contains(vp0) {
        return Err(Nil { reason: NilReason::VpOutsideFrame, vp: Some(vp0) });
    }
    let focal_px = a.frame.as_ref().filter(|_| a.source != VpSource::Pixel).map(|f| f.k.fx);
    let full = || -> Result<TvsFeatures, NilReason> {
        let pair =
            median::floor_wall_pair(vp0, &a.kept, &chosen.inliers, size, cfg).ok_or(NilReason::NoFloorWallPair)?;
        let (vp, median_point) = median::median(&a.kept, &pair, size.height).map_err(|_| NilReason::NoFloorWallPair)?;
        let (f, omega) = label_pixels(vp, median_point, size, None, &cfg.profile).map_err(|e| match e {
            ControlError::VpOutsideFrame { .. } => NilReason::VpOutsideFrame,
            ControlError::Geometry(_) => NilReason::NoFloorWallPair,
            _ => NilReason::NoConsistentVp,
        })?;
        let ends = |idx: &[usize]| idx.iter().map(|&i| a.kept[i].ends).collect::<Vec<_>>();
        Ok(TvsFeatures {
            vp,
            median_point,
            theta_v: f.theta_v,
            omega,
            segments: SupportSegments { left: ends(&pair.left), right: ends(&pair.right), other: ends(&pair.other) },
            status: Status::Ok,
            vp_source: a.source,
            focal_px,
        })
    };
    match full() {
        Ok(f) => Ok(f),
        // A partial answer rests on the VP alone, so the VP must look like a corridor's.
        Err(reason)
            if cfg.partial && reason != NilReason::VpOutsideFrame && corridor_like(chosen, vp0, size, a, cfg) =>
        {
            // The VP without a median line: θ_v = 0 (the line vertical through the VP), ω from
            // x_v alone (DESIGN §6).
            let median_point = Pixel::new(vp0.u, f64::from(size.height));
            let (f, omega) =
                label_pixels(vp0, median_point, size, None, &cfg.profile).map_err(|_| Nil { reason, vp: Some(vp0) })?;
            Ok(TvsFeatures {
                vp: vp0,
                median_point,
                theta_v: f.theta_v,
                omega,
                segments: SupportSegments {
                    other: chosen.inliers.iter().map(|&i| a.kept[i].ends).collect(),
                    ..SupportSegments::default()
                },
                status: Status::Partial(reason),
                vp_source: a.source,
                focal_px,
            })
        }
        Err(reason) => Err(Nil { reason, vp: Some(vp0) }),
    }
}

/// Whether a VP without a median line may still be answered (partial): it must look like a
/// corridor's. From the pixel-domain search: enough distinct lines, some above it (ceiling–wall
/// edges) and some below (floor side) — a spurious point inside an unreliable image's frame
/// rarely has both — or, one-sided, `partial_one_sided_lines` of them. From the Manhattan
/// search (calibrated, or at a focal length the frame's own VPs imply) the direction is already
/// one of three mutually orthogonal ones fitted over every segment, so two distinct oblique
/// lines through it suffice — a corridor seen from eye height often shows only its floor
/// edges, or only its ceiling's (on realistic renders 11 of 12 such NILs had the VP within
/// 1.3°) — provided it is not the *lateral* direction of a corridor yawed past 45°, whose own VP
/// is outside the frame (an unreliable image) while ceiling-tile seams and side openings
/// converge on the lateral one from the side: the corridor's direction must carry at least the
/// other horizontal direction's line support, and lie off the frame's border band
/// ([`PARTIAL_BORDER_SHARE`]).
fn corridor_like(c: &vp::Candidate, vp: Pixel, size: ImageSize, a: &Analysis, cfg: &TvsConfig) -> bool {
    let pixel = c.lines >= cfg.min_lines
        && ((c.above > 0.0 && c.below > 0.0)
            || (a.source == VpSource::Pixel && c.lines >= cfg.partial_one_sided_lines));
    let dominant = a.frame.as_ref().is_some_and(|f| {
        f.corridor
            .is_some_and(|ci| (0..3).filter(|&j| j != ci && j != f.vertical).all(|j| f.support[ci] >= f.support[j]))
    });
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let (mu, mv) = (PARTIAL_BORDER_SHARE * w, PARTIAL_BORDER_SHARE * h);
    // With an estimated focal length only where the frame's own orthogonal VPs implied it: at a
    // guess from the grid, orthogonality constrains little (a corridor yawed 55°, guessed at
    // twice its focal length, gave its lateral direction as partial).
    let trusted = match a.source {
        VpSource::Calibrated => true,
        VpSource::EstimatedFocal => a.frame.as_ref().is_some_and(|f| f.focal_implied),
        VpSource::Pixel => false,
    };
    let framed = trusted && dominant && c.lines >= 2 && (mu..=w - mu).contains(&vp.u) && (mv..=h - mv).contains(&vp.v);
    pixel || framed
}

/// The border band (share of the width or height) where a Manhattan-frame VP with one-sided
/// support is not answered partially ([`corridor_like`]).
const PARTIAL_BORDER_SHARE: f64 = 0.03;

/// The TVS features of an image, or NIL with the reason.
pub fn tvs(img: &RgbImage, cfg: &TvsConfig) -> Result<TvsFeatures, Nil> {
    analyse(img, cfg).result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{self, Scene};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn run(s: &Scene) -> Result<TvsFeatures, Nil> {
        tvs(&s.render(), &TvsConfig::default())
    }

    #[test]
    fn clean_corridors_give_the_drawn_vp_and_median_line() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut errs = Vec::new();
        for i in 0..12 {
            let vp = Pixel::new(rng.random_range(60.0..260.0), rng.random_range(80.0..150.0));
            let s = Scene::random(320, 240, vp, 4, &mut rng);
            let f = run(&s).unwrap_or_else(|e| panic!("scene {i}: {e}"));
            let err = (f.vp.u - vp.u).hypot(f.vp.v - vp.v);
            errs.push(err);
            // θ_v: compare with the drawn median line through the same features.
            let (truth, w) =
                label_pixels(vp, s.median_point(), ImageSize::new(320, 240), None, &LabelProfile::paper()).unwrap();
            assert!((f.theta_v - truth.theta_v).abs() < 0.05, "scene {i}: θ {} vs {}", f.theta_v, truth.theta_v);
            assert!((f.omega.0 - w.0).abs() < 0.1 + 0.05 * w.0.abs(), "scene {i}: ω {:?} vs {w:?}", f.omega);
            assert!(!f.segments.left.is_empty() && !f.segments.right.is_empty());
        }
        errs.sort_by(f64::total_cmp);
        assert!(errs[errs.len() / 2] < 1.0, "median VP error {errs:?}");
        assert!(errs[errs.len() - 1] < 3.0, "worst VP error {errs:?}");
    }

    /// The issue's acceptance figures on 200 drawn corridors (160 reliable, 40 with the VP
    /// outside the frame), until `corridor synth` provides the real test set.
    #[test]
    fn two_hundred_drawn_corridors_meet_the_acceptance_figures() {
        let mut rng = ChaCha8Rng::seed_from_u64(2019);
        let (mut errs, mut answered, mut nil_out, mut reasons) = (Vec::new(), 0, 0, Vec::new());
        for i in 0..200 {
            let reliable = i % 5 != 0;
            // Reliable: VP at least 4 % of the width from the sides (as `synth` draws them).
            // Nearest the sides, the end wall's corner on that side can leave the frame and
            // with it that side's floor–wall edge: no median line to find, NIL (no pair).
            let vp = if reliable {
                Pixel::new(rng.random_range(13.0..307.0), rng.random_range(60.0..180.0))
            } else {
                let off = rng.random_range(30.0..300.0);
                Pixel::new(if rng.random_bool(0.5) { -off } else { 320.0 + off }, rng.random_range(60.0..180.0))
            };
            let s = Scene::random(320, 240, vp, 6, &mut rng);
            match (reliable, run(&s)) {
                (true, Ok(f)) => {
                    answered += 1;
                    errs.push((f.vp.u - vp.u).hypot(f.vp.v - vp.v));
                }
                (true, Err(e)) => reasons.push((i, vp, e.reason)),
                (false, Err(_)) => nil_out += 1,
                (false, Ok(f)) => {
                    eprintln!("unreliable {i} answered: {:?} {:?} at {:?}", f.status, f.vp_source, f.vp);
                    reasons.push((i, f.vp, NilReason::VpOutsideFrame))
                }
            }
        }
        errs.sort_by(f64::total_cmp);
        let median = errs[errs.len() / 2];
        eprintln!("median VP error {median:.3} px, answered {answered}/160, NIL {nil_out}/40; misses {reasons:?}");
        assert!(median <= 2.0, "median VP error {median}");
        assert!(answered >= 144, "answered {answered}/160");
        assert!(nil_out >= 38, "NIL {nil_out}/40");
    }

    /// The four noises of DESIGN §7 at their strongest settings, through the augment crate's
    /// operators: Gaussian σ = 0.003·W and 0.009·W, motion blur over 0.035·W px, JPEG quality 8.
    fn noisy(img: &RgbImage, kind: usize, angle: f64) -> RgbImage {
        use corridor_augment::NoiseParams;
        let w = f64::from(img.width());
        let params = match kind {
            0 => NoiseParams::GaussianMild { sigma_px: 0.003 * w },
            1 => NoiseParams::GaussianStrong { sigma_px: 0.009 * w },
            2 => NoiseParams::Motion { length_px: 0.035 * w, angle_deg: angle.to_degrees() },
            _ => NoiseParams::Jpeg { quality: 8 },
        };
        params.apply(img).unwrap()
    }

    #[test]
    fn noisy_corridors_are_still_answered() {
        let names = ["mild gaussian", "strong gaussian", "motion blur", "jpeg q8"];
        let mut report = Vec::new();
        for (kind, name) in names.iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(77);
            let (mut errs, mut answered, mut nil_out, mut misses) = (Vec::new(), 0, 0, Vec::new());
            for i in 0..50 {
                let reliable = i % 5 != 0;
                let vp = if reliable {
                    Pixel::new(rng.random_range(13.0..307.0), rng.random_range(60.0..180.0))
                } else {
                    let off = rng.random_range(30.0..300.0);
                    Pixel::new(if rng.random_bool(0.5) { -off } else { 320.0 + off }, rng.random_range(60.0..180.0))
                };
                let s = Scene::random(320, 240, vp, 6, &mut rng);
                let img = noisy(&s.render(), kind, rng.random_range(0.0..std::f64::consts::PI));
                match (reliable, tvs(&img, &TvsConfig::default())) {
                    (true, Ok(f)) => {
                        answered += 1;
                        errs.push((f.vp.u - vp.u).hypot(f.vp.v - vp.v));
                    }
                    (false, Err(_)) => nil_out += 1,
                    (true, Err(e)) => misses.push((vp.u.round(), e.reason.key())),
                    _ => {}
                }
            }
            eprintln!("{name}: missed (VP u, reason) {misses:?}");
            errs.sort_by(f64::total_cmp);
            let median = errs.get(errs.len() / 2).copied().unwrap_or(f64::INFINITY);
            report.push(format!("{name}: median {median:.2} px, answered {answered}/40, NIL {nil_out}/10"));
            assert!(median <= 2.0 && answered >= 32 && nil_out >= 9, "{report:?}");
        }
        eprintln!("{report:#?}");
    }

    #[test]
    fn a_vp_outside_the_frame_is_nil() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut reasons = Vec::new();
        for vp in [Pixel::new(-60.0, 110.0), Pixel::new(380.0, 130.0), Pixel::new(-30.0, 100.0)] {
            let mut s = Scene::random(320, 240, vp, 4, &mut rng);
            s.end_wall = [20.0, 20.0, 25.0, 20.0];
            // Doors on both walls, 4–5.5 end-wall distances in (80–110 px from the VP), so the
            // visible wall has more than its two edges.
            let d = scene::Door { left_wall: true, far: 4.0, near: 5.5, height: 0.7, grey: 250 };
            s.doors = vec![d.clone(), scene::Door { left_wall: false, ..d }];
            reasons.push(run(&s).map(|f| f.vp).unwrap_err().reason);
        }
        // Where enough of the one visible wall shows, the reason is the VP's position; where
        // too little shows, TVS finds no VP at all — NIL either way.
        assert!(reasons.contains(&NilReason::VpOutsideFrame), "{reasons:?}");
        assert!(
            reasons.iter().all(|r| matches!(r, NilReason::VpOutsideFrame | NilReason::NoConsistentVp)),
            "{reasons:?}"
        );
    }

    #[test]
    fn a_hidden_floor_edge_is_inferred_and_a_hidden_wall_is_partial() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut s = Scene::random(320, 240, Pixel::new(290.0, 115.0), 0, &mut rng);
        s.doors.retain(|d| d.left_wall);
        // VP near the right side, the right floor–wall edge leaving the frame after ~40 px, and
        // the right wall painted like the floor so even that piece vanishes; its ceiling–wall
        // edge and the left wall's two edges give the missing one (median.rs, infer_slope).
        s.end_wall = [20.0, 8.0, 30.0, 12.0];
        s.greys[3] = s.greys[0];
        let f = run(&s).expect("inferred right edge");
        assert!(f.segments.right.is_empty() && !f.segments.left.is_empty());
        let (truth, _) =
            label_pixels(s.vp, s.median_point(), ImageSize::new(320, 240), None, &LabelProfile::paper()).unwrap();
        assert!((f.theta_v - truth.theta_v).abs() < 0.05, "θ {} vs {}", f.theta_v, truth.theta_v);
        // The ceiling painted like them too: the right wall has no edge at all, no median line.
        // The VP is still found: a partial answer, θ_v = 0 and ω from x_v alone (DESIGN §6) …
        s.greys[1] = s.greys[0];
        let p = run(&s).expect("a partial answer");
        assert_eq!(p.status, Status::Partial(NilReason::NoFloorWallPair));
        assert!((p.vp.u - s.vp.u).hypot(p.vp.v - s.vp.v) < 2.0, "{:?}", p.vp);
        assert_eq!(p.theta_v, 0.0);
        assert_eq!(p.median_point, Pixel::new(p.vp.u, 240.0));
        // ω of the law with θ_v = 0, w = l = 0: ω = λ·x_v/(1 + x_v²) (DESIGN §2), x_v in paper units.
        let x_v = (p.vp.u * 224.0 / 320.0 - 112.0) / 5675.0;
        assert!((p.omega.0 - 100.0 * x_v / (1.0 + x_v * x_v)).abs() < 1e-9, "{:?} vs x_v {x_v}", p.omega);
        // … and NIL where partial answers are turned off (the paper's TVS).
        let strict = TvsConfig { partial: false, ..TvsConfig::default() };
        assert_eq!(tvs(&s.render(), &strict).unwrap_err().reason, NilReason::NoFloorWallPair);
    }

    /// A 320×240 grey picture with dark wedges around `p` between radii 25 and 55 px, each
    /// `[from, to]` in degrees (image convention, v down): every wedge side is a 30-px edge on a
    /// ray through `p`, ending before it, and nothing else in the picture is straight.
    fn wedges(p: Pixel, wedges: &[[f64; 2]]) -> RgbImage {
        wedges_of(p, wedges, 55.0, [60, 170])
    }

    /// [`wedges`] out to radius `r1`, wedge and background greys `[dark, light]`.
    fn wedges_of(p: Pixel, wedges: &[[f64; 2]], r1: f64, greys: [u8; 2]) -> RgbImage {
        RgbImage::from_fn(320, 240, |x, y| {
            let (du, dv) = (f64::from(x) + 0.5 - p.u, f64::from(y) + 0.5 - p.v);
            let (r, a) = (du.hypot(dv), dv.atan2(du).to_degrees());
            let dark = (25.0..=r1).contains(&r) && wedges.iter().any(|w| (w[0]..=w[1]).contains(&a));
            let g = if dark { greys[0] } else { greys[1] };
            image::Rgb([g, g, g])
        })
    }

    #[test]
    fn four_short_edges_from_around_a_vp_pass_the_weak_floor_and_one_wedge_of_them_does_not() {
        let p = Pixel::new(150.0, 110.0);
        let cfg = TvsConfig::default();
        // Worked by hand: four 30-px edges sum to at most 120 px (less after the inlier weights),
        // under the 0.45 floor (0.45 × 400 px = 180) and the uncalibrated Manhattan fallback's
        // (0.3 × 400 = 120), and over the weak one (0.25 × 400 = 100).
        let floor = |frac: f64| frac * 400.0;
        assert!(4.0 * 30.0 < floor(cfg.min_support_frac) && 4.0 * 30.0 > floor(cfg.weak_support_frac));
        // Two wedges below the VP, right (20–35°) and left (145–160°): edges over 140° around it.
        let around = wedges(p, &[[20.0, 35.0], [145.0, 160.0]]);
        let f = tvs(&around, &cfg).expect("four lines from around the VP");
        assert!((f.vp.u - p.u).hypot(f.vp.v - p.v) < 2.0, "{:?}", f.vp);
        let strong = TvsConfig { weak_support_frac: cfg.min_support_frac, ..cfg.clone() };
        assert_eq!(tvs(&around, &strong).unwrap_err().reason, NilReason::NoConsistentVp);
        // The same four edges within 16° (145–151° and 155–161°): one object's stripes, not a
        // corridor's surfaces — NIL.
        let wedge = wedges(p, &[[145.0, 151.0], [155.0, 161.0]]);
        assert_eq!(tvs(&wedge, &cfg).unwrap_err().reason, NilReason::NoConsistentVp);
        // The spread is what refuses it: without it, the wedge's point is answered.
        let any_spread = TvsConfig { weak_min_spread_deg: 0.0, ..cfg.clone() };
        let f = tvs(&wedge, &any_spread).expect("the wedge's point without the spread gate");
        assert!((f.vp.u - p.u).hypot(f.vp.v - p.v) < 3.0, "{:?}", f.vp);
    }

    #[test]
    fn a_dim_picture_is_looked_at_again_brighter_and_an_answered_one_is_not() {
        let p = Pixel::new(150.0, 110.0);
        let cfg = TvsConfig { clahe_retry_clip: 0.0, ..TvsConfig::default() };
        let once = TvsConfig { dim_retry_gain: 1.0, ..cfg.clone() };
        // Four 65-px edges below the VP, from over 140° around it (support up to 260 px, over the
        // 180-px floor), but each an 8-level step (32 against 40), under what LSD follows;
        // at 1.5× the step is 12 levels. (Probed at steps of 1–6 and 8 levels against 40: the
        // first look finds none of them, the retry the 8-level one only.)
        let dim = wedges_of(p, &[[20.0, 35.0], [145.0, 160.0]], 90.0, [32, 40]);
        assert_eq!(tvs(&dim, &once).unwrap_err().reason, NilReason::TooFewSegments);
        let f = tvs(&dim, &cfg).expect("the brighter look finds the four edges");
        assert!((f.vp.u - p.u).hypot(f.vp.v - p.v) < 2.0, "{:?}", f.vp);
        // The same edges at full contrast are answered on the first look, the retry never runs.
        let bright = wedges_of(p, &[[20.0, 35.0], [145.0, 160.0]], 90.0, [60, 170]);
        assert_eq!(tvs(&bright, &cfg).unwrap(), tvs(&bright, &once).unwrap());
    }

    #[test]
    fn a_dark_low_contrast_hall_is_answered_on_its_equalized_grey_levels() {
        let (on, off) = (TvsConfig::default(), TvsConfig { clahe_retry_clip: 0.0, ..TvsConfig::default() });
        let vp = Pixel::new(170.0, 110.0);
        let (mut nil_off, mut gained) = (0, 0);
        for seed in 0..10 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let img = Scene::random(320, 240, vp, 2, &mut rng).render();
            // The drawn corridor's greys squeezed into 20–45 (a tenth of their range, as a dark
            // hall's exposure leaves them) with a fixed ±2-level texture (sensor noise): every
            // edge a step of at most 25 levels, most a few. (Probed at a 17th, 10th, 7th and 5th
            // of the range: the brighter look answers 0, 1, 7 and 9 of these ten, with the
            // equalized look 0, 5, 9 and 10; every answer within 2.7 px of the VP.)
            let dark = RgbImage::from_fn(320, 240, |x, y| {
                let noise = f64::from((x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 5) - 2.0;
                let v = (20.0 + 0.1 * f64::from(img.get_pixel(x, y)[0]) + noise).round() as u8;
                image::Rgb([v, v, v])
            });
            match (tvs(&dark, &off), tvs(&dark, &on)) {
                // An answer without the retry is never changed by it.
                (Ok(a), b) => assert_eq!(Ok(a), b, "seed {seed}"),
                (Err(_), Ok(f)) => {
                    (nil_off, gained) = (nil_off + 1, gained + 1);
                    assert_eq!(f.status, Status::Ok, "seed {seed}: only full answers are kept");
                    assert!((f.vp.u - vp.u).hypot(f.vp.v - vp.v) < 1.5, "seed {seed}: {:?}", f.vp);
                }
                (Err(_), Err(_)) => nil_off += 1,
            }
            // The full-contrast picture is answered on the first look: the retry never runs.
            assert_eq!(tvs(&img, &on).unwrap(), tvs(&img, &off).unwrap(), "seed {seed}");
        }
        assert_eq!((nil_off, gained), (9, 4));
    }

    #[test]
    fn a_blank_image_has_too_few_segments() {
        let img = RgbImage::from_pixel(320, 240, image::Rgb([128, 128, 128]));
        assert_eq!(tvs(&img, &TvsConfig::default()).unwrap_err().reason, NilReason::TooFewSegments);
    }

    #[test]
    fn nil_displays_its_reason() {
        assert_eq!(Nil::from(NilReason::VpOutsideFrame).to_string(), "NIL: vanishing point outside the frame");
        assert_eq!(NilReason::NoFloorWallPair.key(), "no_floor_wall_pair");
    }
}
