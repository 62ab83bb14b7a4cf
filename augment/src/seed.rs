//! Per-item random streams (DESIGN §7): every output's RNG is derived from (seed, source id, what
//! it is for) by hashing, never from processing order, so any thread count gives the same bytes.

use corridor_schema::Noise;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

/// A ChaCha8 stream for (seed, item, purpose). The fields are length-prefixed so that
/// ("ab", "c") and ("a", "bc") can never collide.
pub fn item_rng(seed: u64, item: &str, purpose: &str) -> ChaCha8Rng {
    let mut h = Sha256::new();
    h.update(b"corridor/v1\0");
    h.update(seed.to_le_bytes());
    for part in [item, purpose] {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part.as_bytes());
    }
    ChaCha8Rng::from_seed(h.finalize().into())
}

/// The stream that draws the parameters of `noise` for `source_id`.
pub fn noise_rng(seed: u64, source_id: &str, noise: Noise) -> ChaCha8Rng {
    item_rng(seed, source_id, noise.as_str())
}

/// The one noise a train/val image gets: uniform over the four, from (seed, source_id) alone.
pub fn choose_noise(seed: u64, source_id: &str) -> Noise {
    let mut rng = item_rng(seed, source_id, "choose-noise");
    Noise::NOISY[rng.random_range(0..Noise::NOISY.len())]
}

/// The noises an image gets: all four (`--all-noises`, the test split) or one seeded choice.
pub fn noises_for(seed: u64, source_id: &str, all: bool) -> Vec<Noise> {
    if all { Noise::NOISY.to_vec() } else { vec![choose_noise(seed, source_id)] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn streams_depend_on_every_part_and_nothing_else() {
        let a = item_rng(1, "img_1", "motion").next_u64();
        assert_eq!(a, item_rng(1, "img_1", "motion").next_u64());
        assert_ne!(a, item_rng(2, "img_1", "motion").next_u64());
        assert_ne!(a, item_rng(1, "img_2", "motion").next_u64());
        assert_ne!(a, item_rng(1, "img_1", "jpeg").next_u64());
        assert_ne!(item_rng(1, "ab", "c").next_u64(), item_rng(1, "a", "bc").next_u64());
    }

    #[test]
    fn the_choice_is_roughly_uniform_over_the_four_noises() {
        let mut counts = std::collections::BTreeMap::new();
        for i in 0..4000 {
            *counts.entry(choose_noise(42, &format!("img_{i}"))).or_insert(0usize) += 1;
        }
        assert_eq!(counts.len(), 4);
        for (n, c) in counts {
            // Binomial(4000, 1/4): sd ≈ 27; 5 sd.
            assert!((c as i64 - 1000).abs() < 140, "{n}: {c}");
        }
    }
}
