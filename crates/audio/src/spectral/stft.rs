//! Centered, zero-padded short-time Fourier transform with a periodic Hann window.

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// Frames of a centered STFT of `n_samples` samples: `1 + n_samples / hop`.
pub fn n_frames(n_samples: usize, hop: usize) -> usize {
    1 + n_samples / hop.max(1)
}

/// scipy's `get_window('hann', n, fftbins=True)` evaluated the way scipy does it
/// (`0.5 + 0.5·cos(linspace(−π, π, n+1))`, last point dropped), so it equals librosa's window bit for bit.
pub fn hann_periodic(n: usize) -> Vec<f64> {
    let step = (std::f64::consts::PI + std::f64::consts::PI) / n as f64;
    (0..n).map(|i| 0.5 + 0.5 * (i as f64 * step - std::f64::consts::PI).cos()).collect()
}

/// Power spectra of single frames of a centered STFT (`center=True`, zero padding of `n_fft/2`).
pub struct PowerStft {
    n_fft: usize,
    hop: usize,
    window: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl PowerStft {
    /// `n_fft` ≥ 2 and `hop` ≥ 1 (smaller values are raised to these).
    pub fn new(n_fft: usize, hop: usize) -> Self {
        let n_fft = n_fft.max(2);
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n_fft);
        Self {
            n_fft,
            hop: hop.max(1),
            window: hann_periodic(n_fft),
            input: fft.make_input_vec(),
            spectrum: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
        }
    }

    /// Writes `|X_t[k]|²` for k in 0..=n_fft/2 into `power` (length `n_fft/2 + 1`). Frame `t` starts at
    /// sample `t·hop − n_fft/2`; samples outside the signal are zero.
    pub fn frame_power(&mut self, y: &[f32], t: usize, power: &mut [f64]) {
        self.power_at(y, (t * self.hop) as isize - (self.n_fft / 2) as isize, power);
    }

    /// The power spectrum of the windowed `n_fft` samples from `start` (may be negative or run past the
    /// end: those samples are zero).
    pub fn power_at(&mut self, y: &[f32], start: isize, power: &mut [f64]) {
        for (i, (dst, &w)) in self.input.iter_mut().zip(&self.window).enumerate() {
            let idx = start + i as isize;
            let x = if idx >= 0 && (idx as usize) < y.len() { y[idx as usize] as f64 } else { 0.0 };
            *dst = w * x;
        }
        self.fft
            .process_with_scratch(&mut self.input, &mut self.spectrum, &mut self.scratch)
            .expect("buffer lengths come from the plan");
        for (p, c) in power.iter_mut().zip(&self.spectrum) {
            *p = c.re * c.re + c.im * c.im;
        }
    }
}
