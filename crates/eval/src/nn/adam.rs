//! The Adam optimiser (Kingma & Ba) over a flat parameter vector, as `torch.optim.Adam` without weight decay.

#[derive(Debug, Clone)]
pub struct Adam {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    steps: i32,
}

impl Adam {
    /// GENEA's autoencoder settings are `lr 5e-4, betas (0.5, 0.999)`.
    pub fn new(params: usize, lr: f32, beta1: f32, beta2: f32) -> Self {
        Self { lr, beta1, beta2, eps: 1e-8, m: vec![0.0; params], v: vec![0.0; params], steps: 0 }
    }

    /// One update of `params` along `grad` (same length as at construction).
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        self.steps += 1;
        let c1 = 1.0 - self.beta1.powi(self.steps);
        let c2 = 1.0 - self.beta2.powi(self.steps);
        for ((p, g), (m, v)) in params.iter_mut().zip(grad).zip(self.m.iter_mut().zip(&mut self.v)) {
            *m = self.beta1 * *m + (1.0 - self.beta1) * g;
            *v = self.beta2 * *v + (1.0 - self.beta2) * g * g;
            *p -= self.lr * (*m / c1) / ((*v / c2).sqrt() + self.eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_lr_and_minimises_a_quadratic() {
        let mut adam = Adam::new(1, 0.1, 0.9, 0.999);
        let mut p = [1.0f32];
        adam.step(&mut p, &[2.0]);
        assert!((p[0] - 0.9).abs() < 1e-6, "{}", p[0]);
        for _ in 0..500 {
            let g = [2.0 * (p[0] - 3.0)];
            adam.step(&mut p, &g);
        }
        assert!((p[0] - 3.0).abs() < 1e-2, "{}", p[0]);
    }
}
