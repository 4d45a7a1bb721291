//! Band-limited resampling (rubato's synchronous FFT resampler, f64, Blackman-Harris² anti-aliasing).

use crate::{Error, Result};
use rubato::audioadapter_buffers::direct::InterleavedSlice;
use rubato::{Fft, FixedSync, Resampler};

/// Frames per resampler chunk (input side).
const CHUNK_FRAMES: usize = 4096;

/// The highest sample rate read or resampled (DXD's 384 kHz doubled). The resampler's FFTs grow
/// with the rates' ratio, so a header claiming hundreds of MHz would take minutes, not a clear error.
pub const MAX_RATE_HZ: u32 = 768_000;

/// Resamples mono `samples` from `from_hz` to `to_hz`. The output has `ceil(n · to_hz / from_hz)`
/// samples (as librosa's `resample`), with the resampler's delay removed, so sample times line up.
pub fn resample(samples: &[f32], from_hz: u32, to_hz: u32) -> Result<Vec<f32>> {
    let err = |what: String| Error::Resample { from_hz, to_hz, what };
    if from_hz == 0 || to_hz == 0 || from_hz.max(to_hz) > MAX_RATE_HZ {
        return Err(err(format!("sample rates must be 1 to {MAX_RATE_HZ} Hz")));
    }
    if from_hz == to_hz || samples.is_empty() {
        return Ok(samples.to_vec());
    }
    let input: Vec<f64> = samples.iter().map(|&s| s as f64).collect();
    let mut resampler = Fft::<f64>::new(from_hz as usize, to_hz as usize, CHUNK_FRAMES, 1, FixedSync::Input)
        .map_err(|e| err(e.to_string()))?;
    let adapter = InterleavedSlice::new(&input, 1, input.len()).map_err(|e| err(e.to_string()))?;
    let out = resampler.process_all(&adapter, input.len(), None).map_err(|e| err(e.to_string()))?;
    Ok(out.take_data().into_iter().map(|s| s as f32).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(rate_hz: u32, freq_hz: f64, amp: f64, seconds: f64) -> Vec<f32> {
        let n = (rate_hz as f64 * seconds) as usize;
        (0..n)
            .map(|i| (amp * (2.0 * std::f64::consts::PI * freq_hz * i as f64 / rate_hz as f64).sin()) as f32)
            .collect()
    }

    /// Frequency from the first and last upward zero crossings (linear interpolation), and amplitude
    /// from the RMS, both over the middle of the signal (edges excluded).
    fn measure(y: &[f32], rate_hz: u32) -> (f64, f64) {
        let mid = &y[y.len() / 10..y.len() * 9 / 10];
        let crossings: Vec<f64> = mid
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[0] < 0.0 && w[1] >= 0.0)
            .map(|(i, w)| i as f64 + (-w[0] as f64) / (w[1] as f64 - w[0] as f64))
            .collect();
        let periods = (crossings.len() - 1) as f64;
        let freq = periods * rate_hz as f64 / (crossings[crossings.len() - 1] - crossings[0]);
        let rms = (mid.iter().map(|&v| (v as f64).powi(2)).sum::<f64>() / mid.len() as f64).sqrt();
        (freq, rms * 2f64.sqrt())
    }

    #[test]
    fn a_1khz_sine_keeps_frequency_and_amplitude_from_48k() {
        let y = sine(48000, 1000.0, 0.5, 2.0);
        let out = resample(&y, 48000, 16000).unwrap();
        assert_eq!(out.len(), 32000);
        let (freq, amp) = measure(&out, 16000);
        assert!((freq / 1000.0 - 1.0).abs() < 0.005, "frequency {freq}");
        assert!((amp / 0.5 - 1.0).abs() < 0.005, "amplitude {amp}");
        // The delay is removed: the resampled sine is in phase with a 16 kHz one.
        let reference = sine(16000, 1000.0, 0.5, 2.0);
        let err = out[1000..31000]
            .iter()
            .zip(&reference[1000..31000])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(err < 0.01, "max deviation from the ideal 16 kHz sine {err}");
    }

    #[test]
    fn lengths_follow_librosa_and_bad_rates_are_errors() {
        assert_eq!(resample(&vec![0.0; 1001], 24000, 16000).unwrap().len(), 668);
        assert_eq!(resample(&[0.1, 0.2], 16000, 16000).unwrap(), vec![0.1, 0.2]);
        assert!(matches!(resample(&[0.0], 0, 16000), Err(Error::Resample { .. })));
        assert!(matches!(resample(&[0.0; 8], 704_756_608, 16000), Err(Error::Resample { .. })));
    }
}
