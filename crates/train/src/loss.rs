//! The diffusion training loss of PEERS.md §B: t ~ U{0..T−1}, x_t = √ᾱ_t·x0 + √(1−ᾱ_t)·ε, and the
//! SmoothL1 (Huber, δ = 1) distance between x̂0 and x0, averaged over (features × frames) per sample and
//! then over the batch. The target includes the seed frames.

use diffusion::{GaussianNoise, Schedule};

/// x_t for clean motion `x0` and noise `eps` at timestep `t` (coefficients in f64, cast to f32 per
/// lookup as the peers' `_extract_into_tensor` does).
pub fn noisy(schedule: &Schedule, t: usize, x0: &[f32], eps: &[f32], x_t: &mut [f32]) {
    let a = schedule.sqrt_alphas_cumprod[t] as f32;
    let b = schedule.sqrt_one_minus_alphas_cumprod[t] as f32;
    for ((x, &x0), &e) in x_t.iter_mut().zip(x0).zip(eps) {
        *x = a * x0 + b * e;
    }
}

/// Draws ε into `eps` and builds x_t into `x_t`.
pub fn forward_process(
    schedule: &Schedule,
    t: usize,
    x0: &[f32],
    noise: &mut GaussianNoise,
    eps: &mut [f32],
    x_t: &mut [f32],
) {
    noise.fill(eps);
    noisy(schedule, t, x0, eps, x_t);
}

/// The loss over a batch of `batch` samples (`pred` and `target` of equal length, `batch` equal parts),
/// accumulated in f64, and its gradient with respect to `pred` into `grad`.
pub fn huber_loss(pred: &[f32], target: &[f32], batch: usize, grad: &mut [f32]) -> f64 {
    use rayon::prelude::*;
    let per_sample = pred.len() / batch;
    let scale = 1.0 / (per_sample * batch) as f64;
    let per_sample_loss: Vec<f64> = (
        pred.par_chunks_exact(per_sample),
        target.par_chunks_exact(per_sample),
        grad.par_chunks_exact_mut(per_sample),
    )
        .into_par_iter()
        .map(|(p, t, g)| {
            let mut sum = 0.0f64;
            for ((&p, &t), g) in p.iter().zip(t).zip(g.iter_mut()) {
                let diff = (p - t) as f64;
                sum += if diff.abs() < 1.0 { 0.5 * diff * diff } else { diff.abs() - 0.5 };
                *g = (diff.clamp(-1.0, 1.0) * scale) as f32;
            }
            sum / per_sample as f64
        })
        .collect();
    // Summed in sample order, so the loss does not depend on the thread count.
    per_sample_loss.iter().sum::<f64>() / batch as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huber_values_and_gradient() {
        let pred = [0.5f32, 3.0, 0.0, -2.0];
        let target = [0.0f32, 0.0, 0.0, 0.0];
        let mut g = [0.0f32; 4];
        let loss = huber_loss(&pred, &target, 2, &mut g);
        // sample 0: (0.125 + 2.5) / 2, sample 1: (0 + 1.5) / 2; mean over the batch.
        assert!((loss - (1.3125 + 0.75) / 2.0).abs() < 1e-12, "{loss}");
        assert_eq!(g, [0.125, 0.25, 0.0, -0.25]);
    }

    #[test]
    fn forward_process_uses_the_cosine_schedule() {
        let s = Schedule::cosine(1000);
        let mut x_t = [0.0f32; 2];
        noisy(&s, 499, &[1.0, 0.0], &[0.0, 1.0], &mut x_t);
        // PEERS.md §B: ᾱ_499 = 0.4938436.
        assert!(
            (x_t[0] as f64 - 0.4938436f64.sqrt()).abs() < 1e-6
                && (x_t[1] as f64 - 0.5061564f64.sqrt()).abs() < 1e-6
        );
    }
}
