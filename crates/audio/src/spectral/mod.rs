//! librosa-exact spectral features, computed in f64 (librosa's own f32 path computes the FFT in f64 and
//! rounds; an f64 port meets both its float32 and float64 goldens).
//!
//! Conventions (librosa 0.11 defaults): a periodic Hann window, `center=True` with zero padding of
//! `n_fft / 2` on both sides, so a signal of `n` samples gives `1 + n / hop` frames; power spectra
//! (`|X|²`); Slaney mel scale with Slaney area normalisation; `power_to_db` with ref 1, amin 1e-10 and an
//! optional top_db clip; MFCC as the orthonormal DCT-II of the dB mel spectrogram.
//!
//! Every spectrogram is a [`Matrix`] of shape (bins, frames), C order, as librosa returns it.

mod mel;
mod stft;

pub use mel::{hz_to_mel_slaney, mel_filterbank, mel_to_hz_slaney, MelFilterbank};
pub use stft::{hann_periodic, n_frames, PowerStft};

/// A spectrum or a feature matrix: f64, row-major, bins or bands × frames as librosa lays them out.
pub type Matrix = crate::Mat<f64>;

/// Parameters of a mel spectrogram (librosa `melspectrogram` with `power=2`, `center=True`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MelConfig {
    pub sample_rate_hz: u32,
    /// FFT size in samples (also the window length).
    pub n_fft: usize,
    /// Hop between frames in samples.
    pub hop: usize,
    pub n_mels: usize,
    pub fmin_hz: f64,
    /// Upper band edge; librosa's default is `sample_rate_hz / 2`.
    pub fmax_hz: f64,
}

impl MelConfig {
    /// librosa's defaults at a sample rate: n_fft 2048, hop 512, 128 mels from 0 Hz to Nyquist.
    pub fn librosa_default(sample_rate_hz: u32) -> Self {
        Self {
            sample_rate_hz,
            n_fft: 2048,
            hop: 512,
            n_mels: 128,
            fmin_hz: 0.0,
            fmax_hz: sample_rate_hz as f64 / 2.0,
        }
    }
}

/// `abs(librosa.stft(y, n_fft, hop_length=hop, center=True))**2`: shape (1 + n_fft/2, 1 + n/hop).
pub fn stft_power(y: &[f32], n_fft: usize, hop: usize) -> Matrix {
    let mut stft = PowerStft::new(n_fft, hop);
    let frames = n_frames(y.len(), hop);
    let bins = n_fft / 2 + 1;
    let mut out = Matrix::zeros(bins, frames);
    let mut power = vec![0.0; bins];
    for t in 0..frames {
        stft.frame_power(y, t, &mut power);
        for (b, &p) in power.iter().enumerate() {
            out.set(b, t, p);
        }
    }
    out
}

/// `librosa.feature.melspectrogram(y=y, sr, n_fft, hop_length, n_mels, fmin, fmax, power=2)`:
/// shape (n_mels, 1 + n/hop), in power units.
pub fn mel_spectrogram(y: &[f32], config: &MelConfig) -> Matrix {
    let fb = mel_filterbank(config);
    let mut stft = PowerStft::new(config.n_fft, config.hop);
    let frames = n_frames(y.len(), config.hop);
    let mut out = Matrix::zeros(config.n_mels, frames);
    let mut power = vec![0.0; config.n_fft / 2 + 1];
    let mut mel = vec![0.0; config.n_mels];
    for t in 0..frames {
        stft.frame_power(y, t, &mut power);
        fb.apply(&power, &mut mel);
        for (m, &v) in mel.iter().enumerate() {
            out.set(m, t, v);
        }
    }
    out
}

/// `librosa.power_to_db(S, ref=1.0, amin=1e-10, top_db)`: `10·log10(max(S, 1e-10))`, then, when `top_db`
/// is given, clipped below at `max − top_db` (the maximum over the whole matrix).
pub fn power_to_db(power: &Matrix, top_db: Option<f64>) -> Matrix {
    let mut db = power.clone();
    for v in &mut db.data {
        *v = 10.0 * v.max(1e-10).log10();
    }
    if let Some(top) = top_db {
        let floor = db.data.iter().copied().fold(f64::NEG_INFINITY, f64::max) - top;
        for v in &mut db.data {
            *v = v.max(floor);
        }
    }
    db
}

/// `scipy.fft.dct(mel_db, type=2, norm='ortho', axis=0)[:n_mfcc]` (librosa `mfcc`, lifter 0):
/// input (n_mels, T), output (n_mfcc, T).
pub fn mfcc(mel_db: &Matrix, n_mfcc: usize) -> Matrix {
    let basis = dct2_ortho_basis(mel_db.rows, n_mfcc);
    let mut out = Matrix::zeros(n_mfcc, mel_db.cols);
    for k in 0..n_mfcc {
        let coeffs = &basis[k * mel_db.rows..(k + 1) * mel_db.rows];
        for (n, &c) in coeffs.iter().enumerate() {
            let row = mel_db.row(n);
            let dst = &mut out.data[k * mel_db.cols..(k + 1) * mel_db.cols];
            for (d, &x) in dst.iter_mut().zip(row) {
                *d += c * x;
            }
        }
    }
    out
}

/// The orthonormal DCT-II basis, `n_out × n_in` row-major: `b[k][n] = s_k cos(π k (2n+1) / 2N)` with
/// `s_0 = sqrt(1/N)` and `s_k = sqrt(2/N)`.
pub fn dct2_ortho_basis(n_in: usize, n_out: usize) -> Vec<f64> {
    let n = n_in as f64;
    let mut basis = Vec::with_capacity(n_in * n_out);
    for k in 0..n_out {
        let scale = if k == 0 { (1.0 / n).sqrt() } else { (2.0 / n).sqrt() };
        for i in 0..n_in {
            let angle = std::f64::consts::PI * k as f64 * (2 * i + 1) as f64 / (2.0 * n);
            basis.push(scale * angle.cos());
        }
    }
    basis
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dct_basis_is_orthonormal() {
        let b = dct2_ortho_basis(16, 16);
        for i in 0..16 {
            for j in 0..16 {
                let dot: f64 = (0..16).map(|n| b[i * 16 + n] * b[j * 16 + n]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((dot - expected).abs() < 1e-12, "({i},{j}) {dot}");
            }
        }
    }

    #[test]
    fn power_to_db_clips_at_top_db() {
        let m = Matrix { rows: 1, cols: 3, data: vec![1.0, 1e-12, 100.0] };
        let db = power_to_db(&m, Some(80.0));
        assert_eq!(db.data, vec![0.0, -60.0, 20.0]);
        let raw = power_to_db(&m, None);
        assert_eq!(raw.data[1], -100.0);
    }

    #[test]
    fn stft_of_a_sine_peaks_at_its_bin() {
        let sr = 16000.0;
        let y: Vec<f32> =
            (0..8000).map(|i| (2.0 * std::f64::consts::PI * 1000.0 * i as f64 / sr).sin() as f32).collect();
        let p = stft_power(&y, 512, 128);
        assert_eq!(p.rows, 257);
        assert_eq!(p.cols, 1 + 8000 / 128);
        let mid = p.cols / 2;
        let peak = (0..p.rows).max_by(|&a, &b| p.get(a, mid).total_cmp(&p.get(b, mid))).unwrap();
        assert_eq!(peak, 32); // 1000 Hz / (16000 / 512) Hz per bin
    }
}
