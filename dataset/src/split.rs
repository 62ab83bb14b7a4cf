//! Leak-free, stratified splits (DESIGN §3, §7) — and, beside them, the paper's leaky one.
//!
//! The unit of splitting is the *source* image: its clean copy and every noisy copy share one
//! split, so a blurred twin of a test image never sits in training (the paper's random split over
//! clean + noisy images allowed that). Within that, the split is stratified by ω: sources are
//! sorted by ω and cut into `k` consecutive strata of (almost) equal size, and one source per
//! stratum goes to the held-out set — so test and validation cover the whole steering range in the
//! same proportions as training. Which source of a stratum is picked is decided by a hash of
//! (seed, source id), so the result is a pure function of the seed and the set of sources.
//!
//! [`assign_images`] is the paper's protocol (§II-B, `--split paper`): every image file — clean or
//! noisy — is drawn on its own, so the noisy twin of a test image usually lands in train. It
//! exists to measure what that leak is worth, never as the default.

use corridor_augment::seed::item_rng;
use corridor_schema::{Split, SplitProtocol};
use rand::RngCore;
use std::collections::BTreeMap;

/// How to split. The defaults are the paper's protocol: 10 % test, then 10 % of the rest for
/// validation (81/9/10).
#[derive(Debug, Clone, PartialEq)]
pub struct SplitConfig {
    pub seed: u64,
    pub test_share: f64,
    pub val_share: f64,
    /// Number of cross-validation folds over train + val (none when `None`).
    pub folds: Option<u32>,
    /// Grouped by source ([`assign`], the default) or the paper's image-level split
    /// ([`assign_images`]).
    pub protocol: SplitProtocol,
}

impl Default for SplitConfig {
    fn default() -> Self {
        SplitConfig { seed: 0, test_share: 0.1, val_share: 0.1, folds: None, protocol: SplitProtocol::Grouped }
    }
}

impl SplitConfig {
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("test share", self.test_share), ("val share", self.val_share)] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(format!("{name} must be in [0, 1), got {v}"));
            }
        }
        if self.folds.is_some_and(|k| k < 2) {
            return Err("--folds needs at least 2 folds".into());
        }
        Ok(())
    }
}

/// Where one source went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Assignment {
    pub split: Split,
    /// K-fold index over train + val; `None` for test or without `--folds`.
    pub fold: Option<u32>,
}

fn key(seed: u64, id: &str, purpose: &str) -> u64 {
    item_rng(seed, id, purpose).next_u64()
}

/// Pick `k` of `sorted` (ascending ω): one per stratum of consecutive sources.
fn stratified_pick<'a>(sorted: &[&'a str], k: usize, seed: u64, purpose: &str) -> Vec<&'a str> {
    let n = sorted.len();
    if k == 0 || n == 0 {
        return Vec::new();
    }
    let k = k.min(n);
    let mut best: Vec<Option<(u64, &str)>> = vec![None; k];
    for (i, id) in sorted.iter().enumerate() {
        let stratum = i * k / n;
        let kk = key(seed, id, purpose);
        if best[stratum].is_none_or(|(b, bid)| (kk, *id) < (b, bid)) {
            best[stratum] = Some((kk, id));
        }
    }
    best.into_iter().flatten().map(|(_, id)| id).collect()
}

/// Assign every source `(id, ω)` to train / val / test (and a fold). Ids must be unique.
pub fn assign(sources: &[(String, f64)], cfg: &SplitConfig) -> BTreeMap<String, Assignment> {
    let mut sorted: Vec<(f64, &str)> = sources.iter().map(|(id, w)| (*w, id.as_str())).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(b.1)));
    let ids: Vec<&str> = sorted.iter().map(|s| s.1).collect();
    let n = ids.len();
    let n_test = (n as f64 * cfg.test_share).round() as usize;
    let mut out: BTreeMap<String, Assignment> =
        ids.iter().map(|id| (id.to_string(), Assignment { split: Split::Train, fold: None })).collect();
    for id in stratified_pick(&ids, n_test, cfg.seed, "split-test") {
        out.insert(id.to_string(), Assignment { split: Split::Test, fold: None });
    }
    let rest: Vec<&str> = ids.iter().copied().filter(|id| out[*id].split != Split::Test).collect();
    let n_val = (rest.len() as f64 * cfg.val_share).round() as usize;
    for id in stratified_pick(&rest, n_val, cfg.seed, "split-val") {
        out.insert(id.to_string(), Assignment { split: Split::Val, fold: None });
    }
    if let Some(k) = cfg.folds {
        // Strata of k consecutive sources (by ω); inside each, folds 0..k in hash order, rotated
        // by the stratum index so a short last stratum does not favour the low folds.
        let k = k as usize;
        for (s, chunk) in rest.chunks(k).enumerate() {
            let mut members: Vec<(u64, &str)> = chunk.iter().map(|id| (key(cfg.seed, id, "fold"), *id)).collect();
            members.sort();
            for (rank, (_, id)) in members.into_iter().enumerate() {
                if let Some(a) = out.get_mut(id) {
                    a.fold = Some(((rank + s) % k) as u32);
                }
            }
        }
    }
    out
}

/// The paper's image-level random split (§II-B): each file of `files` (clean and noisy images
/// alike) is ranked by a hash of (seed, file name) — a uniformly random permutation — and the
/// first round(n · test share) files are test, the next round((n − n_test) · val share) val, the
/// rest train. Nothing keeps an image with its source: that is the point. With folds, train + val
/// are ranked by a second hash and dealt round-robin, so fold sizes differ by at most one.
/// A pure function of the seed and the set of names (not their order). Names must be unique.
pub fn assign_images(files: &[String], cfg: &SplitConfig) -> BTreeMap<String, Assignment> {
    let mut ranked: Vec<(u64, &str)> = files.iter().map(|f| (key(cfg.seed, f, "paper-split"), f.as_str())).collect();
    ranked.sort();
    let n = ranked.len();
    let n_test = (n as f64 * cfg.test_share).round() as usize;
    let n_val = ((n - n_test) as f64 * cfg.val_share).round() as usize;
    let mut out = BTreeMap::new();
    for (i, (_, f)) in ranked.iter().enumerate() {
        let split = if i < n_test {
            Split::Test
        } else if i < n_test + n_val {
            Split::Val
        } else {
            Split::Train
        };
        out.insert(f.to_string(), Assignment { split, fold: None });
    }
    if let Some(k) = cfg.folds {
        let mut rest: Vec<(u64, &str)> =
            ranked[n_test..].iter().map(|(_, f)| (key(cfg.seed, f, "paper-fold"), *f)).collect();
        rest.sort();
        for (rank, (_, f)) in rest.into_iter().enumerate() {
            if let Some(a) = out.get_mut(f) {
                a.fold = Some((rank % k as usize) as u32);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sources(n: usize) -> Vec<(String, f64)> {
        // ω spread over [−2, 2] in a scrambled order.
        (0..n).map(|i| (format!("img_{i:04}"), ((i * 7919) % n) as f64 / n as f64 * 4.0 - 2.0)).collect()
    }

    #[test]
    fn shares_are_the_papers_81_9_10() {
        let a = assign(&sources(1000), &SplitConfig::default());
        let count = |s: Split| a.values().filter(|x| x.split == s).count();
        assert_eq!((count(Split::Train), count(Split::Val), count(Split::Test)), (810, 90, 100));
    }

    #[test]
    fn held_out_sets_cover_the_omega_range_like_training() {
        let src = sources(1000);
        let a = assign(&src, &SplitConfig { seed: 3, ..Default::default() });
        let omegas = |s: Split| {
            let mut v: Vec<f64> = src.iter().filter(|(id, _)| a[id].split == s).map(|(_, w)| *w).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let (train, test) = (omegas(Split::Train), omegas(Split::Test));
        // One test source per decile-of-deciles: every 10 % quantile bin of ω holds 10 test sources.
        // (ω = −2 + 0.004·k for k = 0..1000; bin by k to stay clear of float edges.)
        for b in 0..10 {
            let in_bin = test.iter().filter(|w| ((**w + 2.0) / 0.004).round() as usize / 100 == b).count();
            assert_eq!(in_bin, 10, "bin {b}");
        }
        let median = |v: &[f64]| v[v.len() / 2];
        assert!((median(&train) - median(&test)).abs() < 0.1);
    }

    #[test]
    fn deterministic_in_the_seed_and_independent_of_input_order() {
        let mut src = sources(200);
        let cfg = SplitConfig { seed: 9, folds: Some(5), ..Default::default() };
        let a = assign(&src, &cfg);
        src.reverse();
        assert_eq!(assign(&src, &cfg), a);
        let b = assign(&src, &SplitConfig { seed: 10, folds: Some(5), ..Default::default() });
        assert_ne!(a, b);
    }

    #[test]
    fn folds_cover_train_and_val_evenly_and_skip_test() {
        let a = assign(&sources(500), &SplitConfig { folds: Some(5), ..Default::default() });
        let mut per_fold = [0usize; 5];
        for x in a.values() {
            match (x.split, x.fold) {
                (Split::Test, None) => {}
                (Split::Train | Split::Val, Some(f)) => per_fold[f as usize] += 1,
                other => panic!("unexpected {other:?}"),
            }
        }
        assert_eq!(per_fold.iter().sum::<usize>(), 450);
        assert!(per_fold.iter().all(|&c| c == 90), "{per_fold:?}");
    }

    fn files(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("images/img_{i:04}__{}.png", if i % 2 == 0 { "clean" } else { "motion" })).collect()
    }

    #[test]
    fn paper_split_has_the_same_shares_per_image() {
        let a = assign_images(&files(1000), &SplitConfig { protocol: SplitProtocol::Paper, ..Default::default() });
        let count = |s: Split| a.values().filter(|x| x.split == s).count();
        assert_eq!((count(Split::Train), count(Split::Val), count(Split::Test)), (810, 90, 100));
    }

    /// Image by image: of 500 (clean, noisy) pairs, the chance that both land in test is about
    /// 1 %, that exactly one does about 18 % — so most test images have their twin outside test,
    /// which is the paper's leak. (Independent draws: expect ≈ 90 split pairs and ≈ 5 joined.)
    #[test]
    fn paper_split_separates_twins() {
        let f = files(1000);
        let a = assign_images(&f, &SplitConfig { seed: 4, ..Default::default() });
        let pairs = f.chunks(2).map(|p| (a[&p[0]].split == Split::Test, a[&p[1]].split == Split::Test));
        let (mut one, mut both) = (0, 0);
        for (c, n) in pairs {
            one += usize::from(c != n);
            both += usize::from(c && n);
        }
        assert!((60..=120).contains(&one) && both <= 15, "one {one}, both {both}");
    }

    #[test]
    fn paper_split_is_deterministic_order_free_and_folds_balance() {
        let mut f = files(203);
        let cfg = SplitConfig { seed: 2, folds: Some(4), ..Default::default() };
        let a = assign_images(&f, &cfg);
        f.reverse();
        assert_eq!(assign_images(&f, &cfg), a);
        assert_ne!(assign_images(&f, &SplitConfig { seed: 3, ..cfg.clone() }), a);
        let mut per_fold = [0usize; 4];
        for x in a.values() {
            match (x.split, x.fold) {
                (Split::Test, None) => {}
                (Split::Train | Split::Val, Some(k)) => per_fold[k as usize] += 1,
                other => panic!("unexpected {other:?}"),
            }
        }
        // 203 files: 20 test, 183 over four folds → 46, 46, 46, 45.
        let mut sorted = per_fold;
        sorted.sort();
        assert_eq!(sorted, [45, 46, 46, 46]);
    }

    #[test]
    fn tiny_sets_and_bad_shares() {
        assert!(assign(&[], &SplitConfig::default()).is_empty());
        let a = assign(&sources(3), &SplitConfig::default());
        assert!(a.values().all(|x| x.split == Split::Train), "3 × 10 % rounds to no test source");
        assert!(SplitConfig { test_share: 1.0, ..Default::default() }.validate().is_err());
        assert!(SplitConfig { folds: Some(1), ..Default::default() }.validate().is_err());
    }
}
