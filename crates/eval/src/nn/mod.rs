//! A minimal neural-network toolkit for the FGD autoencoder and the emotion classifier: 1-d convolutions
//! (strided, padded, transposed), linear layers, LeakyReLU, hand-written backward passes, Adam, and a
//! seeded generator. f32, one sample at a time, batches split over threads in fixed chunks (deterministic).

mod adam;
pub mod layers;
mod net;
mod rng;

pub use adam::Adam;
pub use layers::Conv;
pub use net::{Layer, Net, Shape};
pub use rng::shuffle;

/// Mean squared error of `y` against `target` and its gradient `2 (y − target) / (n · scale)`, where the
/// loss is also divided by `scale` (the batch size, so a batch sums to its mean).
pub fn mse(y: &[f32], target: &[f32], scale: f32) -> (f64, Vec<f32>) {
    let n = y.len() as f32 * scale;
    let loss = y.iter().zip(target).map(|(a, b)| f64::from(a - b).powi(2)).sum::<f64>() / f64::from(n);
    (loss, y.iter().zip(target).map(|(a, b)| 2.0 * (a - b) / n).collect())
}

/// Softmax cross-entropy of logits `y` for class `label`, and its gradient `(softmax − onehot) / scale`.
pub fn cross_entropy(y: &[f32], label: usize, scale: f32) -> (f64, Vec<f32>) {
    let max = y.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exp: Vec<f64> = y.iter().map(|v| f64::from(v - max).exp()).collect();
    let sum: f64 = exp.iter().sum();
    let loss = (sum.ln() - f64::from(y[label] - max)) / f64::from(scale);
    let grad = exp
        .iter()
        .enumerate()
        .map(|(k, e)| ((e / sum) as f32 - if k == label { 1.0 } else { 0.0 }) / scale)
        .collect();
    (loss, grad)
}

#[cfg(test)]
mod gradcheck;
