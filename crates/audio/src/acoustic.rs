//! The `acoustic` encoder: cheap frame features for live use on a CPU, at the motion frame rate.
//!
//! Frame `t` (of `n·fps / sr`, floored like the peers' `len(audio)·20 // 16000`) is centred on sample
//! `floor(t·sr / fps)` and looks at the [`WINDOW_SAMPLES`] samples around it (zero outside the signal).
//! The layout of one frame, [`ACOUSTIC_DIM`] values, is [`LAYOUT`]:
//!
//! | dims | name | meaning |
//! |---|---|---|
//! | 0..40 | `log_mel_db` | 40 Slaney mel bands (0 Hz–Nyquist) of the periodic-Hann power spectrum, `10·log10(max(S, 1e-10))` |
//! | 40..53 | `mfcc` | orthonormal DCT-II of `log_mel_db`, 13 coefficients |
//! | 53 | `energy_db` | `10·log10(mean(x²) + 1e-10)` over the window |
//! | 54 | `log2_f0_over_100hz` | McLeod pitch `log2(f0 / 100 Hz)` when voiced, else 0 |
//! | 55 | `voicing` | McLeod clarity (0–1) when voiced, else 0 |
//! | 56 | `onset_strength` | mean over mel bands of `max(0, log_mel_db[t] − log_mel_db[t−1])`, 0 at t = 0 |

use crate::spectral::{dct2_ortho_basis, mel_filterbank, MelConfig, MelFilterbank, PowerStft};
use crate::{Error, Mat, Result};
use pitch_detection::detector::mcleod::McLeodDetector;
use pitch_detection::detector::PitchDetector;
use std::ops::Range;

pub const N_MELS: usize = 40;
pub const N_MFCC: usize = 13;
/// Values per frame.
pub const ACOUSTIC_DIM: usize = 57;
/// (name, first dim, end dim) of each feature group, in order. Checkpoints record this layout.
pub const LAYOUT: [(&str, usize, usize); 6] = [
    ("log_mel_db", 0, 40),
    ("mfcc", 40, 53),
    ("energy_db", 53, 54),
    ("log2_f0_over_100hz", 54, 55),
    ("voicing", 55, 56),
    ("onset_strength", 56, 57),
];
/// Analysis window (FFT size and pitch window), in samples: 64 ms at 16 kHz.
pub const WINDOW_SAMPLES: usize = 1024;
/// Pitch search range, in Hz.
const F0_RANGE_HZ: (f64, f64) = (50.0, 600.0);
/// McLeod clarity needed to call a frame voiced.
const CLARITY_THRESHOLD: f64 = 0.6;
/// Mean square below which a window is silent (−60 dBFS).
const SILENCE_MEAN_SQUARE: f64 = 1e-6;

/// A reusable encoder for one sample rate and frame rate.
pub struct AcousticEncoder {
    sample_rate_hz: u32,
    fps: f64,
    stft: PowerStft,
    mel: MelFilterbank,
    dct: Vec<f64>,
    pitch: McLeodDetector<f64>,
}

impl AcousticEncoder {
    /// `fps` frames per second (the motion rate, 20 by default) of audio at `sample_rate_hz`.
    pub fn new(sample_rate_hz: u32, fps: f64) -> Result<Self> {
        if sample_rate_hz < 8000 || !(fps > 0.0 && fps <= sample_rate_hz as f64 / 2.0) {
            return Err(Error::Input {
                what: format!("acoustic features need a sample rate ≥ 8000 Hz and 0 < fps ≤ sr/2 (got {sample_rate_hz} Hz, {fps} fps)"),
            });
        }
        let config = MelConfig {
            sample_rate_hz,
            n_fft: WINDOW_SAMPLES,
            hop: WINDOW_SAMPLES / 2,
            n_mels: N_MELS,
            fmin_hz: 0.0,
            fmax_hz: sample_rate_hz as f64 / 2.0,
        };
        Ok(Self {
            sample_rate_hz,
            fps,
            stft: PowerStft::new(WINDOW_SAMPLES, WINDOW_SAMPLES / 2),
            mel: mel_filterbank(&config),
            dct: dct2_ortho_basis(N_MELS, N_MFCC),
            pitch: McLeodDetector::new(WINDOW_SAMPLES, WINDOW_SAMPLES / 2),
        })
    }

    /// Frames for `n_samples` samples: `floor(n · fps / sr)`.
    pub fn n_frames(&self, n_samples: usize) -> usize {
        (n_samples as f64 * self.fps / self.sample_rate_hz as f64 + 1e-9).floor() as usize
    }

    /// Features of a mono signal: (frames × [`ACOUSTIC_DIM`]).
    pub fn encode(&mut self, samples: &[f32]) -> Mat {
        let frames = self.n_frames(samples.len());
        self.encode_frames(samples, 0, 0..frames)
    }

    /// First sample that frame `t`'s window reads (negative before the signal).
    pub fn window_start(&self, t: usize) -> isize {
        self.centre(t) - (WINDOW_SAMPLES / 2) as isize
    }

    /// Frames `frames` of a longer signal of which `part` holds the samples from `offset` on, exactly
    /// as [`AcousticEncoder::encode`] computes them on the whole signal when `part` reaches past the
    /// last frame's window (zeros past its end, as past the signal's). For a stream: each frame is
    /// computed once, from a bounded span. Errors when `part` starts after a sample the frames read.
    pub fn encode_part(&mut self, part: &[f32], offset: usize, frames: Range<usize>) -> Result<Mat> {
        let first_read = self.window_start(frames.start.saturating_sub(1)).max(0) as usize;
        if !frames.is_empty() && first_read < offset {
            return Err(Error::Input {
                what: format!(
                    "acoustic frames {frames:?} read from sample {first_read}, the part starts at {offset}"
                ),
            });
        }
        Ok(self.encode_frames(part, offset as isize, frames))
    }

    /// Frames `frames` from `part`, whose first sample is sample `offset` of the signal; the onset of
    /// the first frame compares it with the frame before, as in the whole signal.
    fn encode_frames(&mut self, part: &[f32], offset: isize, frames: Range<usize>) -> Mat {
        let mut out = Mat::zeros(frames.len(), ACOUSTIC_DIM);
        let mut prev_db = match frames.start {
            0 => None,
            t => Some(self.mel_db(part, self.window_start(t - 1) - offset)),
        };
        let mut window = vec![0.0f64; WINDOW_SAMPLES];
        for (row, t) in out.data.chunks_exact_mut(ACOUSTIC_DIM).zip(frames) {
            let start = self.window_start(t) - offset;
            let db = self.mel_db(part, start);
            for (dst, &v) in row[..N_MELS].iter_mut().zip(&db) {
                *dst = v as f32;
            }
            for k in 0..N_MFCC {
                let c: f64 = self.dct[k * N_MELS..(k + 1) * N_MELS].iter().zip(&db).map(|(a, b)| a * b).sum();
                row[N_MELS + k] = c as f32;
            }
            for (i, w) in window.iter_mut().enumerate() {
                let idx = start + i as isize;
                *w = if idx >= 0 && (idx as usize) < part.len() { part[idx as usize] as f64 } else { 0.0 };
            }
            let mean_square = window.iter().map(|v| v * v).sum::<f64>() / WINDOW_SAMPLES as f64;
            row[53] = (10.0 * (mean_square + 1e-10).log10()) as f32;
            let (f0, clarity) = self.pitch_of(&window);
            row[54] = f0.map_or(0.0, |f| (f / 100.0).log2() as f32);
            row[55] = clarity as f32;
            row[56] = prev_db.as_ref().map_or(0.0, |p| {
                (db.iter().zip(p).map(|(a, b)| (a - b).max(0.0)).sum::<f64>() / N_MELS as f64) as f32
            });
            prev_db = Some(db);
        }
        out
    }

    /// Sample at the centre of frame `t`: `floor(t·sr / fps)`.
    fn centre(&self, t: usize) -> isize {
        (t as f64 * self.sample_rate_hz as f64 / self.fps).floor() as isize
    }

    /// The log-mel bands (dB) of the window that starts at sample `start` of `part`.
    fn mel_db(&mut self, part: &[f32], start: isize) -> Vec<f64> {
        let mut power = vec![0.0; WINDOW_SAMPLES / 2 + 1];
        let mut mel = vec![0.0; N_MELS];
        self.stft.power_at(part, start, &mut power);
        self.mel.apply(&power, &mut mel);
        mel.iter().map(|&v| 10.0 * v.max(1e-10).log10()).collect()
    }

    /// McLeod pitch of one window: (f0 in Hz when voiced, clarity or 0).
    fn pitch_of(&mut self, window: &[f64]) -> (Option<f64>, f64) {
        let power_threshold = SILENCE_MEAN_SQUARE * WINDOW_SAMPLES as f64;
        match self.pitch.get_pitch(window, self.sample_rate_hz as usize, power_threshold, CLARITY_THRESHOLD) {
            Some(p)
                if p.frequency >= F0_RANGE_HZ.0
                    && p.frequency <= F0_RANGE_HZ.1
                    && p.frequency.is_finite() =>
            {
                (Some(p.frequency), p.clarity.clamp(0.0, 1.0))
            }
            _ => (None, 0.0),
        }
    }
}

/// One-shot [`AcousticEncoder::encode`].
pub fn encode(samples: &[f32], sample_rate_hz: u32, fps: f64) -> Result<Mat> {
    Ok(AcousticEncoder::new(sample_rate_hz, fps)?.encode(samples))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_contiguous_and_complete() {
        let mut next = 0;
        for (_, start, end) in LAYOUT {
            assert_eq!(start, next);
            next = end;
        }
        assert_eq!(next, ACOUSTIC_DIM);
    }

    #[test]
    fn a_tone_has_its_pitch_energy_and_an_onset() {
        let sr = 16000;
        let mut y = vec![0.0f32; sr as usize * 2];
        for (i, s) in y[16000..].iter_mut().enumerate() {
            *s = 0.3 * (2.0 * std::f32::consts::PI * 200.0 * i as f32 / sr as f32).sin();
        }
        let f = encode(&y, sr, 20.0).unwrap();
        assert_eq!((f.rows, f.cols), (40, ACOUSTIC_DIM));
        let voiced = f.row(30);
        assert!((voiced[54] - 1.0).abs() < 0.01, "log2(200/100) = 1, got {}", voiced[54]);
        assert!(voiced[55] > 0.9);
        assert!((voiced[53] - 10.0 * (0.045f32).log10()).abs() < 0.5, "energy {}", voiced[53]);
        let silent = f.row(5);
        assert_eq!((silent[54], silent[55]), (0.0, 0.0));
        assert!(silent[53] < -90.0);
        let onset = (0..f.rows).max_by(|&a, &b| f.row(a)[56].total_cmp(&f.row(b)[56])).unwrap();
        assert!((19..=21).contains(&onset), "strongest onset at frame {onset}");
    }

    #[test]
    fn parts_of_a_signal_give_the_frames_of_the_whole() {
        let y: Vec<f32> = (0..40_000).map(|i| (i as f32 * 0.031).sin() * (i as f32 * 0.0007).cos()).collect();
        for fps in [20.0, 60.0] {
            let mut enc = AcousticEncoder::new(16000, fps).unwrap();
            let whole = enc.encode(&y);
            let (first, end) = (13, whole.rows - 2);
            let offset = enc.window_start(first - 1) as usize;
            let last_read = enc.window_start(end - 1) as usize + WINDOW_SAMPLES;
            let part = enc.encode_part(&y[offset..last_read], offset, first..end).unwrap();
            assert_eq!(part.data, whole.data[first * ACOUSTIC_DIM..end * ACOUSTIC_DIM], "{fps} fps");
            assert!(enc.encode_part(&y[offset + 1..], offset + 1, first..end).is_err());
        }
    }

    #[test]
    fn bad_rates_are_refused() {
        assert!(AcousticEncoder::new(16000, 0.0).is_err());
        assert!(AcousticEncoder::new(100, 20.0).is_err());
    }
}
