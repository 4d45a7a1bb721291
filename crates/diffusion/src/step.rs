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
            return Err(Error::Eta(eta));
        }
        Ok(Self::Ddim { eta })
    }
}

/// A network that predicts x̂0 from x_t.
pub trait Denoiser {
    type Error;
    /// Writes x̂0 for `x_t` into `x0`. `t_model` is the step of the schedule the network was trained on
    /// (0..1000 for the published checkpoints), already mapped through a respaced schedule.
    fn predict_x0(&mut self, x_t: &[f32], t_model: usize, x0: &mut [f32]) -> Result<(), Self::Error>;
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

/// Runs the reverse process over every step of `schedule` from x_T ~ N(0, I) and returns x_0, or the
/// denoiser's first error. `len` is the number of elements of one sample; `on_step` is called after
/// each step with the number of steps done (for a progress bar). Buffers are allocated once.
pub fn sample<D: Denoiser>(
    schedule: &Schedule,
    sampler: Sampler,
    len: usize,
    rng: &mut GaussianNoise,
    denoiser: &mut D,
    mut on_step: impl FnMut(usize),
) -> Result<Vec<f32>, D::Error> {
    let mut x = vec![0f32; len];
    rng.fill(&mut x);
    let (mut x0, mut noise, mut next) = (vec![0f32; len], vec![0f32; len], vec![0f32; len]);
    for (done, t) in (0..schedule.len()).rev().enumerate() {
        denoiser.predict_x0(&x, schedule.timestep_map[t], &mut x0)?;
        let needs_noise = t > 0 && !matches!(sampler, Sampler::Ddim { eta } if eta == 0.0);
        if needs_noise {
            rng.fill(&mut noise);
        }
        match sampler {
            Sampler::Ddpm => ddpm_step(schedule, t, &x, &x0, &noise, &mut next),
            Sampler::Ddim { eta } => ddim_step(schedule, t, eta, &x, &x0, &noise, &mut next),
        }
        std::mem::swap(&mut x, &mut next);
        on_step(done + 1);
    }
    Ok(x)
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

    /// A denoiser that always predicts the same x̂0: the reverse process must end there.
    struct Constant(Vec<f32>, Vec<usize>);
    impl Denoiser for Constant {
        type Error = std::convert::Infallible;
        fn predict_x0(&mut self, _x_t: &[f32], t: usize, x0: &mut [f32]) -> Result<(), Self::Error> {
            self.1.push(t);
            x0.copy_from_slice(&self.0);
            Ok(())
        }
    }

    #[test]
    fn loops_reach_the_predicted_x0_and_call_mapped_steps() {
        let target: Vec<f32> = (0..32).map(|i| (i as f32 * 0.37).sin()).collect();
        let full = Schedule::cosine(1000);
        for (steps, sampler) in
            [(1000, Sampler::Ddpm), (50, Sampler::ddim(0.0).unwrap()), (20, Sampler::Ddpm)]
        {
            let s = full.with_steps(steps).unwrap();
            let mut model = Constant(target.clone(), vec![]);
            let mut calls = 0;
            let out =
                sample(&s, sampler, 32, &mut GaussianNoise::new(1), &mut model, |_| calls += 1).unwrap();
            assert_eq!(calls, steps);
            assert_eq!(model.1.first(), s.timestep_map.last());
            assert_eq!(model.1.last(), Some(&0));
            assert!(max_abs_diff(&out, &target) < 1e-5, "{sampler:?} x{steps}");
        }
    }

    /// A denoiser whose x̂0 follows x_t, so the noise drawn along the way reaches the result.
    struct Shrink;
    impl Denoiser for Shrink {
        type Error = std::convert::Infallible;
        fn predict_x0(&mut self, x_t: &[f32], _t: usize, x0: &mut [f32]) -> Result<(), Self::Error> {
            x0.iter_mut().zip(x_t).for_each(|(o, x)| *o = 0.5 * x);
            Ok(())
        }
    }

    #[test]
    fn one_seed_repeats_two_seeds_differ() {
        let s = Schedule::cosine(1000).with_steps(10).unwrap();
        for sampler in [Sampler::Ddpm, Sampler::ddim(0.0).unwrap(), Sampler::ddim(1.0).unwrap()] {
            let run =
                |seed| sample(&s, sampler, 8, &mut GaussianNoise::new(seed), &mut Shrink, |_| {}).unwrap();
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
