//! librosa's onset detector: `onset.onset_strength` and `onset.onset_detect` with their defaults.
//!
//! ```no_run
//! let samples: Vec<f32> = vec![0.0; 16000]; // 1 s at 16 kHz, mono, as `librosa.load` returns it
//! let onsets = audio::onset::onset_detect(&samples, 16000);
//! println!("{} onsets, first at {:?} s", onsets.frames.len(), onsets.times_s.first());
//! ```
//!
//! Pipeline (golden MANIFEST-2 §3): mel spectrogram (n_fft 2048, hop 512, 128 Slaney mels up to Nyquist),
//! `power_to_db` with top_db 80, positive spectral flux averaged over mels, 3 leading zeros
//! (`lag + n_fft / (2·hop)`), truncated to the spectrogram's frame count; `onset_detect` then normalises to
//! [0, 1] and peak-picks with librosa's defaults for the sample rate and hop. Computed in f64.

use crate::spectral::{mel_spectrogram, power_to_db, Matrix, MelConfig};

/// librosa's default hop for onsets, in samples.
pub const HOP_LENGTH: usize = 512;
/// librosa's default FFT size for onsets, in samples.
pub const N_FFT: usize = 2048;

/// Onsets of one signal.
#[derive(Debug, Clone, PartialEq)]
pub struct OnsetResult {
    /// Onset frame indices (hop [`HOP_LENGTH`]), increasing.
    pub frames: Vec<usize>,
    /// Onset times in seconds: `frame · hop / sample_rate`.
    pub times_s: Vec<f64>,
    /// The onset strength envelope (dB flux, un-normalised), one value per frame: `1 + n / hop` values.
    pub envelope: Vec<f64>,
}

/// `librosa.onset.onset_strength(y=samples, sr=sample_rate_hz, hop_length=512)`: one value per frame
/// (`1 + samples.len() / 512`), in dB-flux units. A zero sample rate gives an all-zero envelope.
pub fn onset_strength(samples: &[f32], sample_rate_hz: u32) -> Vec<f64> {
    if sample_rate_hz == 0 {
        return vec![0.0; crate::spectral::n_frames(samples.len(), HOP_LENGTH)];
    }
    let mel = mel_spectrogram(samples, &MelConfig::librosa_default(sample_rate_hz));
    onset_strength_from_db(&power_to_db(&mel, Some(80.0)), N_FFT / (2 * HOP_LENGTH))
}

/// The positive spectral flux of a dB spectrogram (bins × frames) averaged over bins, preceded by
/// `1 + centre_lag` zeros and truncated to the frame count (librosa `onset_strength_multi` with lag 1,
/// max_size 1, `center=True`; `centre_lag = n_fft / (2·hop)`).
pub fn onset_strength_from_db(db: &Matrix, centre_lag: usize) -> Vec<f64> {
    let frames = db.cols;
    let mut env = vec![0.0; frames];
    let pad = 1 + centre_lag;
    for t in 1..frames {
        if t - 1 + pad >= frames {
            break;
        }
        let flux: f64 = (0..db.rows).map(|b| (db.get(b, t) - db.get(b, t - 1)).max(0.0)).sum();
        env[t - 1 + pad] = flux / db.rows.max(1) as f64;
    }
    env
}

/// `librosa.onset.onset_detect(y=samples, sr=sample_rate_hz, hop_length=512)` with its defaults
/// (normalize True, backtrack False), returning frames and times. Empty or silent input gives no onsets.
pub fn onset_detect(samples: &[f32], sample_rate_hz: u32) -> OnsetResult {
    let envelope = onset_strength(samples, sample_rate_hz);
    let frames = if sample_rate_hz == 0 {
        Vec::new()
    } else {
        peak_pick(&normalize_envelope(&envelope), &PeakPick::librosa_default(sample_rate_hz, HOP_LENGTH))
    };
    let times_s = frames.iter().map(|&f| (f * HOP_LENGTH) as f64 / sample_rate_hz as f64).collect();
    OnsetResult { frames, times_s, envelope }
}

/// `(env − min) / (max(env − min) + tiny(float32))`, librosa's `normalize=True`.
pub fn normalize_envelope(envelope: &[f64]) -> Vec<f64> {
    let min = envelope.iter().copied().fold(f64::INFINITY, f64::min);
    let shifted: Vec<f64> = envelope.iter().map(|&v| v - min).collect();
    let max = shifted.iter().copied().fold(0.0, f64::max);
    let denom = max + f32::MIN_POSITIVE as f64;
    shifted.into_iter().map(|v| v / denom).collect()
}

/// Parameters of `librosa.util.peak_pick`, in frames (except `delta`, in envelope units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakPick {
    pub pre_max: usize,
    pub post_max: usize,
    pub pre_avg: usize,
    pub post_avg: usize,
    pub delta: f64,
    pub wait: usize,
}

impl PeakPick {
    /// `onset_detect`'s defaults: pre_max 0.03 s, post_max 0 s + 1, pre_avg 0.1 s, post_avg 0.1 s + 1,
    /// wait 0.03 s (each `seconds · sr // hop`), delta 0.07 as float32 (as librosa's numba kernel uses it).
    /// At 16 kHz and hop 512 these are 0, 1, 3, 4, 0.
    pub fn librosa_default(sample_rate_hz: u32, hop: usize) -> Self {
        let frames = |s: f64| (s * sample_rate_hz as f64 / hop as f64).floor() as usize;
        Self {
            pre_max: frames(0.03),
            post_max: frames(0.0) + 1,
            pre_avg: frames(0.10),
            post_avg: frames(0.10) + 1,
            delta: 0.07f32 as f64,
            wait: frames(0.03),
        }
    }
}

/// librosa's `peak_pick`: frame n is a peak if `x[n] = max(x[n−pre_max .. n+post_max])` and
/// `x[n] ≥ mean(x[n−pre_avg .. n+post_avg]) + delta` (windows truncated at the edges); after a peak the
/// next `wait` frames are skipped.
pub fn peak_pick(x: &[f64], p: &PeakPick) -> Vec<usize> {
    let len = x.len();
    let window = |n: usize, before: usize, after: usize| &x[n.saturating_sub(before)..(n + after).min(len)];
    let mut peaks = Vec::new();
    let mut n = 0;
    while n < len {
        let is_max = window(n, p.pre_max, p.post_max.max(1)).iter().all(|&v| v <= x[n]);
        let avg_win = window(n, p.pre_avg, p.post_avg.max(1));
        let mean = avg_win.iter().sum::<f64>() / avg_win.len() as f64;
        if is_max && x[n] >= mean + p.delta {
            peaks.push(n);
            n += p.wait + 1;
        } else {
            n += 1;
        }
    }
    peaks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_at_16k_match_librosa() {
        let p = PeakPick::librosa_default(16000, 512);
        assert_eq!((p.pre_max, p.post_max, p.pre_avg, p.post_avg, p.wait), (0, 1, 3, 4, 0));
        assert_eq!(p.delta, 0.07f32 as f64);
    }

    #[test]
    fn clicks_are_found_at_their_frames() {
        let sr = 16000;
        let mut y = vec![0.0f32; sr as usize * 2];
        for &at in &[8000usize, 20000] {
            for (i, s) in y[at..at + 200].iter_mut().enumerate() {
                *s = if i % 2 == 0 { 0.8 } else { -0.8 };
            }
        }
        let r = onset_detect(&y, sr);
        assert_eq!(r.envelope.len(), 1 + y.len() / 512);
        assert!(!r.frames.is_empty());
        for &at in &[8000usize, 20000] {
            let f = at / 512;
            assert!(r.frames.iter().any(|&k| k.abs_diff(f) <= 2), "{:?} lacks {f}", r.frames);
        }
        assert_eq!(r.times_s[0], (r.frames[0] * 512) as f64 / 16000.0);
    }

    #[test]
    fn silence_and_empty_input_have_no_onsets() {
        assert!(onset_detect(&vec![0.0; 10000], 16000).frames.is_empty());
        let empty = onset_detect(&[], 16000);
        assert!(empty.frames.is_empty());
        assert_eq!(empty.envelope.len(), 1);
        assert!(onset_detect(&[0.5; 100], 0).frames.is_empty());
    }
}
