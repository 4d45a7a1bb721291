use crate::{Error, GaussianNoise, Schedule};

/// How to walk the reverse process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampler {
    /// Ancestral sampling with the fixed-small posterior variance (the peers' `p_sample_loop`).
    Ddpm,
    /// DDIM; `eta` 0 is deterministic, 1 has DDPM-like noise.
    Ddim { eta: f64 },
}

impl Sampler {
    pub fn ddim(eta: f64) -> Result<Self, Error> {
        if !(0.0..=1.0).contains(&eta) {
            return Err(Error::InvalidSetting {
                name: "eta",
                value: eta.to_string(),
                expected: "a number from 0 to 1".into(),
            });
        }
        Ok(Self::Ddim { eta })
    }

    /// `ddpm` or `ddim`, as the command line and the service name the samplers.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ddpm => "ddpm",
            Self::Ddim { .. } => "ddim",
        }
    }

    /// DDIM's η (DDPM has none: 0).
    pub fn eta(self) -> f64 {
        match self {
            Self::Ddpm => 0.0,
            Self::Ddim { eta } => eta,
        }
    }
}

/// Classifier-free guidance as the paper writes it: x̂0 = γ·G(c) + (1 − γ)·G(c∅), written into `cond`.
pub fn guide(cond: &mut [f32], uncond: &[f32], gamma: f32) {
    for (c, u) in cond.iter_mut().zip(uncond) {
        *c = gamma * *c + (1.0 - gamma) * u;
    }
}

/// One ancestral step from schedule step `t`: x_{t−1} = c1·x̂0 + c2·x_t + 1[t>0]·exp(½·logvar)·z.
/// f32 arithmetic with f32 coefficients, the order the peers' sampler uses.
pub fn ddpm_step(s: &Schedule, t: usize, x_t: &[f32], x0: &[f32], noise: &[f32], out: &mut [f32]) {
    let c1 = s.posterior_mean_coef1[t] as f32;
    let c2 = s.posterior_mean_coef2[t] as f32;
    let std = if t == 0 { 0.0 } else { (0.5 * s.posterior_log_variance_clipped[t] as f32).exp() };
    for i in 0..out.len() {
        let mean = c1 * x0[i] + c2 * x_t[i];
        out[i] = mean + std * noise[i];
    }
}

/// One DDIM step from schedule step `t` with the given η (guided-diffusion's `ddim_sample`).
pub fn ddim_step(s: &Schedule, t: usize, eta: f64, x_t: &[f32], x0: &[f32], noise: &[f32], out: &mut [f32]) {
    let recip = s.sqrt_recip_alphas_cumprod[t] as f32;
    let recipm1 = s.sqrt_recipm1_alphas_cumprod[t] as f32;
    let ab = s.alphas_cumprod[t] as f32;
    let ab_prev = s.alphas_cumprod_prev[t] as f32;
    let sigma = eta as f32 * ((1.0 - ab_prev) / (1.0 - ab)).sqrt() * (1.0 - ab / ab_prev).sqrt();
    let eps_coef = (1.0 - ab_prev - sigma * sigma).sqrt();
    let noise_coef = if t == 0 { 0.0 } else { sigma };
    for i in 0..out.len() {
        let eps = (recip * x_t[i] - x0[i]) / recipm1;
        out[i] = x0[i] * ab_prev.sqrt() + eps_coef * eps + noise_coef * noise[i];
    }
}

/// The reverse process over every step of a schedule, one step at a time: it gives the step to
/// take and x_t, the caller runs its network and hands back x̂0, so the caller owns the loop:
///
/// ```
/// # use diffusion::{GaussianNoise, Reverse, Sampler, Schedule};
/// # let schedule = Schedule::cosine(1000).with_steps(10).unwrap();
/// # let mut rng = GaussianNoise::new(1);
/// let mut reverse = Reverse::new(&schedule, Sampler::Ddpm, 8, &mut rng);
/// let mut x0 = vec![0f32; 8];
/// while let Some(t_model) = reverse.timestep() {
///     // x̂0 of the network at `t_model` for `reverse.x_t()`; here it shrinks x_t.
///     x0.iter_mut().zip(reverse.x_t()).for_each(|(o, x)| *o = 0.5 * x);
///     reverse.step(&x0, &mut rng);
/// }
/// let x_0: Vec<f32> = reverse.into_sample();
/// ```
///
/// x_T and each step's noise are drawn from the caller's `rng` in the order the peers' sampler draws
/// them (none at the last step, none for deterministic DDIM). Buffers are allocated once.
pub struct Reverse<'s> {
    schedule: &'s Schedule,
    sampler: Sampler,
    /// Steps of the schedule not taken yet; the next one is step `left − 1`.
    left: usize,
    x: Vec<f32>,
    noise: Vec<f32>,
    next: Vec<f32>,
}

impl<'s> Reverse<'s> {
    /// Starts from x_T ~ N(0, I) of `len` elements (one sample, any layout).
    pub fn new(schedule: &'s Schedule, sampler: Sampler, len: usize, rng: &mut GaussianNoise) -> Self {
        let mut x = vec![0f32; len];
        rng.fill(&mut x);
        Self { schedule, sampler, left: schedule.len(), x, noise: vec![0f32; len], next: vec![0f32; len] }
    }

    /// The model step of the next reverse step (the step of the schedule the network was trained on,
    /// 0..1000 for the published checkpoints, mapped through a respaced schedule), or `None` when
    /// every step has been taken.
    pub fn timestep(&self) -> Option<usize> {
        self.left.checked_sub(1).map(|t| self.schedule.timestep_map[t])
    }

    /// The current sample x_t.
    pub fn x_t(&self) -> &[f32] {
        &self.x
    }

    /// Steps taken so far.
    pub fn steps_done(&self) -> usize {
        self.schedule.len() - self.left
    }

    /// Takes the next step with the network's `x0` for [`Reverse::x_t`].
    ///
    /// # Panics
    /// When every step has been taken, or `x0` is not as long as the sample.
    pub fn step(&mut self, x0: &[f32], rng: &mut GaussianNoise) {
        let t = self.left.checked_sub(1).expect("a step after the last");
        assert_eq!(x0.len(), self.x.len(), "x̂0 of another length than the sample");
        let needs_noise = t > 0 && !matches!(self.sampler, Sampler::Ddim { eta } if eta == 0.0);
        if needs_noise {
            rng.fill(&mut self.noise);
        }
        match self.sampler {
            Sampler::Ddpm => ddpm_step(self.schedule, t, &self.x, x0, &self.noise, &mut self.next),
            Sampler::Ddim { eta } => {
                ddim_step(self.schedule, t, eta, &self.x, x0, &self.noise, &mut self.next)
            }
        }
        std::mem::swap(&mut self.x, &mut self.next);
        self.left = t;
    }

    /// x_0, once every step has been taken (x_t of the steps taken so far otherwise).
    pub fn into_sample(self) -> Vec<f32> {
        self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fileio::{fixture, Npz};

    /// Per-sample rows of the golden batch: (x_t, x̂0, noise) slices of one sample.
    fn rows(npz: &mut Npz, name: &str) -> Vec<Vec<f32>> {
        let a = npz.array::<f32>(name).unwrap();
        (0..a.rows()).map(|i| a.row(i).to_vec()).collect()
    }

    fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn ddpm_step_matches_golden() {
        let Some(path) = fixture("golden/diffusion_p_sample_T1000.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let ts = npz.array::<usize>("t").unwrap().data;
        assert_eq!(ts, vec![999, 500, 1, 0]);
        let (x_t, x0, noise, want) = (
            rows(&mut npz, "x_t"),
            rows(&mut npz, "model_x0hat"),
            rows(&mut npz, "noise"),
            rows(&mut npz, "sample"),
        );
        let s = Schedule::cosine(1000);
        for (b, &t) in ts.iter().enumerate() {
            let mut out = vec![0f32; x_t[b].len()];
            ddpm_step(&s, t, &x_t[b], &x0[b], &noise[b], &mut out);
            let d = max_abs_diff(&out, &want[b]);
            assert!(d <= 2e-6, "t={t}: max |Δ| {d}");
        }
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn ddim_step_matches_golden_for_both_etas() {
        let Some(path) = fixture("golden/diffusion_ddim50_step.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let ts = npz.array::<usize>("t_respaced").unwrap().data;
        let called = npz.array::<usize>("model_called_with_t").unwrap().data;
        let s = Schedule::cosine(1000).with_steps(50).unwrap();
        assert_eq!(ts.iter().map(|&t| s.timestep_map[t]).collect::<Vec<_>>(), called);
        let (x_t, x0, noise) =
            (rows(&mut npz, "x_t"), rows(&mut npz, "model_x0hat"), rows(&mut npz, "noise"));
        for (eta, key) in [(0.0, "sample_eta0"), (1.0, "sample_eta1")] {
            let want = rows(&mut npz, key);
            for (b, &t) in ts.iter().enumerate() {
                let mut out = vec![0f32; x_t[b].len()];
                ddim_step(&s, t, eta, &x_t[b], &x0[b], &noise[b], &mut out);
                let d = max_abs_diff(&out, &want[b]);
                let tol = match t {
                    0 => 0.0,
                    1 => 1e-3,
                    _ => 1e-5,
                };
                assert!(d <= tol, "eta={eta} t={t}: max |Δ| {d} > {tol}");
            }
        }
    }

    /// The caller's loop: `x0_of(x_t, t_model, x0)` stands for the network.
    fn sample(
        s: &Schedule,
        sampler: Sampler,
        len: usize,
        rng: &mut GaussianNoise,
        mut x0_of: impl FnMut(&[f32], usize, &mut [f32]),
    ) -> Vec<f32> {
        let mut reverse = Reverse::new(s, sampler, len, rng);
        let mut x0 = vec![0f32; len];
        while let Some(t_model) = reverse.timestep() {
            x0_of(reverse.x_t(), t_model, &mut x0);
            reverse.step(&x0, rng);
        }
        assert_eq!(reverse.steps_done(), s.len());
        reverse.into_sample()
    }

    #[test]
    fn loops_reach_the_predicted_x0_and_call_mapped_steps() {
        let target: Vec<f32> = (0..32).map(|i| (i as f32 * 0.37).sin()).collect();
        let full = Schedule::cosine(1000);
        for (steps, sampler) in
            [(1000, Sampler::Ddpm), (50, Sampler::ddim(0.0).unwrap()), (20, Sampler::Ddpm)]
        {
            let s = full.with_steps(steps).unwrap();
            // A network that always predicts the same x̂0: the reverse process must end there.
            let mut called = vec![];
            let out = sample(&s, sampler, 32, &mut GaussianNoise::new(1), |_, t, x0| {
                called.push(t);
                x0.copy_from_slice(&target);
            });
            assert_eq!(called.len(), steps);
            assert_eq!(called.first(), s.timestep_map.last());
            assert_eq!(called.last(), Some(&0));
            assert!(max_abs_diff(&out, &target) < 1e-5, "{sampler:?} x{steps}");
        }
    }

    /// A network whose x̂0 follows x_t, so the noise drawn along the way reaches the result.
    fn shrink(x_t: &[f32], _t: usize, x0: &mut [f32]) {
        x0.iter_mut().zip(x_t).for_each(|(o, x)| *o = 0.5 * x);
    }

    #[test]
    fn one_seed_repeats_two_seeds_differ() {
        let s = Schedule::cosine(1000).with_steps(10).unwrap();
        for sampler in [Sampler::Ddpm, Sampler::ddim(0.0).unwrap(), Sampler::ddim(1.0).unwrap()] {
            let run = |seed| sample(&s, sampler, 8, &mut GaussianNoise::new(seed), shrink);
            assert_eq!(run(3), run(3), "{sampler:?}");
            assert_ne!(run(3), run(4), "{sampler:?}");
        }
    }

    #[test]
    fn guidance_one_is_conditional_and_other_values_blend() {
        let (cond, uncond) = (vec![1.0f32, 2.0, -1.0], vec![0.0f32, 4.0, 1.0]);
        let mut g1 = cond.clone();
        guide(&mut g1, &uncond, 1.0);
        assert_eq!(g1, cond);
        let mut g3 = cond.clone();
        guide(&mut g3, &uncond, 3.0);
        assert_eq!(g3, vec![3.0, -2.0, -5.0]);
        assert!(Sampler::ddim(1.5).is_err());
    }
}
