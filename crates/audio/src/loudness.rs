//! EBU R128 loudness normalisation (the peers trained on `ffmpeg-normalize` output, target −23 LUFS).

use crate::{Error, Result};

/// ffmpeg-normalize's default EBU R128 integrated-loudness target, in LUFS.
pub const DEFAULT_TARGET_LUFS: f64 = -23.0;

/// Integrated loudness (EBU R128 / ITU BS.1770) of a mono signal, in LUFS; `-inf` for silence.
pub fn integrated_loudness_lufs(samples: &[f32], sample_rate_hz: u32) -> Result<f64> {
    let err = |e: ebur128::Error| Error::Input {
        what: format!("loudness measurement at {sample_rate_hz} Hz: {e}"),
    };
    let mut meter = ebur128::EbuR128::new(1, sample_rate_hz, ebur128::Mode::I).map_err(err)?;
    meter.add_frames_f32(samples).map_err(err)?;
    meter.loudness_global().map_err(err)
}

/// Scales `samples` by one linear gain so that their integrated loudness is `target_lufs`. Silent
/// input (loudness below the absolute gate) is left as it is. Returns the gain applied, in dB.
pub fn normalize_loudness(samples: &mut [f32], sample_rate_hz: u32, target_lufs: f64) -> Result<f64> {
    let measured = integrated_loudness_lufs(samples, sample_rate_hz)?;
    if !measured.is_finite() {
        return Ok(0.0);
    }
    let gain_db = target_lufs - measured;
    let gain = 10f64.powf(gain_db / 20.0) as f32;
    for s in samples.iter_mut() {
        *s *= gain;
    }
    Ok(gain_db)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tone_is_brought_to_the_target() {
        let mut y: Vec<f32> = (0..48000)
            .map(|i| 0.05 * (2.0 * std::f32::consts::PI * 440.0 * i as f32 / 16000.0).sin())
            .collect();
        let gain_db = normalize_loudness(&mut y, 16000, -23.0).unwrap();
        assert!(gain_db > 0.0);
        let after = integrated_loudness_lufs(&y, 16000).unwrap();
        assert!((after + 23.0).abs() < 0.05, "{after} LUFS");
    }

    #[test]
    fn silence_is_left_alone() {
        let mut y = vec![0.0f32; 16000];
        assert_eq!(normalize_loudness(&mut y, 16000, -23.0).unwrap(), 0.0);
        assert!(y.iter().all(|&v| v == 0.0));
    }
}
