//! Speech-like audio from a planned [`Utterance`]: a source–filter synthesiser.
//!
//! * Voicing: a sawtooth glottal source at the pitch contour, a one-pole spectral tilt, then three
//!   cascaded formant resonators (Klatt's second-order sections, unit gain at 0 Hz) gliding between the
//!   vowels' formants.
//! * Consonants: high-passed white noise, a decaying burst for stops and a plateau for fricatives.
//! * Pitch: declines 15 % over each phrase, rises by the emotion's accent on every stressed syllable,
//!   with vibrato for `Old`.
//! * Amplitude: a one-pole follower of a piecewise target, fast attack on stressed vowels (the
//!   emotion's `attack_s`) after a silent closure, so stresses give sharp spectral-flux onsets while
//!   unstressed syllables stay legato (a soft dip, voicing never stops inside a stretch of them).

use crate::lexicon::Onset;
use crate::prosody::{Syllable, Utterance, SAMPLE_RATE_HZ};
use crate::rng::Rng;
use crate::style::Prosody;
use std::f64::consts::{PI, TAU};

/// Formant bandwidths, Hz.
const BANDWIDTHS_HZ: [f64; 3] = [140.0, 170.0, 220.0];
/// Samples between updates of the resonator coefficients.
const CONTROL_BLOCK: usize = 16;
/// Voiced level relative to the amplitude target (the resonators' gain at the formant peaks).
const VOICE_SCALE: f64 = 0.1;
/// Noise level of a stop burst and of frication, relative to the vowel's amplitude.
const BURST_LEVEL: f64 = 0.15;
const FRICATION_LEVEL: f64 = 0.06;
/// Level of an unstressed syllable's soft onset, relative to its vowel.
const SOFT_ONSET_LEVEL: f64 = 0.85;
/// Noise level of an unstressed stop or fricative, relative to its vowel (kept faint: no onset).
const SOFT_NOISE_LEVEL: f64 = 0.005;
const RELEASE_S: f64 = 0.012;
const UNSTRESSED_ATTACK_S: f64 = 0.02;
const BURST_DECAY_S: f64 = 0.006;
/// Seconds over which formants glide to a new vowel.
const FORMANT_GLIDE_S: f64 = 0.08;

/// A Klatt resonator: `y = a·x + b·y₁ + c·y₂`.
#[derive(Debug, Clone, Copy, Default)]
struct Resonator {
    a: f64,
    b: f64,
    c: f64,
    y1: f64,
    y2: f64,
}

impl Resonator {
    fn tune(&mut self, freq_hz: f64, bandwidth_hz: f64) {
        let t = 1.0 / SAMPLE_RATE_HZ as f64;
        self.c = -(-TAU * bandwidth_hz * t).exp();
        self.b = 2.0 * (-PI * bandwidth_hz * t).exp() * (TAU * freq_hz * t).cos();
        self.a = 1.0 - self.b - self.c;
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.a * x + self.b * self.y1 + self.c * self.y2;
        self.y2 = self.y1;
        self.y1 = y;
        y
    }
}

/// The waveform of `u`, samples in [−1, 1] at [`SAMPLE_RATE_HZ`]. Deterministic given `rng`'s state
/// (which drives the noise and a per-take pitch offset).
pub fn synthesize(u: &Utterance, prosody: &Prosody, rng: &mut Rng) -> Vec<f32> {
    let sr = SAMPLE_RATE_HZ as f64;
    let pitch = pitch_contour(u, prosody, rng.range(0.95, 1.05));
    let mut out = vec![0.0f32; u.samples];
    let mut resonators = [Resonator::default(); 3];
    let mut formants = u.syllables.first().map_or([500.0, 1500.0, 2500.0], |s| s.vowel.formants_hz());
    let (mut phase, mut tilt, mut amp, mut prev_noise) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let glide = 1.0 - (-1.0 / (FORMANT_GLIDE_S * sr / CONTROL_BLOCK as f64)).exp();
    let mut next = 0;
    for (n, sample) in out.iter_mut().enumerate() {
        while next < u.syllables.len() && u.syllables[next].end <= n {
            next += 1;
        }
        let current = u.syllables.get(next).filter(|s| s.start <= n);
        if n % CONTROL_BLOCK == 0 {
            if let Some(s) = current.filter(|s| n >= s.noise_start) {
                let target = s.vowel.formants_hz();
                formants.iter_mut().zip(target).for_each(|(f, t)| *f += (t - *f) * glide);
            }
            for (r, (f, bw)) in resonators.iter_mut().zip(formants.iter().zip(BANDWIDTHS_HZ)) {
                r.tune(*f, bw);
            }
        }
        let t = n as f64 / sr;
        let (voice_target, attack_s, noise_amp) = match current {
            Some(s) => levels(s, n, prosody),
            None => (0.0, RELEASE_S, 0.0),
        };
        let tau = if voice_target > amp { attack_s } else { RELEASE_S };
        amp += (voice_target - amp) * (1.0 - (-1.0 / (tau * sr)).exp());
        let tremolo = 1.0 + prosody.tremolo_depth * (TAU * prosody.tremor_hz * t).sin();
        phase = (phase + pitch[n] / sr).fract();
        tilt += 0.35 * ((2.0 * phase - 1.0) - tilt);
        let voiced = resonators.iter_mut().fold(tilt, |x, r| r.step(x));
        let white = rng.range(-1.0, 1.0);
        let noise = white - prev_noise;
        prev_noise = white;
        let value = voiced * VOICE_SCALE * amp * tremolo + noise * noise_amp;
        *sample = value.clamp(-1.0, 1.0) as f32;
    }
    out
}

/// (voiced amplitude target, its attack time constant in s, noise amplitude) at sample `n` of `s`.
fn levels(s: &Syllable, n: usize, p: &Prosody) -> (f64, f64, f64) {
    let vowel = p.gain * if s.stressed { p.stress_gain } else { 1.0 };
    if n < s.noise_start {
        return (0.0, RELEASE_S, 0.0);
    }
    if n >= s.voice_start {
        let attack = if s.stressed { p.attack_s } else { UNSTRESSED_ATTACK_S };
        return (vowel, attack, 0.0);
    }
    let since_s = (n - s.noise_start) as f64 / SAMPLE_RATE_HZ as f64;
    match (s.stressed, s.onset) {
        (true, Onset::Stop) => (0.0, RELEASE_S, vowel * BURST_LEVEL * (-since_s / BURST_DECAY_S).exp()),
        (true, Onset::Fricative) => (0.0, RELEASE_S, vowel * FRICATION_LEVEL),
        (true, Onset::Sonorant) => {
            (vowel, p.attack_s, vowel * BURST_LEVEL * (-since_s / BURST_DECAY_S).exp())
        }
        (false, Onset::Sonorant) => (vowel * SOFT_ONSET_LEVEL, UNSTRESSED_ATTACK_S, 0.0),
        (false, _) => (vowel * SOFT_ONSET_LEVEL, UNSTRESSED_ATTACK_S, vowel * SOFT_NOISE_LEVEL),
    }
}

/// f0 in Hz for every sample: the phrase declination, accent bumps (Gaussian, σ 80 ms, peaking 50 ms
/// into each stressed vowel) and vibrato. `scale` varies the speaker's pitch per take.
fn pitch_contour(u: &Utterance, p: &Prosody, scale: f64) -> Vec<f64> {
    let sr = SAMPLE_RATE_HZ as f64;
    let base = p.f0_hz * scale;
    let mut f0 = vec![base; u.samples];
    for &(start, end) in &u.phrases {
        let len = (end - start).max(1) as f64;
        let rest = u.phrases.iter().find(|&&(s, _)| s > start).map_or(u.samples, |&(s, _)| s);
        for (n, v) in f0.iter_mut().enumerate().take(rest).skip(start) {
            let progress = ((n - start) as f64 / len).min(1.0);
            *v = base * (1.05 - 0.15 * progress);
        }
    }
    let sigma = 0.08 * sr;
    for s in u.syllables.iter().filter(|s| s.stressed) {
        let centre = s.voice_start as f64 + 0.05 * sr;
        let lo = (centre - 3.0 * sigma).max(0.0) as usize;
        let hi = ((centre + 3.0 * sigma) as usize).min(u.samples);
        for (n, v) in f0.iter_mut().enumerate().take(hi).skip(lo) {
            let z = (n as f64 - centre) / sigma;
            *v *= 1.0 + p.accent_rise * (-0.5 * z * z).exp();
        }
    }
    if p.vibrato_depth > 0.0 {
        for (n, v) in f0.iter_mut().enumerate() {
            *v *= 1.0 + p.vibrato_depth * (TAU * p.tremor_hz * n as f64 / sr).sin();
        }
    }
    f0
}

/// 16-bit PCM mono WAV bytes of `samples` (clamped to [−1, 1]).
pub fn wav_bytes(samples: &[f32]) -> Result<Vec<u8>, hound::Error> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: SAMPLE_RATE_HZ,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut cursor = std::io::Cursor::new(Vec::with_capacity(44 + 2 * samples.len()));
    let mut writer = hound::WavWriter::new(&mut cursor, spec)?;
    for &s in samples {
        writer.write_sample((s.clamp(-1.0, 1.0) * i16::MAX as f32).round() as i16)?;
    }
    writer.finalize()?;
    Ok(cursor.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prosody::{plan, to_seconds};
    use crate::style::{Emotion, Style};

    /// Fraction of `truth` times with a detected time within `tol_s`.
    fn recall(truth: &[f64], detected: &[f64], tol_s: f64) -> f64 {
        let hit = truth.iter().filter(|t| detected.iter().any(|d| (d - *t).abs() <= tol_s)).count();
        hit as f64 / truth.len() as f64
    }

    #[test]
    fn louder_emotions_are_louder_and_output_is_deterministic() {
        let rms = |e: Emotion| {
            let p = e.prosody();
            let u = plan(8.0, &p, &mut Rng::new(2, 0));
            let w = synthesize(&u, &p, &mut Rng::new(2, 1));
            assert_eq!(w, synthesize(&u, &p, &mut Rng::new(2, 1)));
            (w.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / w.len() as f64).sqrt()
        };
        assert!(rms(Emotion::Angry) > 2.0 * rms(Emotion::Sad));
    }

    #[test]
    fn wav_is_16_bit_mono_16k() {
        let bytes = wav_bytes(&[0.0, 0.5, -1.0, 2.0]).unwrap();
        let mut r = hound::WavReader::new(std::io::Cursor::new(bytes)).unwrap();
        let spec = r.spec();
        assert_eq!((spec.channels, spec.sample_rate, spec.bits_per_sample), (1, 16_000, 16));
        let v: Vec<i16> = r.samples::<i16>().map(Result::unwrap).collect();
        assert_eq!(v, vec![0, 16384, -32767, 32767]);
    }

    #[test]
    fn stressed_syllables_are_detected_onsets() {
        for e in Emotion::TAKE_ORDER {
            let prosody = e.prosody();
            let mut rng = Rng::new(11, e.take_rank() as u64);
            let u = plan(20.0, &prosody, &mut rng);
            let wave = synthesize(&u, &prosody, &mut rng);
            let onsets = audio::onset::onset_detect(&wave, SAMPLE_RATE_HZ).times_s;
            let stresses: Vec<f64> = u.stress_samples().into_iter().map(to_seconds).collect();
            // Within two onset hops (64 ms).
            let r = recall(&stresses, &onsets, 2.0 * 512.0 / 16000.0);
            let peak = wave.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            eprintln!(
                "{e:?}: onset recall {r:.2} ({} stresses, {} onsets), peak {peak:.2}",
                stresses.len(),
                onsets.len()
            );
            assert!(r >= 0.8, "{e:?}: only {r:.2} of the stresses have an onset");
            assert!(peak > 0.1 && peak < 1.0, "{e:?}: peak {peak}");
        }
    }
}
