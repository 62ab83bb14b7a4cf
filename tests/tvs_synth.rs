//! Issue 7's acceptance figures for TVS on `corridor synth` images (320×240, clean, then each of
//! the four noises of the augment crate at DESIGN §7's ranges).
//!
//! Generated in the test through the library (synth's `item`, augment's `NoiseParams`), so it
//! needs no files. Clean: median VP error ≤ 2 px, ≥ 90 % of reliable images answered, ≥ 95 % of
//! unreliable images NIL. Noisy sets: the same figures are printed (`--nocapture`); the test
//! holds them to looser floors that catch a collapse of robustness, not the clean targets.

use corridor_augment::{NoiseConfig, NoiseParams};
use corridor_core::ImageSize;
use corridor_schema::Noise;
use corridor_synth::{SynthParams, item, unreliable_indices};
use corridor_tvs::{TvsConfig, tvs};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The seed this test picks for `corridor synth`.
const SEED: u64 = 2026;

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

#[test]
fn two_hundred_synth_images_clean_and_per_noise() {
    let mut p = SynthParams::new(200, SEED, ImageSize::new(320, 240));
    p.unreliable_share = 0.2;
    let unreliable = unreliable_indices(&p);
    let cfg = TvsConfig::default();
    let noises = [Noise::Clean, Noise::GaussianMild, Noise::GaussianStrong, Noise::Motion, Noise::Jpeg];
    // Per image: (reliable, per noise: VP error if answered). A NIL on a reliable image and an
    // answer on an unreliable one are both None / Some respectively in the same slot.
    let per_image: Vec<Vec<(bool, Option<f64>)>> = (0..p.count)
        .into_par_iter()
        .map(|i| {
            let reliable = !unreliable.contains(&i);
            let it = item(&p, i, reliable).expect("synth item");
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
        })
        .collect();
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
