//! Reading audio files: WAV with hound, FLAC (and anything else symphonia's enabled demuxers know) with
//! symphonia; mono mix, resampling and optional loudness normalisation.
//!
//! Integer PCM becomes `int / 2^(bits−1)` (PCM16: `int16 / 32768`, exactly as `librosa.load` /
//! soundfile), 8-bit PCM `(u8 − 128) / 128`, float PCM is kept. The mono mix is the channel mean
//! (librosa's `to_mono`).

use crate::decoded::{Decoded, DurationLimit};
use crate::loudness::{normalize_loudness, DEFAULT_TARGET_LUFS};
use crate::resample::{resample, MAX_RATE_HZ};
use crate::{Error, Result};
use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Mono audio at a sample rate. Samples are nominally in [−1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Waveform {
    pub samples: Vec<f32>,
    pub sample_rate_hz: u32,
}

impl Waveform {
    /// Length in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / self.sample_rate_hz.max(1) as f64
    }
}

/// What [`load`] does after decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Resample to this rate (`None`: keep the file's rate). Default 16 kHz, what WavLM and the peers use.
    pub target_rate_hz: Option<u32>,
    /// Normalise the integrated loudness (EBU R128) to this many LUFS. Default `None`: the peers'
    /// inference (`librosa.load`) does not normalise; their training data was at −23 LUFS
    /// ([`DEFAULT_TARGET_LUFS`]).
    pub loudness_lufs: Option<f64>,
    /// Refuse files longer than this, in seconds (default 2 hours), before decoding them whole.
    pub max_duration_s: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { target_rate_hz: Some(16000), loudness_lufs: None, max_duration_s: 7200.0 }
    }
}

impl LoadOptions {
    /// The defaults with EBU R128 normalisation to −23 LUFS switched on.
    pub fn with_loudness(mut self) -> Self {
        self.loudness_lufs = Some(DEFAULT_TARGET_LUFS);
        self
    }
}

/// Reads `path`, mixes to mono, resamples and normalises as `options` say.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Waveform> {
    let decoded = decode(path, options.max_duration_s)?;
    let mut samples = decoded.to_mono();
    let mut rate = decoded.sample_rate_hz;
    if let Some(target) = options.target_rate_hz {
        samples = resample(&samples, rate, target)?;
        rate = target;
    }
    if let Some(lufs) = options.loudness_lufs {
        let gain_db = normalize_loudness(&mut samples, rate, lufs)?;
        tracing::debug!("{}: loudness gain {gain_db:.2} dB to {lufs} LUFS", path.display());
    }
    Ok(Waveform { samples, sample_rate_hz: rate })
}

/// Decodes a whole file (WAV by its RIFF/WAVE header, otherwise symphonia's probe), refusing files
/// longer than `max_duration_s` seconds and files without samples.
pub fn decode(path: &Path, max_duration_s: f64) -> Result<Decoded> {
    let mut magic = [0u8; 12];
    let got = File::open(path)
        .and_then(|mut f| read_up_to(&mut f, &mut magic))
        .map_err(|source| Error::Io { path: path.to_owned(), source })?;
    let limit = DurationLimit { path: path.to_owned(), max_s: max_duration_s };
    let decoded = if got == 12 && &magic[0..4] == b"RIFF" && &magic[8..12] == b"WAVE" {
        decode_wav(path, &limit)?
    } else {
        crate::decode_symphonia::decode_other(path, &limit)?
    };
    if decoded.interleaved.is_empty() {
        return Err(Error::Empty { path: path.to_owned() });
    }
    if !(1..=MAX_RATE_HZ).contains(&decoded.sample_rate_hz) {
        let what = format!("a sample rate of {} Hz (expected 1 to {MAX_RATE_HZ})", decoded.sample_rate_hz);
        return Err(Error::Corrupt { path: path.to_owned(), what });
    }
    Ok(decoded)
}

fn read_up_to(f: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

fn decode_wav(path: &Path, limit: &DurationLimit) -> Result<Decoded> {
    let corrupt = |what: String| Error::Corrupt { path: path.to_owned(), what };
    let mut reader = hound::WavReader::open(path).map_err(|e| wav_error(path, e))?;
    let spec = reader.spec();
    if spec.channels == 0 || spec.sample_rate == 0 {
        return Err(corrupt(format!("{} channels at {} Hz in the header", spec.channels, spec.sample_rate)));
    }
    check_claim(path, reader.duration(), &spec)?;
    limit.check(reader.duration() as u64, spec.sample_rate)?;
    let interleaved: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => {
            reader.samples::<f32>().collect::<std::result::Result<_, _>>().map_err(|e| wav_error(path, e))?
        }
        hound::SampleFormat::Int => {
            if !(1..=32).contains(&spec.bits_per_sample) {
                return Err(Error::Unsupported {
                    path: path.to_owned(),
                    what: format!("{}-bit integer PCM", spec.bits_per_sample),
                });
            }
            let scale = 1.0 / (1u64 << (spec.bits_per_sample - 1)) as f64;
            reader
                .samples::<i32>()
                .map(|s| s.map(|v| (v as f64 * scale) as f32))
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| wav_error(path, e))?
        }
    };
    let channels = spec.channels as usize;
    if !interleaved.len().is_multiple_of(channels) {
        return Err(corrupt(format!(
            "{} samples is not a multiple of {channels} channels",
            interleaved.len()
        )));
    }
    Ok(Decoded { interleaved, channels, sample_rate_hz: spec.sample_rate })
}

/// Refuses a header that claims more frames than the file could hold: a truncated file, or one written
/// by a stream that never went back to set the data chunk's length.
fn check_claim(path: &Path, frames: u32, spec: &hound::WavSpec) -> Result<()> {
    let file_bytes =
        std::fs::metadata(path).map_err(|source| Error::Io { path: path.to_owned(), source })?.len();
    let frame_bytes = u64::from(spec.channels) * u64::from(spec.bits_per_sample.div_ceil(8)).max(1);
    let room = file_bytes / frame_bytes;
    if u64::from(frames) > room {
        return Err(Error::Corrupt {
            path: path.to_owned(),
            what: format!(
                "the WAV header claims {frames} frames ({:.1} s) but a file of {file_bytes} bytes holds at most \
                 {room} (truncated, or written by a stream that never set the data length?)",
                f64::from(frames) / f64::from(spec.sample_rate)
            ),
        });
    }
    Ok(())
}

fn wav_error(path: &Path, e: hound::Error) -> Error {
    let path = path.to_owned();
    match e {
        // The file was opened already: a read failing now means data is missing.
        hound::Error::IoError(err)
            if !matches!(err.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::PermissionDenied) =>
        {
            Error::Corrupt { path, what: format!("WAV data ends early, truncated file? ({err})") }
        }
        hound::Error::IoError(source) => Error::Io { path, source },
        hound::Error::Unsupported => Error::Unsupported { path, what: "this WAV sample format".into() },
        hound::Error::FormatError(what) => Error::Corrupt { path, what: format!("WAV: {what}") },
        other => Error::Corrupt { path, what: format!("WAV: {other}") },
    }
}
