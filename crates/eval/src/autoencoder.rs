//! The GENEA / Yoon et al. FGD embedding network (EVALUATION.md §1.2), trained here to reconstruct
//! z-normalised windows of joint positions.
//!
//! As in genea_numerical_evaluations `FGD/embedding_net.py`: encoder (`PoseEncoderConv`) Conv1d(dim→128,
//! k3) → LReLU → Conv1d(128→64, k3) → LReLU → Conv1d(64→64, k4, stride 2) → LReLU → Conv1d(64→32, k3) →
//! flatten → Linear 256 → Linear 128 → Linear `latent`; decoder (`PoseDecoderConv`) Linear latent→64 →
//! Linear 4·frames → reshape (4, frames) → ConvT(4→32, k3) → LReLU → ConvT(32→32, k3) → LReLU →
//! Conv(32→32, k3) → Conv(32→dim, k3). LReLU has slope 0.2. The fully connected parts have no activation:
//! GENEA writes `nn.LeakyReLU(True)` there, which sets the negative slope to `True` = 1, the identity.
//! Differences from GENEA: no batch normalisation (features do not depend on batch statistics or
//! train/eval mode), and the loss is the mean squared error (GENEA: L1 plus L1 of first differences).
//! Windows need at least 12 frames (the encoder's strided convolution).

use crate::nn::{mse, shuffle, Adam, Conv, Layer, Net};
use crate::{Error, Result};
use splitmix::SplitMix64;

/// LeakyReLU slope of every activation (GENEA's `LeakyReLU(0.2)`).
pub const SLOPE: f32 = 0.2;

/// Training settings (GENEA: Adam lr 5e-4, betas (0.5, 0.999), batch 64).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainOptions {
    pub epochs: usize,
    pub batch: usize,
    pub lr: f32,
    pub beta1: f32,
    /// Seeds the batch order (initialisation has its own seed, [`Autoencoder::genea`]).
    pub seed: u64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self { epochs: 50, batch: 64, lr: 5e-4, beta1: 0.5, seed: 0 }
    }
}

/// The autoencoder: one network whose first `encoder_layers` layers map a window to its latent vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Autoencoder {
    pub net: Net,
    pub encoder_layers: usize,
}

fn conv(cin: usize, cout: usize, kernel: usize, stride: usize) -> Conv {
    Conv { cin, cout, kernel, stride, padding: 0 }
}

impl Autoencoder {
    /// The GENEA topology for windows of `frames` frames of `dims` coordinates, initialised from `seed`.
    pub fn genea(dims: usize, frames: usize, latent: usize, seed: u64) -> Result<Self> {
        let (layers, encoder_layers) = Self::genea_layers(dims, frames, latent)?;
        Ok(Self { net: Net::new(layers, (dims, frames), seed)?, encoder_layers })
    }

    /// The GENEA layers and the encoder's length.
    pub fn genea_layers(dims: usize, frames: usize, latent: usize) -> Result<(Vec<Layer>, usize)> {
        let after_convs = (frames >= 12).then(|| (frames - 8) / 2 - 1).filter(|&t| t > 0);
        let (Some(t), true, true) = (after_convs, dims > 0, latent > 0) else {
            return Err(Error::input(
                "autoencoder",
                format!("needs windows of at least 12 frames and a positive size; got {frames} frames, {dims} dims, latent {latent}"),
            ));
        };
        let act = Layer::LeakyRelu { slope: SLOPE };
        let encoder = [
            Layer::Conv1d(conv(dims, 128, 3, 1)),
            act,
            Layer::Conv1d(conv(128, 64, 3, 1)),
            act,
            Layer::Conv1d(conv(64, 64, 4, 2)),
            act,
            Layer::Conv1d(conv(64, 32, 3, 1)),
            Layer::Linear { cin: 32 * t, cout: 256 },
            Layer::Linear { cin: 256, cout: 128 },
            Layer::Linear { cin: 128, cout: latent },
        ];
        let decoder = [
            Layer::Linear { cin: latent, cout: 64 },
            Layer::Linear { cin: 64, cout: 4 * frames },
            Layer::Reshape { channels: 4 },
            Layer::ConvTranspose1d(conv(4, 32, 3, 1)),
            act,
            Layer::ConvTranspose1d(conv(32, 32, 3, 1)),
            act,
            Layer::Conv1d(conv(32, 32, 3, 1)),
            Layer::Conv1d(conv(32, dims, 3, 1)),
        ];
        Ok((encoder.iter().chain(&decoder).copied().collect(), encoder.len()))
    }

    /// Window shape `(dims, frames)`.
    pub fn input_shape(&self) -> (usize, usize) {
        self.net.input_shape()
    }

    pub fn latent(&self) -> usize {
        self.net.shape_after(self.encoder_layers).0
    }

    /// The latent vector of one channel-major window (`dims × frames`).
    pub fn encode(&self, window: &[f32]) -> Vec<f32> {
        self.net.forward_range(window, 0..self.encoder_layers)
    }

    /// The reconstruction of one window.
    pub fn reconstruct(&self, window: &[f32]) -> Vec<f32> {
        self.net.forward_range(window, 0..self.net.layers().len())
    }

    /// Mean squared reconstruction error over `windows`.
    pub fn reconstruction_loss(&self, windows: &[Vec<f32>]) -> f64 {
        let inputs: Vec<&[f32]> = windows.iter().map(Vec::as_slice).collect();
        let scale = inputs.len().max(1) as f32;
        self.net.batch_gradient(&inputs, |i, y| mse(y, inputs[i], scale)).0
    }

    /// Trains on channel-major `windows` with Adam, shuffling each epoch from `opts.seed`; calls
    /// `on_epoch(epoch, mean training loss)` after each epoch and returns those losses.
    pub fn train(
        &mut self,
        windows: &[Vec<f32>],
        opts: &TrainOptions,
        on_epoch: &mut dyn FnMut(usize, f64),
    ) -> Result<Vec<f64>> {
        let (dims, frames) = self.input_shape();
        let lr_ok = opts.lr.is_finite() && opts.lr > 0.0 && (0.0..1.0).contains(&opts.beta1);
        if windows.is_empty() || opts.batch == 0 || !lr_ok || windows.iter().any(|w| w.len() != dims * frames)
        {
            return Err(Error::input(
                "autoencoder training",
                format!(
                    "needs windows of {dims} × {frames} values, a positive batch size and learning rate, \
                     beta1 in [0, 1); got {} windows, batch {}, lr {}, beta1 {}",
                    windows.len(),
                    opts.batch,
                    opts.lr,
                    opts.beta1
                ),
            ));
        }
        let mut adam = Adam::new(self.net.params.len(), opts.lr, opts.beta1, 0.999);
        let mut rng = SplitMix64::new(opts.seed);
        let mut order: Vec<usize> = (0..windows.len()).collect();
        let mut losses = Vec::with_capacity(opts.epochs);
        for epoch in 0..opts.epochs {
            shuffle(&mut rng, &mut order);
            let mut total = 0.0;
            for batch in order.chunks(opts.batch) {
                let inputs: Vec<&[f32]> = batch.iter().map(|&i| windows[i].as_slice()).collect();
                let scale = inputs.len() as f32;
                let (loss, grad) = self.net.batch_gradient(&inputs, |i, y| mse(y, inputs[i], scale));
                adam.step(&mut self.net.params, &grad);
                total += loss * batch.len() as f64;
            }
            let mean = total / windows.len() as f64;
            if !mean.is_finite() {
                return Err(Error::Numeric(format!(
                    "autoencoder training diverged in epoch {} (loss {mean}); lower the learning rate",
                    epoch + 1
                )));
            }
            tracing::debug!("autoencoder epoch {}: loss {mean:.5}", epoch + 1);
            on_epoch(epoch, mean);
            losses.push(mean);
        }
        Ok(losses)
    }
}

/// Frame-major windows (`count × frames × width`, as [`crate::windows::Normaliser::windows`] makes them)
/// as channel-major f32 windows (`width × frames` each).
pub fn channel_major(windows: &[f64], frames: usize, width: usize) -> Vec<Vec<f32>> {
    windows
        .chunks_exact(frames * width)
        .map(|w| (0..width).flat_map(|c| (0..frames).map(move |t| w[t * width + c] as f32)).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn genea_shapes() {
        let ae = Autoencoder::genea(39, 30, 32, 0).unwrap();
        assert_eq!(ae.latent(), 32);
        // GENEA's flatten size for 30 frames is 320.
        assert_eq!(ae.net.layers()[7], Layer::Linear { cin: 320, cout: 256 });
        assert_eq!(ae.net.shape_after(ae.net.layers().len()), (39, 30));
        assert!(Autoencoder::genea(39, 11, 32, 0).is_err());
        assert!(Autoencoder::genea(39, 34, 0, 0).is_err());
    }

    #[test]
    fn layout_conversion() {
        // Two frames of three coordinates: frame-major [t0c0 t0c1 t0c2 t1c0 ..] → channel-major.
        let w = channel_major(&[0.0, 1.0, 2.0, 10.0, 11.0, 12.0], 2, 3);
        assert_eq!(w, vec![vec![0.0, 10.0, 1.0, 11.0, 2.0, 12.0]]);
    }

    #[test]
    fn training_lowers_the_loss_deterministically() {
        let mut rng = SplitMix64::new(3);
        let windows: Vec<Vec<f32>> = (0..24)
            .map(|_| {
                let (a, p) = (rng.symmetric_f32(1.0), rng.symmetric_f32(3.0));
                (0..2).flat_map(|c| (0..16).map(move |t| a * (0.4 * t as f32 + p + c as f32).sin())).collect()
            })
            .collect();
        let opts = TrainOptions { epochs: 30, batch: 8, lr: 2e-3, ..TrainOptions::default() };
        let mut ae = Autoencoder::genea(2, 16, 4, 1).unwrap();
        let before = ae.reconstruction_loss(&windows);
        let losses = ae.train(&windows, &opts, &mut |_, _| {}).unwrap();
        let after = ae.reconstruction_loss(&windows);
        assert!(after < 0.5 * before, "loss {before} → {after}");
        let mut again = Autoencoder::genea(2, 16, 4, 1).unwrap();
        assert_eq!(again.train(&windows, &opts, &mut |_, _| {}).unwrap(), losses);
        assert_eq!(again, ae);
        let bad = TrainOptions { lr: f32::NAN, ..opts };
        assert!(again.train(&windows, &bad, &mut |_, _| {}).is_err());
        let diverging = TrainOptions { lr: 1e30, epochs: 3, ..opts };
        let err = again.train(&windows, &diverging, &mut |_, _| {});
        assert!(err.is_err_and(|e| e.to_string().contains("diverged")));
    }
}
