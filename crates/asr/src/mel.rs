//! Whisper's log-mel features: a centred STFT with reflect padding (400-sample periodic Hann window,
//! hop 160 at 16 kHz), the last frame dropped, the Slaney mel filterbank (librosa's, as Whisper's
//! `mel_filters.npz`), `log10` clamped at 1e-10, floored at the maximum − 8 and mapped by `(x + 4) / 4`.
//! The maximum is over the whole signal, as openai-whisper's `log_mel_spectrogram` takes it.

use audio::spectral::{mel_filterbank, MelConfig, PowerStft};
use rayon::prelude::*;

pub const SAMPLE_RATE_HZ: u32 = 16_000;
pub const N_FFT: usize = 400;
pub const HOP: usize = 160;
/// Frames per second of the features (100); the encoder halves it.
pub const FRAMES_PER_S: usize = SAMPLE_RATE_HZ as usize / HOP;

/// Log-mel features, `n_mels × frames`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMel {
    pub n_mels: usize,
    pub frames: usize,
    pub data: Vec<f32>,
}

impl LogMel {
    /// Of 16 kHz `samples` followed by `padding` zero samples: `(len + padding) / 160` frames.
    pub fn new(samples: &[f32], n_mels: usize, padding: usize) -> Self {
        let n = samples.len() + padding;
        let frames = n / HOP;
        let padded = reflect_padded(samples, padding, N_FFT / 2);
        let config = MelConfig {
            sample_rate_hz: SAMPLE_RATE_HZ,
            n_fft: N_FFT,
            hop: HOP,
            n_mels,
            fmin_hz: 0.0,
            fmax_hz: SAMPLE_RATE_HZ as f64 / 2.0,
        };
        let bank = mel_filterbank(&config);
        // log10 of the mel power, frame-major while computed.
        let mut by_frame = vec![0f64; frames * n_mels];
        by_frame.par_chunks_mut(n_mels * 64).enumerate().for_each(|(chunk, out)| {
            let mut stft = PowerStft::new(N_FFT, HOP);
            let mut power = vec![0.0; N_FFT / 2 + 1];
            for (i, mel) in out.chunks_exact_mut(n_mels).enumerate() {
                let t = chunk * 64 + i;
                stft.power_at(&padded, (t * HOP) as isize, &mut power);
                bank.apply(&power, mel);
                mel.iter_mut().for_each(|v| *v = v.max(1e-10).log10());
            }
        });
        let floor = by_frame.iter().copied().fold(f64::NEG_INFINITY, f64::max) - 8.0;
        let mut data = vec![0f32; n_mels * frames];
        for (t, mel) in by_frame.chunks_exact(n_mels).enumerate() {
            for (m, &v) in mel.iter().enumerate() {
                data[m * frames + t] = ((v.max(floor) + 4.0) / 4.0) as f32;
            }
        }
        Self { n_mels, frames, data }
    }

    /// Frames `start .. start + take` (as many as there are), zero after them up to `len` frames
    /// (openai-whisper's `pad_or_trim` of a segment).
    pub fn window(&self, start: usize, take: usize, len: usize) -> LogMel {
        let mut data = vec![0f32; self.n_mels * len];
        let take = self.frames.saturating_sub(start).min(take).min(len);
        for m in (0..self.n_mels).filter(|_| take > 0) {
            let row = &self.data[m * self.frames + start..][..take];
            data[m * len..m * len + take].copy_from_slice(row);
        }
        LogMel { n_mels: self.n_mels, frames: len, data }
    }
}

/// `samples` and `padding` zeros, reflected by `edge` samples on both sides (PyTorch's `reflect`:
/// the edge sample itself is not repeated).
fn reflect_padded(samples: &[f32], padding: usize, edge: usize) -> Vec<f32> {
    let n = samples.len() + padding;
    let at = |i: usize| samples.get(i).copied().unwrap_or(0.0);
    let reflect = |j: isize| -> usize {
        let last = n as isize - 1;
        let j = if j < 0 { -j } else { j };
        (if j > last { 2 * last - j } else { j }).clamp(0, last) as usize
    };
    (0..n + 2 * edge).map(|i| at(reflect(i as isize - edge as isize))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_skips_the_edge_sample() {
        let p = reflect_padded(&[1.0, 2.0, 3.0, 4.0], 0, 2);
        assert_eq!(p, vec![3.0, 2.0, 1.0, 2.0, 3.0, 4.0, 3.0, 2.0]);
        let p = reflect_padded(&[1.0, 2.0], 2, 1);
        assert_eq!(p, vec![2.0, 1.0, 2.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn windows_are_trimmed_or_zero_padded() {
        let mel = LogMel { n_mels: 2, frames: 3, data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0] };
        assert_eq!(mel.window(1, 4, 4).data, vec![2.0, 3.0, 0.0, 0.0, 5.0, 6.0, 0.0, 0.0]);
        assert_eq!(mel.window(0, 1, 2).data, vec![1.0, 0.0, 4.0, 0.0]);
        assert_eq!(mel.window(5, 1, 1).data, vec![0.0, 0.0]);
    }
}
