//! Seeded randomness of a run, derived from (run seed, step) so that resuming needs only the step:
//! timesteps, noise and condition-dropout masks per step, and the data order per epoch.

use diffusion::GaussianNoise;
use splitmix::SplitMix64;

/// The uniform stream `(seed, purpose, index)` of a run.
pub fn random_stream(seed: u64, purpose: u64, index: u64) -> SplitMix64 {
    let base = seed ^ purpose.wrapping_mul(splitmix::STREAM);
    let first = SplitMix64::new(base).next_u64();
    SplitMix64::new(base.wrapping_add(splitmix::GAMMA) ^ first ^ index.wrapping_mul(splitmix::GAMMA))
}

const STEP: u64 = 1;
const NOISE: u64 = 2;
const ORDER: u64 = 3;
const VALID: u64 = 4;

/// The randomness of one training step.
pub struct StepRng {
    pub uniform: SplitMix64,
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
        let mut noise_seed = random_stream(seed, NOISE + 16 * purpose, index);
        Self {
            uniform: random_stream(seed, purpose, index),
            noise: GaussianNoise::new(noise_seed.next_u64()),
        }
    }
}

/// The window order of `epoch`: a Fisher–Yates shuffle of 0..n seeded by (seed, epoch).
pub fn epoch_order(seed: u64, epoch: u64, n: usize) -> Vec<usize> {
    let mut rng = random_stream(seed, ORDER, epoch);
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
    fn streams_are_those_runs_were_started_with() {
        // A run resumed by a later build must draw what it drew before.
        assert_eq!(random_stream(5, 3, 7).next_u64(), 16475522622052383905);
    }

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
