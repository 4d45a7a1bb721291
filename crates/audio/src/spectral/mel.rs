//! The Slaney mel filterbank of `librosa.filters.mel` (htk=False, norm='slaney').

use super::MelConfig;

const F_SP: f64 = 200.0 / 3.0;
const MIN_LOG_HZ: f64 = 1000.0;
const MIN_LOG_MEL: f64 = MIN_LOG_HZ / F_SP;

fn logstep() -> f64 {
    6.4f64.ln() / 27.0
}

/// Slaney's mel scale: linear (3 per 200 Hz) below 1 kHz, logarithmic above.
pub fn hz_to_mel_slaney(hz: f64) -> f64 {
    if hz >= MIN_LOG_HZ {
        MIN_LOG_MEL + (hz / MIN_LOG_HZ).ln() / logstep()
    } else {
        hz / F_SP
    }
}

/// The inverse of [`hz_to_mel_slaney`].
pub fn mel_to_hz_slaney(mel: f64) -> f64 {
    if mel >= MIN_LOG_MEL {
        MIN_LOG_HZ * (logstep() * (mel - MIN_LOG_MEL)).exp()
    } else {
        F_SP * mel
    }
}

/// numpy's `linspace(start, stop, num)` (the last point is `stop` exactly).
fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    if num == 1 {
        return vec![start];
    }
    let step = (stop - start) / (num - 1) as f64;
    let mut v: Vec<f64> = (0..num).map(|i| i as f64 * step + start).collect();
    if let Some(last) = v.last_mut() {
        *last = stop;
    }
    v
}

/// A mel filterbank (n_mels × (n_fft/2 + 1)), stored sparsely per band. The weights are rounded to f32,
/// as librosa returns them (its float64 melspectrogram multiplies with these f32 weights too).
#[derive(Debug, Clone)]
pub struct MelFilterbank {
    pub n_bins: usize,
    /// Per band: the first FFT bin with a non-zero weight, and the weights from there.
    pub bands: Vec<(usize, Vec<f64>)>,
}

impl MelFilterbank {
    /// The dense matrix, n_mels × n_bins, row-major.
    pub fn dense(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.bands.len() * self.n_bins];
        for (m, (start, w)) in self.bands.iter().enumerate() {
            out[m * self.n_bins + start..m * self.n_bins + start + w.len()].copy_from_slice(w);
        }
        out
    }

    /// `mel[m] = Σ_k W[m, k] · power[k]`.
    pub fn apply(&self, power: &[f64], mel: &mut [f64]) {
        for (dst, (start, w)) in mel.iter_mut().zip(&self.bands) {
            *dst = w.iter().zip(&power[*start..]).map(|(a, b)| a * b).sum();
        }
    }
}

/// `librosa.filters.mel(sr, n_fft, n_mels, fmin, fmax)` with the Slaney scale and normalisation.
pub fn mel_filterbank(config: &MelConfig) -> MelFilterbank {
    let n_bins = config.n_fft / 2 + 1;
    let sr = config.sample_rate_hz as f64;
    // np.fft.rfftfreq(n_fft, d=1/sr): k · (1 / (n_fft · (1/sr))).
    let bin_hz = 1.0 / (config.n_fft as f64 * (1.0 / sr));
    let fft_hz: Vec<f64> = (0..n_bins).map(|k| k as f64 * bin_hz).collect();
    let mel_hz: Vec<f64> =
        linspace(hz_to_mel_slaney(config.fmin_hz), hz_to_mel_slaney(config.fmax_hz), config.n_mels + 2)
            .into_iter()
            .map(mel_to_hz_slaney)
            .collect();
    let bands = (0..config.n_mels)
        .map(|m| {
            let (lo, mid, hi) = (mel_hz[m], mel_hz[m + 1], mel_hz[m + 2]);
            let enorm = 2.0 / (hi - lo);
            let weights: Vec<f64> = fft_hz
                .iter()
                .map(|&f| {
                    let lower = -(lo - f) / (mid - lo);
                    let upper = (hi - f) / (hi - mid);
                    // librosa stores the triangle in f32, then scales the f32 array by the f64 norm.
                    let triangle = 0f64.max(lower.min(upper)) as f32 as f64;
                    (triangle * enorm) as f32 as f64
                })
                .collect();
            let first = weights.iter().position(|&w| w != 0.0).unwrap_or(0);
            let last = weights.iter().rposition(|&w| w != 0.0).map_or(first, |i| i + 1);
            (first, weights[first..last].to_vec())
        })
        .collect();
    MelFilterbank { n_bins, bands }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mel_scale_round_trips_and_is_linear_below_1khz() {
        for hz in [0.0, 100.0, 999.0, 1000.0, 4000.0, 8000.0] {
            assert!((mel_to_hz_slaney(hz_to_mel_slaney(hz)) - hz).abs() < 1e-9);
        }
        assert!((hz_to_mel_slaney(200.0) - 3.0).abs() < 1e-12);
        assert!((hz_to_mel_slaney(1000.0) - 15.0).abs() < 1e-12);
    }
}
