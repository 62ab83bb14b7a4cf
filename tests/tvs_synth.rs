//! Issue 7's acceptance figures for TVS on `corridor synth` images (320×240, clean, then each of
//! the four noises of the augment crate at DESIGN §7's ranges).
//!
//! Generated in the test through the library (synth's `item`, augment's `NoiseParams`), so it
//! needs no files. Clean: median VP error ≤ 2 px, ≥ 90 % of reliable images answered, ≥ 95 % of
//! unreliable images NIL. Noisy sets: the same figures are printed (`--nocapture`); the test
//! holds them to looser floors that catch a collapse of robustness, not the clean targets.

use corridor_augment::{NoiseConfig, NoiseParams};
use corridor_core::{ImageSize, Pixel};
use corridor_schema::{Intrinsics, Noise};
use corridor_synth::{Item, SynthParams, item, unreliable_indices};
use corridor_tvs::{TvsConfig, tvs};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The seed this test picks for `corridor synth`.
const SEED: u64 = 2026;

/// Every item of `p` rendered (in parallel, kept in order) and mapped by `f(index, reliable,
/// item)`: what each test below measures per image.
fn per_render<T: Send>(p: &SynthParams, f: impl Fn(u32, bool, &Item) -> T + Sync) -> Vec<T> {
    let unreliable = unreliable_indices(p);
    (0..p.count)
        .into_par_iter()
        .map(|i| {
            let reliable = !unreliable.contains(&i);
            f(i, reliable, &item(p, i, reliable).expect("synth item"))
        })
        .collect()
}

struct Figures {
    median_err_px: f64,
    answered: usize,
    reliable: usize,
    nil: usize,
    unreliable: usize,
}

impl std::fmt::Display for Figures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "median VP error {:.2} px, answered {}/{} ({:.1} %), unreliable NIL {}/{} ({:.1} %)",
            self.median_err_px,
            self.answered,
            self.reliable,
            100.0 * self.answered as f64 / self.reliable as f64,
            self.nil,
            self.unreliable,
            100.0 * self.nil as f64 / self.unreliable as f64
        )
    }
}

fn figures(outcomes: &[(bool, Option<f64>)]) -> Figures {
    let mut errs: Vec<f64> = outcomes.iter().filter(|o| o.0).filter_map(|o| o.1).collect();
    errs.sort_by(f64::total_cmp);
    Figures {
        median_err_px: errs.get(errs.len() / 2).copied().unwrap_or(f64::INFINITY),
        answered: errs.len(),
        reliable: outcomes.iter().filter(|o| o.0).count(),
        nil: outcomes.iter().filter(|o| !o.0 && o.1.is_none()).count(),
        unreliable: outcomes.iter().filter(|o| !o.0).count(),
    }
}

/// The angle in degrees between the rays K⁻¹(u, v, 1) of a found and the true VP, as lines
/// (sign-free): the error AUC@10 counts (tvs/scripts/vp_auc.py).
fn angle_deg(k: &Intrinsics, found: Pixel, truth: Pixel) -> f64 {
    let ray = |p: Pixel| {
        let (x, y) = ((p.u - k.cx) / k.fx, (p.v - k.cy) / k.fy);
        let n = (x * x + y * y + 1.0).sqrt();
        [x / n, y / n, 1.0 / n]
    };
    let (a, b) = (ray(found), ray(truth));
    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs().min(1.0).acos().to_degrees()
}

/// Per image of a with/without comparison: (reliable, error with the new setting, error with the
/// old one), None = NIL.
type Outcome = (bool, Option<f64>, Option<f64>);

/// The reliable images each setting answers, the new answers' errors, the answers lost, and how
/// many images were reliable and unreliable.
struct Compared {
    reliable: usize,
    unreliable: usize,
    now: usize,
    before: usize,
    gained: Vec<f64>,
    lost: usize,
}

fn compare(per_image: &[Outcome]) -> Compared {
    let answered = |pick: fn(&Outcome) -> Option<f64>| per_image.iter().filter(|o| o.0).filter_map(pick).count();
    Compared {
        reliable: per_image.iter().filter(|o| o.0).count(),
        unreliable: per_image.iter().filter(|o| !o.0).count(),
        now: answered(|o| o.1),
        before: answered(|o| o.2),
        gained: per_image.iter().filter(|o| o.0 && o.2.is_none()).filter_map(|o| o.1).collect(),
        lost: per_image.iter().filter(|o| o.0 && o.2.is_some() && o.1.is_none()).count(),
    }
}

/// Per render of `p`: (reliable, VP error in degrees with the config `now` gives for the
/// render's true intrinsics, with the one `before` gives), None = NIL.
fn degrees_now_and_before(
    p: &SynthParams,
    now: impl Fn(Intrinsics) -> TvsConfig + Sync,
    before: impl Fn(Intrinsics) -> TvsConfig + Sync,
) -> Vec<Outcome> {
    per_render(p, |_, reliable, it| {
        let k = it.truth.intrinsics;
        let err = |cfg: TvsConfig| tvs(&it.image, &cfg).ok().map(|f| angle_deg(&k, f.vp, it.truth.vp));
        (reliable, err(now(k)), err(before(k)))
    })
}

/// TVS without its last retry, the equalized look (`clahe_retry_clip`), which answers some of
/// the NILs an earlier setting's with/without comparison is about: those compare the setting
/// alone, as it was added.
fn before_equalizing() -> TvsConfig {
    TvsConfig { clahe_retry_clip: 0.0, ..TvsConfig::default() }
}

/// What a with/without comparison demands of the unreliable images.
#[derive(Clone, Copy)]
enum Unreliable {
    /// Every one NIL with the setting and without it.
    AllNil,
    /// None answered with the setting that was NIL without it.
    NoneNewlyAnswered,
}

/// A setting's with/without comparison (`what`, printed with the renders it ran on, and the
/// setting without it): more reliable images answered, none lost, each new answer within
/// `within_deg` of the true VP, and the unreliable images as `rule` asks.
fn assert_only_gains(what: &str, without: &str, per_image: &[Outcome], within_deg: f64, rule: Unreliable) {
    let Compared { reliable, unreliable, now, before, gained, lost } = compare(per_image);
    let (label, answered) = match rule {
        Unreliable::AllNil => {
            ("answered", per_image.iter().filter(|o| !o.0 && (o.1.is_some() || o.2.is_some())).count())
        }
        Unreliable::NoneNewlyAnswered => {
            ("newly answered", per_image.iter().filter(|o| !o.0 && o.1.is_some() && o.2.is_none()).count())
        }
    };
    let summary = format!(
        "answered {now} ({without} {before}) of {reliable}; new answers' errors {gained:.2?}°; \
         lost {lost}; unreliable {label} {answered} of {unreliable}",
    );
    eprintln!("{what}: {summary}");
    assert!(now > before && lost == 0, "{summary}");
    assert!(gained.iter().all(|e| *e <= within_deg), "{summary}");
    assert_eq!(answered, 0, "{summary}");
}

#[test]
fn two_hundred_synth_images_clean_and_per_noise() {
    let mut p = SynthParams::new(200, SEED, ImageSize::new(320, 240));
    p.unreliable_share = 0.2;
    let cfg = TvsConfig::default();
    let noises = [Noise::Clean, Noise::GaussianMild, Noise::GaussianStrong, Noise::Motion, Noise::Jpeg];
    // Per image: (reliable, per noise: VP error if answered). A NIL on a reliable image and an
    // answer on an unreliable one are both None / Some respectively in the same slot.
    let per_image: Vec<Vec<(bool, Option<f64>)>> = per_render(&p, |i, reliable, it| {
        noises
            .iter()
            .enumerate()
            .map(|(k, &noise)| {
                let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ (u64::from(i) << 8) ^ k as u64);
                let params = NoiseParams::sample(noise, 320, &NoiseConfig::default(), &mut rng);
                let img = params.apply(&it.image).expect("noise");
                let got = tvs(&img, &cfg).ok();
                let err = got.map(|f| (f.vp.u - it.truth.vp.u).hypot(f.vp.v - it.truth.vp.v));
                (reliable, err)
            })
            .collect()
    });
    let mut report = Vec::new();
    let mut all = Vec::new();
    for (k, noise) in noises.iter().enumerate() {
        let outcomes: Vec<(bool, Option<f64>)> = per_image.iter().map(|v| v[k]).collect();
        let f = figures(&outcomes);
        report.push(format!("{noise:?}: {f}"));
        all.push(f);
    }
    eprintln!("TVS on synth (seed {SEED}, 320x240):\n  {}", report.join("\n  "));
    let clean = &all[0];
    assert_eq!((clean.reliable, clean.unreliable), (160, 40));
    assert!(clean.median_err_px <= 2.0, "{report:#?}");
    assert!(clean.answered * 10 >= clean.reliable * 9, "{report:#?}");
    assert!(clean.nil * 100 >= clean.unreliable * 95, "{report:#?}");
    for f in &all[1..] {
        assert!(f.median_err_px <= 3.0, "{report:#?}");
        assert!(f.answered * 10 >= f.reliable * 6, "{report:#?}");
        assert!(f.nil * 100 >= f.unreliable * 90, "{report:#?}");
    }
}

/// What `corridor synth --look realistic --size 640x480 --unreliable-share 0.2` draws: its look
/// and its handheld camera ranges.
fn realistic(count: u32, seed: u64) -> SynthParams {
    let mut p = SynthParams::new(count, seed, ImageSize::new(640, 480));
    p.unreliable_share = 0.2;
    p.look = corridor_synth::write::LookKind::Realistic;
    p.ranges = SynthParams::realistic_ranges();
    p
}

/// Issue 15's calibrated mode on what looks most like a photograph here: `--look realistic`
/// renders at 640×480 (glass, clutter, people, reflections, the camera's own marks), TVS given
/// each render's true intrinsics. A corridor seen from eye height often shows its floor edges
/// only, or its ceiling's: the Manhattan frame still fixes the VP, and TVS answers it as
/// *partial* (lib.rs, `corridor_like`) instead of NIL — unless it sits in the frame's border,
/// where a corridor yawed past 45° shows its lateral direction while its own VP is outside.
#[test]
fn calibrated_tvs_answers_realistic_renders_and_stays_nil_on_unreliable_ones() {
    let p = realistic(60, SEED);
    // Per image: (reliable, angular VP error in degrees if answered, partial?).
    let per_image: Vec<(bool, Option<f64>, bool)> = per_render(&p, |_, reliable, it| {
        let k = it.truth.intrinsics;
        let cfg = TvsConfig { intrinsics: Some(k), ..TvsConfig::default() };
        match tvs(&it.image, &cfg) {
            Ok(f) => (reliable, Some(angle_deg(&k, f.vp, it.truth.vp)), f.status.is_partial()),
            Err(_) => (reliable, None, false),
        }
    });
    let reliable: Vec<_> = per_image.iter().filter(|o| o.0).collect();
    let mut errs: Vec<f64> = reliable.iter().filter_map(|o| o.1).collect();
    errs.sort_by(f64::total_cmp);
    let partial: Vec<f64> = reliable.iter().filter(|o| o.2).filter_map(|o| o.1).collect();
    let unreliable_nil = per_image.iter().filter(|o| !o.0 && o.1.is_none()).count();
    let n_unreliable = per_image.len() - reliable.len();
    let summary = format!(
        "answered {}/{} (partial {}: errors {partial:.2?}), median error {:.2}°, unreliable NIL {unreliable_nil}/{n_unreliable}",
        errs.len(),
        reliable.len(),
        partial.len(),
        errs.get(errs.len() / 2).copied().unwrap_or(f64::INFINITY),
    );
    eprintln!("calibrated TVS on realistic renders (seed {SEED}, 640x480): {summary}");
    assert_eq!((reliable.len(), n_unreliable), (48, 12));
    assert!(errs.len() * 100 >= reliable.len() * 90, "{summary}");
    assert!(errs[errs.len() / 2] <= 0.5, "{summary}");
    // The partial answers are VPs, not guesses: most within 1.5°.
    assert!(partial.len() >= 3 && partial.iter().filter(|e| **e <= 1.5).count() * 4 >= partial.len() * 3, "{summary}");
    assert_eq!(unreliable_nil, n_unreliable, "{summary}");
}

/// Issue 15's uncalibrated mode on realistic renders: where the pixel-domain search finds no VP,
/// the Manhattan fallback (focal length estimated) needs two lines and 0.3 of the diagonal of
/// support instead of the pixel search's three and 0.45 (its other two directions constrain
/// it), and answers partial like the calibrated search when the frame's own VPs imply its
/// focal length; a pixel-domain VP with lines on one side only is answered partial too. Against
/// the previous gates on the same renders: more answers, each new one a real VP, and no more
/// unreliable images answered.
#[test]
fn uncalibrated_tvs_answers_more_realistic_renders_than_the_old_fallback_gate() {
    let p = realistic(120, 77);
    let now = TvsConfig::default();
    let before = TvsConfig {
        estimated_min_support_frac: 0.45,
        estimated_min_lines: 3,
        partial_one_sided_lines: usize::MAX,
        ..TvsConfig::default()
    };
    // Per image: (reliable, error in px now, error in px with the previous gate), None = NIL.
    let per_image: Vec<Outcome> = per_render(&p, |_, reliable, it| {
        let err =
            |cfg: &TvsConfig| tvs(&it.image, cfg).ok().map(|f| (f.vp.u - it.truth.vp.u).hypot(f.vp.v - it.truth.vp.v));
        (reliable, err(&now), err(&before))
    });
    let Compared { reliable, unreliable, now: n_now, before: n_before, gained, lost } = compare(&per_image);
    let nil_now = per_image.iter().filter(|o| !o.0 && o.1.is_none()).count();
    let nil_before = per_image.iter().filter(|o| !o.0 && o.2.is_none()).count();
    let summary = format!(
        "answered {n_now} (previous gate {n_before}) of {reliable}; new answers' VP errors {gained:.1?} px; lost {lost}; unreliable NIL {nil_now} (previous {nil_before}) of {unreliable}",
    );
    eprintln!("uncalibrated TVS on realistic renders (seed 77, 640x480): {summary}");
    assert!(n_now > n_before && lost == 0, "{summary}");
    // A new answer is a VP: within 2 % of the width (13 px) for most.
    assert!(gained.iter().filter(|e| **e <= 13.0).count() * 4 >= gained.len() * 3, "{summary}");
    assert!(nil_now >= nil_before, "{summary}");
}

/// Uncalibrated, a pixel-domain VP that three distinct lines meet on one side only (all below
/// the horizon: a street's kerb, skirting and wall foot; or all above: a hall's ceiling edges) is
/// answered partial (`partial_one_sided_lines` 3, the pixel search's own `min_lines`; 4 before).
/// Against 4 on the same renders: more answers, none lost, each new one within 1° of the true
/// VP, and no unreliable image answered.
#[test]
fn uncalibrated_tvs_answers_a_vp_three_lines_meet_on_one_side() {
    let per_image = degrees_now_and_before(
        &realistic(200, 77),
        |_| before_equalizing(),
        |_| TvsConfig { partial_one_sided_lines: 4, ..before_equalizing() },
    );
    assert_only_gains(
        "uncalibrated TVS, one-sided VPs, realistic renders (seed 77, 640x480)",
        "at 4 lines",
        &per_image,
        1.0,
        Unreliable::AllNil,
    );
}

/// Uncalibrated, where no pass finds a VP over the 0.45 support floor, the weak floor's answer
/// (0.25 of the diagonal, four distinct lines over 20° around the VP: `weak_support_frac`,
/// `weak_min_lines`, `weak_min_spread_deg`). Against the same renders without it: more answers,
/// none lost, each new one within 1.5° of the true VP, and no unreliable image answered that was
/// NIL.
#[test]
fn uncalibrated_tvs_answers_four_short_lines_under_the_support_floor() {
    let per_image = degrees_now_and_before(
        &realistic(120, 77),
        |_| TvsConfig::default(),
        |_| TvsConfig { weak_support_frac: TvsConfig::default().min_support_frac, ..TvsConfig::default() },
    );
    assert_only_gains(
        "uncalibrated TVS, weak support floor, realistic renders (seed 77, 640x480)",
        "without the weak floor",
        &per_image,
        1.5,
        Unreliable::NoneNewlyAnswered,
    );
}

/// Uncalibrated, where every pass found no VP (too few segments, or no consistent one even at
/// the weak floor), the passes again with the grey levels LSD sees raised 1.5× (`dim_retry_gain`),
/// kept where four lines meet from over 20° around the VP. Against the same renders without the
/// retry: more answers, none lost, each new one within 2° of the true VP, and no unreliable image
/// newly answered.
#[test]
fn uncalibrated_tvs_looks_again_brighter_where_it_found_no_vp() {
    let per_image = degrees_now_and_before(
        &realistic(200, SEED),
        |_| before_equalizing(),
        |_| TvsConfig { dim_retry_gain: 1.0, ..before_equalizing() },
    );
    let what = format!("uncalibrated TVS, brighter second look, realistic renders (seed {SEED}, 640x480)");
    assert_only_gains(&what, "without the brighter look", &per_image, 2.0, Unreliable::NoneNewlyAnswered);
}

/// Calibrated, where the frame's VP has no answer and the pixel-domain search finds none over
/// the support floor, the weak floor's that agrees with the frame's (`pixel_beside_the_frame`),
/// on 200 renders from eye height at a 51° field of view (the README's eye-height set). Against
/// the same renders without the weak floor: more answers, none lost, each new one within 1.5°
/// of the true VP, and no unreliable image newly answered.
#[test]
fn calibrated_tvs_takes_a_weak_floor_pixel_answer_that_agrees_with_the_frame() {
    let mut p = realistic(200, 5150);
    p.ranges.hfov_deg = [50.0, 52.0];
    p.ranges.camera_height_m = [1.4, 1.7];
    let per_image = degrees_now_and_before(
        &p,
        |k| TvsConfig { intrinsics: Some(k), ..before_equalizing() },
        |k| TvsConfig {
            intrinsics: Some(k),
            weak_support_frac: TvsConfig::default().min_support_frac,
            ..before_equalizing()
        },
    );
    assert_only_gains(
        "calibrated TVS, weak support floor, eye-height renders (seed 5150, 640x480)",
        "without the weak floor",
        &per_image,
        1.5,
        Unreliable::NoneNewlyAnswered,
    );
}

/// Calibrated, where the Manhattan frame puts the VP inside the image but has no answer for it
/// (no floor–wall pair, its own partial gates unmet), the pixel-domain answer whose VP agrees
/// with the frame's is taken (`calibrated_pixel_fallback`). Against the same renders without
/// it: more answers, none lost, each new one within 1.5° of the true VP, and every unreliable
/// image still NIL.
#[test]
fn calibrated_tvs_takes_the_pixel_answer_where_the_frame_has_none() {
    // Per image: (reliable, error in degrees with the fallback, without), None = NIL.
    let per_image = degrees_now_and_before(
        &realistic(120, 77),
        |k| TvsConfig { intrinsics: Some(k), ..TvsConfig::default() },
        |k| TvsConfig { intrinsics: Some(k), calibrated_pixel_fallback: false, ..TvsConfig::default() },
    );
    assert_only_gains(
        "calibrated TVS, pixel fallback, realistic renders (seed 77, 640x480)",
        "without the fallback",
        &per_image,
        1.5,
        Unreliable::AllNil,
    );
}

/// Uncalibrated, where the pixel-domain search has no full answer, the Manhattan frame whose
/// focal length two of its own finite orthogonal VPs imply (`self_calibrate`) answers instead
/// when it ranks higher (full over partial, any over NIL). Against the same renders without
/// it: more answers, none lost, each new one within 1.5° of the true VP at a focal length
/// within 10 % of the true one, and no unreliable image answered that was NIL.
#[test]
fn uncalibrated_tvs_calibrates_itself_from_two_orthogonal_vps() {
    let p = realistic(200, SEED);
    // Per image: (reliable, error in degrees with self-calibration, without), None = NIL; and
    // the focal length a self-calibrated answer used ÷ the true one.
    let per_image: Vec<(Outcome, Option<f64>)> = per_render(&p, |_, reliable, it| {
        let k = it.truth.intrinsics;
        let run = |on: bool| tvs(&it.image, &TvsConfig { self_calibrate: on, ..TvsConfig::default() }).ok();
        let (with, without) = (run(true), run(false));
        let focal = with.as_ref().filter(|_| without.is_none()).and_then(|f| f.focal_px).map(|f| f / k.fx);
        let err = |f: Option<corridor_tvs::TvsFeatures>| f.map(|f| angle_deg(&k, f.vp, it.truth.vp));
        ((reliable, err(with), err(without)), focal)
    });
    let outcomes: Vec<Outcome> = per_image.iter().map(|o| o.0).collect();
    let Compared { reliable, unreliable, now, before, gained, lost } = compare(&outcomes);
    let focal: Vec<f64> = per_image.iter().filter(|o| o.0.0).filter_map(|o| o.1).collect();
    let unreliable_gained = outcomes.iter().filter(|o| !o.0 && o.1.is_some() && o.2.is_none()).count();
    let summary = format!(
        "answered {now} (without self-calibration {before}) of {reliable}; new answers' errors {gained:.2?}°, their focal length ÷ the true one {focal:.3?}; lost {lost}; unreliable newly answered {unreliable_gained} of {unreliable}",
    );
    eprintln!("uncalibrated TVS, self-calibration, realistic renders (seed {SEED}, 640x480): {summary}");
    assert!(now > before && lost == 0, "{summary}");
    assert!(gained.iter().all(|e| *e <= 1.5), "{summary}");
    assert!(focal.len() == gained.len() && focal.iter().all(|r| (r - 1.0).abs() <= 0.1), "{summary}");
    assert_eq!(unreliable_gained, 0, "{summary}");
}

/// Calibrated, the horizontal direction nearest the optical axis is the corridor's even without
/// lines of its own, where its VP is in the image within 30° of the axis
/// (`manhattan_implied_axis_deg`): the old rule fell back to the lateral direction, whose VP lies
/// far outside the frame, and answered "VP outside the frame" for corridors in view. Against the
/// old rule on the same renders: more answers, none lost, each new one within 1.5° of the true
/// VP; more images whose reported VP (answered, or NIL with the VP it found) is within 2°; every
/// unreliable image still NIL.
#[test]
fn calibrated_tvs_keeps_a_corridor_its_frame_implies() {
    let p = realistic(200, 77);
    // Per image: (reliable, (answer error, reported-VP error) now, and with the old rule).
    type Errors = (Option<f64>, Option<f64>);
    let per_image: Vec<(bool, Errors, Errors)> = per_render(&p, |_, reliable, it| {
        let k = it.truth.intrinsics;
        let err = |deg: f64| {
            let cfg = TvsConfig { intrinsics: Some(k), manhattan_implied_axis_deg: deg, ..TvsConfig::default() };
            match tvs(&it.image, &cfg) {
                Ok(f) => (Some(angle_deg(&k, f.vp, it.truth.vp)), Some(angle_deg(&k, f.vp, it.truth.vp))),
                Err(nil) => (None, nil.vp.map(|vp| angle_deg(&k, vp, it.truth.vp))),
            }
        };
        (reliable, err(TvsConfig::default().manhattan_implied_axis_deg), err(0.0))
    });
    let answers: Vec<Outcome> = per_image.iter().map(|(r, now, old)| (*r, now.0, old.0)).collect();
    let Compared { reliable, unreliable, now, before, gained, lost } = compare(&answers);
    let within = |pick: fn(&(bool, Errors, Errors)) -> Option<f64>| {
        per_image.iter().filter(|o| o.0).filter_map(pick).filter(|e| *e <= 2.0).count()
    };
    let (seen_now, seen_before) = (within(|o| o.1.1), within(|o| o.2.1));
    let unreliable_answered = per_image.iter().filter(|o| !o.0 && (o.1.0.is_some() || o.2.0.is_some())).count();
    let summary = format!(
        "answered {now} (old rule {before}) of {reliable}; new answers' errors {gained:.2?}°; lost {lost}; \
         VP reported within 2° {seen_now} (old rule {seen_before}); unreliable answered {unreliable_answered} of {unreliable}",
    );
    eprintln!("calibrated TVS, implied axis, realistic renders (seed 77, 640x480): {summary}");
    assert!(now > before && lost == 0, "{summary}");
    assert!(gained.iter().all(|e| *e <= 1.5), "{summary}");
    assert!(seen_now >= seen_before + 3, "{summary}");
    assert_eq!(unreliable_answered, 0, "{summary}");
}

/// Where the whole look (every retry) is NIL with the VP not outside the frame, TVS again on
/// the grey levels equalized tile by tile (CLAHE, `clahe_retry_clip` 2), its answer kept when
/// it is full (a floor–wall pair) and four lines meet from over 20° around its VP: dark halls'
/// edges, too faint for LSD at any gain, become edges. Against the same renders without it,
/// uncalibrated: more answers, none lost, each new one within 1° of the true VP, and no
/// unreliable image newly answered; calibrated (whose frame answers most of these already):
/// none lost, no unreliable image newly answered, and any new answer within 1°.
#[test]
fn tvs_looks_again_at_equalized_grey_levels_where_it_found_nothing() {
    let p = realistic(200, SEED);
    let per_image = degrees_now_and_before(&p, |_| TvsConfig::default(), |_| before_equalizing());
    let what = format!("uncalibrated TVS, equalized last look, realistic renders (seed {SEED}, 640x480)");
    assert_only_gains(&what, "without it", &per_image, 1.0, Unreliable::NoneNewlyAnswered);
    let per_image = degrees_now_and_before(
        &p,
        |k| TvsConfig { intrinsics: Some(k), ..TvsConfig::default() },
        |k| TvsConfig { intrinsics: Some(k), ..before_equalizing() },
    );
    let Compared { now, before, gained, lost, .. } = compare(&per_image);
    let newly = per_image.iter().filter(|o| !o.0 && o.1.is_some() && o.2.is_none()).count();
    let summary = format!(
        "answered {now} (without it {before}); new answers' errors {gained:.2?}°; lost {lost}; unreliable newly answered {newly}"
    );
    eprintln!("calibrated TVS, equalized last look, realistic renders (seed {SEED}, 640x480): {summary}");
    assert!(lost == 0 && newly == 0 && gained.iter().all(|e| *e <= 1.0), "{summary}");
}
