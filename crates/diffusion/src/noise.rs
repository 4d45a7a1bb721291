/// Standard normal samples from a seeded xoshiro256++ generator (seeded through SplitMix64) and the
/// 256-layer ziggurat (Marsaglia & Tsang 2000, with Doornik's 2005 independent layer and value bits).
/// Defined here rather than taken from a crate so that a seed keeps giving the same numbers across
/// dependency upgrades and platforms. The ziggurat costs one 64-bit draw and a compare for 99 % of the
/// samples, so noise stays a small part of a training or sampling step.
#[derive(Debug, Clone)]
pub struct GaussianNoise {
    state: [u64; 4],
}

/// Layers of the ziggurat.
const LAYERS: usize = 256;
/// Where the tail begins: x₁ of the 256-layer ziggurat.
const TAIL_START: f64 = 3.654_152_885_361_009;
/// Area of each layer under the unnormalised density exp(−x²/2).
const LAYER_AREA: f64 = 0.004_928_673_233_99;

/// The layer edges x₀ > x₁ > … > x₂₅₆ = 0 and the density at each, f_i = exp(−x_i²/2). Layer i ≥ 1 is
/// the rectangle [0, x_i] × [f_i, f_{i+1}]; layer 0 is [0, x₀] × [0, f₁] holding the tail's area.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        x[0] = LAYER_AREA / density(TAIL_START);
        x[1] = TAIL_START;
        for i in 2..LAYERS {
            // Equal areas: x_{i−1}·(f_i − f_{i−1}) = LAYER_AREA.
            x[i] = (-2.0 * (LAYER_AREA / x[i - 1] + density(x[i - 1])).ln()).sqrt();
        }
        Ziggurat { x, f: x.map(density) }
    })
}

impl GaussianNoise {
    pub fn new(seed: u64) -> Self {
        let mut sm = splitmix::SplitMix64::new(seed);
        Self { state: [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()] }
    }

    /// A new generator seeded from this one's next draw: independent streams for parallel fills that
    /// stay deterministic whatever the thread count.
    pub fn fork(&mut self) -> Self {
        Self::new(self.next_u64())
    }

    fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in (0, 1]: 53 random bits, never 0 so that a logarithm of it is finite.
    fn uniform_open0(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }

    /// One N(0, 1) sample.
    pub fn next_normal(&mut self) -> f64 {
        let z = ziggurat();
        loop {
            let bits = self.next_u64();
            // The low 8 bits pick the layer, the high 53 a signed position u ∈ [−1, 1) across it.
            let layer = (bits & 0xff) as usize;
            let u = (bits >> 11) as f64 / (1u64 << 52) as f64 - 1.0;
            let x = u * z.x[layer];
            if x.abs() < z.x[layer + 1] {
                return x;
            }
            if layer == 0 {
                return self.tail(u < 0.0);
            }
            let y = z.f[layer] + (z.f[layer + 1] - z.f[layer]) * self.uniform_open0();
            if y < density(x) {
                return x;
            }
        }
    }

    /// A sample beyond ±[`TAIL_START`] (Marsaglia 1964).
    fn tail(&mut self, negative: bool) -> f64 {
        loop {
            let x = -self.uniform_open0().ln() / TAIL_START;
            let y = -self.uniform_open0().ln();
            if 2.0 * y >= x * x {
                return if negative { -TAIL_START - x } else { TAIL_START + x };
            }
        }
    }

    /// Fills `out` with N(0, 1) samples.
    pub fn fill(&mut self, out: &mut [f32]) {
        for v in out {
            *v = self.next_normal() as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_numbers_other_seed_other_numbers() {
        let (mut a, mut b, mut c) = (vec![0f32; 64], vec![0f32; 64], vec![0f32; 64]);
        GaussianNoise::new(7).fill(&mut a);
        GaussianNoise::new(7).fill(&mut b);
        GaussianNoise::new(8).fill(&mut c);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn moments_are_standard_normal() {
        let mut g = GaussianNoise::new(123);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| g.next_normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let tail = xs.iter().filter(|x| x.abs() > 1.96).count() as f64 / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        assert!((tail - 0.05).abs() < 0.003, "two-sided 5% tail {tail}");
    }

    #[test]
    fn quantiles_and_far_tail_are_standard_normal() {
        let mut g = GaussianNoise::new(5);
        let n = 1_000_000;
        let xs: Vec<f64> = (0..n).map(|_| g.next_normal()).collect();
        // P(X ≤ q) for q = −2, −1, −0.5, 0, 0.5, 1, 2: the layers, the wedges and the base strip.
        for (q, p) in [
            (-2.0, 0.02275),
            (-1.0, 0.15866),
            (-0.5, 0.30854),
            (0.0, 0.5),
            (0.5, 0.69146),
            (1.0, 0.84134),
            (2.0, 0.97725),
        ] {
            let got = xs.iter().filter(|&&x| x <= q).count() as f64 / n as f64;
            assert!((got - p).abs() < 0.002, "P(X ≤ {q}) = {got}, expected {p}");
        }
        // Beyond the ziggurat's tail start (3.654): 2.58e-4 two-sided.
        let beyond = xs.iter().filter(|x| x.abs() > 3.654_152_885_361_009).count() as f64 / n as f64;
        assert!((beyond - 2.58e-4).abs() < 6e-5, "tail beyond 3.654: {beyond}");
        let fourth = xs.iter().map(|x| x.powi(4)).sum::<f64>() / n as f64;
        assert!((fourth - 3.0).abs() < 0.05, "fourth moment {fourth}");
    }

    #[test]
    fn layers_have_equal_areas_and_close_at_zero() {
        let z = ziggurat();
        assert_eq!(z.x[LAYERS], 0.0);
        for i in 1..LAYERS {
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area - LAYER_AREA).abs() < 1e-9, "layer {i}: area {area}");
        }
        assert!(z.x[LAYERS - 1] > 0.0 && z.x[LAYERS - 1] < 0.3, "x255 = {}", z.x[LAYERS - 1]);
    }

    #[test]
    fn forks_are_deterministic_and_independent() {
        let (mut a, mut b) = (GaussianNoise::new(3), GaussianNoise::new(3));
        let (mut fa, mut fb) = (a.fork(), b.fork());
        let draw = |g: &mut GaussianNoise| (0..8).map(|_| g.next_normal()).collect::<Vec<_>>();
        assert_eq!(draw(&mut fa), draw(&mut fb));
        assert_ne!(draw(&mut a), draw(&mut fa));
    }
}
