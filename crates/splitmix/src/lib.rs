//! SplitMix64 (Steele, Lea & Flood 2014), the workspace's one seeded generator: weight initialisation,
//! the synthetic corpus, training's timesteps and data order, the evaluation networks, and the seeds of
//! diffusion's Gaussian noise. 64 bits of state, full period, the same stream on every platform and
//! release (no RNG crate whose algorithm could change under us). Not for cryptography.
//!
//! How a seed becomes a state is each user's own (a tensor name, a take index, a training step), so
//! their streams stay what they were; this crate owns only the step and the conversions to floats.

/// The golden-ratio increment of the state, also used to spread a stream index over 64 bits.
pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// An odd multiplier that separates the streams of one seed (`seed ^ stream * STREAM`).
pub const STREAM: u64 = 0xD1B5_4A32_D192_ED03;

/// A SplitMix64 generator; [`SplitMix64::new`] takes the raw state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator whose state is `state` (its first draw is the mix of `state + GAMMA`).
    pub const fn new(state: u64) -> Self {
        Self { state }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), the top 53 bits of a draw.
    pub fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [0, 1), the top 24 bits of a draw (every value exact in f32).
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [−bound, bound), from [`Self::unit_f32`].
    pub fn symmetric_f32(&mut self, bound: f32) -> f32 {
        (2.0 * self.unit_f32() - 1.0) * bound
    }

    /// Uniform integer in 0..n, n > 0 (Lemire's multiply-shift: the bias is n / 2⁶⁴).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_stream() {
        // The first outputs of Vigna's splitmix64.c seeded with 1234567.
        let mut rng = SplitMix64::new(1234567);
        let first: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
        assert_eq!(first, [6457827717110365317, 3203168211198807973, 9817491932198370423]);
    }

    #[test]
    fn floats_are_in_range_and_uniform() {
        let mut rng = SplitMix64::new(7);
        let n = 100_000;
        let (mut sum64, mut sum32) = (0.0, 0.0);
        for _ in 0..n {
            let (a, b, c) = (rng.unit_f64(), rng.unit_f32(), rng.symmetric_f32(0.5));
            assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b) && (-0.5..0.5).contains(&c));
            (sum64, sum32) = (sum64 + a, sum32 + f64::from(b));
        }
        assert!((sum64 / n as f64 - 0.5).abs() < 0.005 && (sum32 / n as f64 - 0.5).abs() < 0.005);
    }

    #[test]
    fn below_covers_its_range_only() {
        let mut rng = SplitMix64::new(3);
        let mut seen = [0usize; 5];
        (0..5000).for_each(|_| seen[rng.below(5)] += 1);
        assert!(seen.iter().all(|&k| (800..1200).contains(&k)), "{seen:?}");
    }
}
