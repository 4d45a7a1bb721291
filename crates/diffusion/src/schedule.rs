use crate::Error;

/// A β schedule and every quantity the sampler derives from it, in f64 (as DiffuseStyleGesture keeps
/// them; OHGesture's f32 copy differs only in rounding). Index i is the schedule's own step; for a
/// respaced schedule `timestep_map[i]` is the step of the original schedule the denoiser is told.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub betas: Vec<f64>,
    pub alphas_cumprod: Vec<f64>,
    pub alphas_cumprod_prev: Vec<f64>,
    pub alphas_cumprod_next: Vec<f64>,
    pub sqrt_alphas_cumprod: Vec<f64>,
    pub sqrt_one_minus_alphas_cumprod: Vec<f64>,
    pub log_one_minus_alphas_cumprod: Vec<f64>,
    pub sqrt_recip_alphas_cumprod: Vec<f64>,
    pub sqrt_recipm1_alphas_cumprod: Vec<f64>,
    /// β_t (1 − ᾱ_{t−1}) / (1 − ᾱ_t): the "fixed small" variance of q(x_{t−1} | x_t, x0).
    pub posterior_variance: Vec<f64>,
    /// log of the posterior variance with step 0 (variance 0) replaced by step 1's value.
    pub posterior_log_variance_clipped: Vec<f64>,
    /// Coefficient of x0 in the posterior mean: β_t √ᾱ_{t−1} / (1 − ᾱ_t).
    pub posterior_mean_coef1: Vec<f64>,
    /// Coefficient of x_t in the posterior mean: (1 − ᾱ_{t−1}) √α_t / (1 − ᾱ_t).
    pub posterior_mean_coef2: Vec<f64>,
    pub timestep_map: Vec<usize>,
}

impl Schedule {
    /// The cosine schedule of Nichol & Dhariwal over `steps` steps:
    /// β_i = min(1 − ᾱ((i+1)/T) / ᾱ(i/T), 0.999) with ᾱ(s) = cos²((s + 0.008)/1.008 · π/2).
    pub fn cosine(steps: usize) -> Self {
        let alpha_bar = |s: f64| ((s + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
        let t = steps as f64;
        let betas =
            (0..steps).map(|i| (1.0 - alpha_bar((i + 1) as f64 / t) / alpha_bar(i as f64 / t)).min(0.999));
        Self::from_betas(betas.collect(), (0..steps).collect())
    }

    /// Derives every coefficient from `betas` (one per step) and the map to the denoiser's steps.
    pub fn from_betas(betas: Vec<f64>, timestep_map: Vec<usize>) -> Self {
        assert_eq!(betas.len(), timestep_map.len(), "one denoiser step per β");
        let n = betas.len();
        let alphas: Vec<f64> = betas.iter().map(|b| 1.0 - b).collect();
        let alphas_cumprod: Vec<f64> = alphas
            .iter()
            .scan(1.0, |acc, a| {
                *acc *= a;
                Some(*acc)
            })
            .collect();
        let prev: Vec<f64> = std::iter::once(1.0).chain(alphas_cumprod[..n - 1].iter().copied()).collect();
        let next: Vec<f64> = alphas_cumprod[1..].iter().copied().chain(std::iter::once(0.0)).collect();
        let map = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
        let posterior_variance = map(&|i| betas[i] * (1.0 - prev[i]) / (1.0 - alphas_cumprod[i]));
        let first_logged = if n > 1 { posterior_variance[1] } else { posterior_variance[0] };
        let posterior_log_variance_clipped =
            map(&|i| if i == 0 { first_logged.ln() } else { posterior_variance[i].ln() });
        Self {
            alphas_cumprod_next: next,
            sqrt_alphas_cumprod: map(&|i| alphas_cumprod[i].sqrt()),
            sqrt_one_minus_alphas_cumprod: map(&|i| (1.0 - alphas_cumprod[i]).sqrt()),
            log_one_minus_alphas_cumprod: map(&|i| (1.0 - alphas_cumprod[i]).ln()),
            sqrt_recip_alphas_cumprod: map(&|i| (1.0 / alphas_cumprod[i]).sqrt()),
            sqrt_recipm1_alphas_cumprod: map(&|i| (1.0 / alphas_cumprod[i] - 1.0).sqrt()),
            posterior_mean_coef1: map(&|i| betas[i] * prev[i].sqrt() / (1.0 - alphas_cumprod[i])),
            posterior_mean_coef2: map(&|i| (1.0 - prev[i]) * alphas[i].sqrt() / (1.0 - alphas_cumprod[i])),
            posterior_variance,
            posterior_log_variance_clipped,
            alphas_cumprod_prev: prev,
            alphas_cumprod,
            betas,
            timestep_map,
        }
    }

    /// Number of reverse steps.
    pub fn len(&self) -> usize {
        self.betas.len()
    }

    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }

    /// The schedule restricted to `use_steps` (sorted, of this schedule's steps), with the β of each kept
    /// step chosen so that ᾱ is unchanged there (guided-diffusion's `SpacedDiffusion`).
    pub fn respaced(&self, use_steps: &[usize]) -> Self {
        let mut last = 1.0;
        let (mut betas, mut map) = (Vec::new(), Vec::new());
        for (i, &ac) in self.alphas_cumprod.iter().enumerate() {
            if use_steps.binary_search(&i).is_ok() {
                betas.push(1.0 - ac / last);
                last = ac;
                map.push(self.timestep_map[i]);
            }
        }
        Self::from_betas(betas, map)
    }

    /// The schedule to sample with in `steps` steps: itself for all of them, else respaced.
    pub fn with_steps(&self, steps: usize) -> Result<Self, Error> {
        if steps == 0 || steps > self.len() {
            return Err(Error::InvalidSetting {
                name: "steps",
                value: steps.to_string(),
                expected: format!("1 to {}, the steps of the schedule", self.len()),
            });
        }
        Ok(if steps == self.len() {
            self.clone()
        } else {
            self.respaced(&space_timesteps(self.len(), steps))
        })
    }
}

/// Which of `total` steps to keep for `count` sampling steps, sorted. Like guided-diffusion's
/// `space_timesteps`: the `"ddimN"` rule (an integer stride from 0 that gives exactly N steps) when one
/// exists, else N steps spread evenly from 0 to total − 1 (its single-section rule).
pub fn space_timesteps(total: usize, count: usize) -> Vec<usize> {
    assert!((1..=total).contains(&count), "count {count} outside 1..={total}");
    if let Some(stride) = (1..total).find(|&s| total.div_ceil(s) == count) {
        return (0..total).step_by(stride).collect();
    }
    if count == 1 {
        return vec![0];
    }
    let frac_stride = (total - 1) as f64 / (count - 1) as f64;
    let mut steps: Vec<usize> = (0..count).map(|i| (i as f64 * frac_stride).round() as usize).collect();
    steps.dedup();
    steps
}

#[cfg(test)]
mod tests {
    use super::*;
    use fileio::{fixture, Npz};

    fn assert_rel(name: &str, ours: &[f64], golden: &[f64], rtol: f64) {
        assert_eq!(ours.len(), golden.len(), "{name}: length");
        for (i, (a, b)) in ours.iter().zip(golden).enumerate() {
            let tol = rtol * b.abs().max(1e-300);
            assert!((a - b).abs() <= tol, "{name}[{i}]: {a} vs golden {b}");
        }
    }

    fn fields(s: &Schedule) -> Vec<(&'static str, &[f64])> {
        vec![
            ("betas", &s.betas),
            ("alphas_cumprod", &s.alphas_cumprod),
            ("alphas_cumprod_prev", &s.alphas_cumprod_prev),
            ("alphas_cumprod_next", &s.alphas_cumprod_next),
            ("sqrt_alphas_cumprod", &s.sqrt_alphas_cumprod),
            ("sqrt_one_minus_alphas_cumprod", &s.sqrt_one_minus_alphas_cumprod),
            ("log_one_minus_alphas_cumprod", &s.log_one_minus_alphas_cumprod),
            ("sqrt_recip_alphas_cumprod", &s.sqrt_recip_alphas_cumprod),
            ("sqrt_recipm1_alphas_cumprod", &s.sqrt_recipm1_alphas_cumprod),
            ("posterior_variance", &s.posterior_variance),
            ("posterior_log_variance_clipped", &s.posterior_log_variance_clipped),
            ("posterior_mean_coef1", &s.posterior_mean_coef1),
            ("posterior_mean_coef2", &s.posterior_mean_coef2),
        ]
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn cosine_schedule_matches_golden() {
        let Some(path) = fixture("golden/diffusion_cosine_schedule_T1000.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let s = Schedule::cosine(1000);
        for (name, ours) in fields(&s) {
            // posterior_variance[0] is exactly 0; everything else is compared relatively.
            assert_rel(name, ours, &npz.array::<f64>(name).unwrap().data, 1e-12);
            let golden32 = npz.array::<f32>(&format!("{name}_f32")).unwrap().data;
            for (i, (a, b)) in ours.iter().zip(&golden32).enumerate() {
                let a = *a as f32;
                assert!(a == *b || (a.to_bits() as i64 - b.to_bits() as i64).abs() <= 1, "{name}_f32[{i}]");
            }
        }
        let map = npz.array::<usize>("timestep_map").unwrap().data;
        assert_eq!(s.timestep_map, map);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn ddim50_respacing_matches_golden() {
        let Some(path) = fixture("golden/diffusion_ddim50_step.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let s = Schedule::cosine(1000).with_steps(50).unwrap();
        assert_eq!(s.timestep_map, npz.array::<usize>("timestep_map").unwrap().data);
        for (name, ours) in fields(&s) {
            assert_rel(name, ours, &npz.array::<f64>(&format!("ddim50_{name}")).unwrap().data, 1e-12);
        }
    }

    #[test]
    fn spacing_rules() {
        assert_eq!(space_timesteps(1000, 50), (0..1000).step_by(20).collect::<Vec<_>>());
        assert_eq!(space_timesteps(1000, 1000), (0..1000).collect::<Vec<_>>());
        // No integer stride gives 600 steps: even spread, first and last kept.
        let s = space_timesteps(1000, 600);
        assert_eq!((s.len(), s[0], s[599]), (600, 0, 999));
        assert!(s.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(space_timesteps(1000, 1), vec![0]);
    }

    #[test]
    fn bad_step_counts_are_errors() {
        let s = Schedule::cosine(1000);
        assert_eq!(s.with_steps(0).unwrap_err().setting(), "steps");
        let err = s.with_steps(1001).unwrap_err().to_string();
        assert_eq!(err, "steps 1001: expected 1 to 1000, the steps of the schedule");
    }
}
