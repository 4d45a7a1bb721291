//! Speech input for ohgesture.
//!
//! * [`load`]: WAV (hound) and FLAC (symphonia) decoding, mono mix, resampling to 16 kHz (rubato),
//!   optional EBU R128 loudness normalisation, with a duration limit.
//! * [`spectral`]: librosa-exact STFT, Slaney mel filterbank, `power_to_db` and MFCC (f64).
//! * [`onset`]: librosa's `onset_strength` and `onset_detect` (for beat-consistency metrics).
//! * [`acoustic`]: cheap per-frame features (log-mel, MFCC, energy, pitch, onsets) for live use.
//! * [`layers`] and [`tensors`]: dense layers on the shared CPU kernels and named f32 tensors from
//!   safetensors, for WavLM and Whisper.
//! * [`wavlm`]: WavLM-Large in plain Rust on the shared CPU kernels, with the peers' windowing.

pub mod acoustic;
mod decode;
mod decode_symphonia;
mod decoded;
mod error;
pub mod layers;
pub mod loudness;
mod mat;
pub mod onset;
mod resample;
pub mod spectral;
pub mod tensors;
pub mod wavlm;

pub use decode::{decode, load, LoadOptions, Waveform};
pub use decoded::Decoded;
pub use error::{Error, Result};
pub use mat::Mat;
pub use resample::{resample, MAX_RATE_HZ};
