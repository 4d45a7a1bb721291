//! Seeded randomness of a run, derived from (run seed, step) so that resuming needs only the step:
//! timesteps, noise and condition-dropout masks per step, and the data order per epoch.

use diffusion::GaussianNoise;

/// SplitMix64 of one stream.
#[derive(Debug, Clone)]
pub struct SplitMix(u64);

impl SplitMix {
    /// The stream `(seed, purpose, index)`.
    pub fn new(seed: u64, purpose: u64, index: u64) -> Self {
        let mut s = Self(seed ^ purpose.wrapping_mul(0xD1B5_4A32_D192_ED03));
        s.0 ^= s.next_u64() ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        s
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in 0..n (Lemire's multiply-shift; the bias is below 2⁻⁵⁰ for our n).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

const STEP: u64 = 1;
const NOISE: u64 = 2;
const ORDER: u64 = 3;
const VALID: u64 = 4;

/// The randomness of one training step.
pub struct StepRng {
    pub uniform: SplitMix,
    pub noise: GaussianNoise,
}

impl StepRng {
    pub fn train(seed: u64, step: u64) -> Self {
        Self::new(seed, STEP, step)
    }

    /// The fixed randomness of validation batch `index` (the same at every validation).
    pub fn valid(seed: u64, index: u64) -> Self {
        Self::new(seed, VALID, index)
    }

    fn new(seed: u64, purpose: u64, index: u64) -> Self {
        let mut noise_seed = SplitMix::new(seed, NOISE + 16 * purpose, index);
        Self {
            uniform: SplitMix::new(seed, purpose, index),
            noise: GaussianNoise::new(noise_seed.next_u64()),
        }
    }
}

/// The window order of `epoch`: a Fisher–Yates shuffle of 0..n seeded by (seed, epoch).
pub fn epoch_order(seed: u64, epoch: u64, n: usize) -> Vec<usize> {
    let mut rng = SplitMix::new(seed, ORDER, epoch);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_are_permutations_that_change_per_epoch_and_repeat_per_seed() {
        let a = epoch_order(5, 0, 50);
        let mut sorted = a.clone();
        sorted.sort();
        assert_eq!(sorted, (0..50).collect::<Vec<_>>());
        assert_eq!(a, epoch_order(5, 0, 50));
        assert_ne!(a, epoch_order(5, 1, 50));
        assert_ne!(a, epoch_order(6, 0, 50));
        let mut r = StepRng::train(1, 2);
        let counts = (0..10_000).fold([0usize; 4], |mut c, _| {
            c[r.uniform.below(4)] += 1;
            c
        });
        assert!(counts.iter().all(|&c| (2300..2700).contains(&c)), "{counts:?}");
    }
}
