//! Speech features as the speech arrives: every motion frame's features are computed once, from a
//! bounded span of samples, and equal those of [`crate::Generator::encode_speech`] on the whole speech.
//!
//! * Acoustic: frame `t` reads the 1024 samples around sample `t·sr / fps` (and its onset the frame
//!   before), so it is computed as soon as those samples have arrived.
//! * WavLM: the peers' chunks are independent by construction (chunk `i` is 80 frames from 70 400
//!   samples, 6 400 of them context before its 4 s), so each chunk is encoded once when its samples
//!   have arrived; the last, partial chunk is zero-padded at the end, as in the whole-file encoding.
//!
//! The samples and features no longer needed are dropped, so a stream's memory and each window's
//! encoding cost do not grow with its length.

use crate::Error;
use audio::acoustic::{AcousticEncoder, WINDOW_SAMPLES};
use audio::wavlm::encode::{
    Layer, CONTEXT_SAMPLES, NEW_SAMPLES, WINDOW_FRAMES, WINDOW_SAMPLES as WAVLM_SAMPLES,
};
use audio::wavlm::WavLm;

/// Sample rate of the speech the encoders take, in Hz.
pub const SPEECH_RATE_HZ: u32 = 16_000;

/// How the checkpoint hears speech (its `config.toml` `audio.encoder`).
pub enum SpeechEncoder {
    /// The 57-d acoustic features of `audio::acoustic`.
    Acoustic,
    /// WavLM's last layer, interpolated to the motion rate (the peers' features).
    WavLm(Box<WavLm>),
}

/// The encoder a feed runs.
enum Encoder<'g> {
    Acoustic(Box<AcousticEncoder>),
    WavLm(&'g WavLm),
}

/// Frames per WavLM chunk at the motion rate.
const CHUNK_FRAMES: usize = WINDOW_FRAMES - audio::wavlm::encode::CONTEXT_FRAMES;

pub(crate) struct SpeechFeed<'g> {
    encoder: Encoder<'g>,
    dim: usize,
    /// Samples from `sample_offset` on (the ones a later frame still reads).
    samples: Vec<f32>,
    sample_offset: usize,
    /// Features `(frames, dim)` of the frames from `frame_offset` on.
    features: Vec<f32>,
    frame_offset: usize,
    /// Frames encoded so far (the end of `features`).
    encoded: usize,
    /// Samples handed to the encoder so far: what a test counts to see that a window's work is bounded.
    encoded_samples: u64,
}

impl<'g> SpeechFeed<'g> {
    /// A feed for `encoder` at `fps` frames per second, `dim` values per frame.
    pub fn new(encoder: &'g SpeechEncoder, fps: f64, dim: usize) -> Result<Self, Error> {
        let encoder = match encoder {
            SpeechEncoder::Acoustic => {
                Encoder::Acoustic(Box::new(AcousticEncoder::new(SPEECH_RATE_HZ, fps)?))
            }
            SpeechEncoder::WavLm(wavlm) => Encoder::WavLm(wavlm),
        };
        Ok(Self {
            encoder,
            dim,
            samples: vec![],
            sample_offset: 0,
            features: vec![],
            frame_offset: 0,
            encoded: 0,
            encoded_samples: 0,
        })
    }

    /// Samples received so far.
    pub fn received(&self) -> usize {
        self.sample_offset + self.samples.len()
    }

    /// Frames whose features are known.
    pub fn frames(&self) -> usize {
        self.encoded
    }

    pub fn encoded_samples(&self) -> u64 {
        self.encoded_samples
    }

    /// Frames of the whole speech received so far (`floor(len · fps / sr)`, as the encoders count).
    pub fn total_frames(&self) -> usize {
        match &self.encoder {
            Encoder::Acoustic(enc) => enc.n_frames(self.received()),
            Encoder::WavLm(_) => self.received() * 20 / SPEECH_RATE_HZ as usize,
        }
    }

    /// Adds samples and encodes every frame they complete.
    pub fn push(&mut self, samples: &[f32]) -> Result<(), Error> {
        self.samples.extend_from_slice(samples);
        self.encode(false)
    }

    /// The speech has ended: encodes the frames left, zeros past the end.
    pub fn finish(&mut self) -> Result<(), Error> {
        self.encode(true)
    }

    /// Features of frames `first..end` (all known, not yet forgotten), `(end − first, dim)`.
    pub fn rows(&self, first: usize, end: usize) -> &[f32] {
        let at = |f: usize| (f - self.frame_offset) * self.dim;
        &self.features[at(first)..at(end)]
    }

    /// Forgets the features before frame `first` (no later window reads them).
    pub fn forget_before(&mut self, first: usize) {
        let first = first.clamp(self.frame_offset, self.encoded);
        self.features.drain(..(first - self.frame_offset) * self.dim);
        self.frame_offset = first;
    }

    fn encode(&mut self, last: bool) -> Result<(), Error> {
        let (total, from) = (self.total_frames(), self.encoded);
        let part = Part { samples: &self.samples, offset: self.sample_offset };
        let (end, mut data, read) = match &mut self.encoder {
            Encoder::Acoustic(enc) => acoustic(enc, &part, from, total, last)?,
            Encoder::WavLm(wavlm) => wavlm_chunks(wavlm, &part, from, total, last)?,
        };
        if data.len() != (end - from) * self.dim {
            let got = data.len() / (end - from).max(1);
            return Err(crate::input_error(
                "audio",
                format!(
                    "the speech encoder gives {got} values per frame, the checkpoint expects {}",
                    self.dim
                ),
            ));
        }
        self.features.append(&mut data);
        self.encoded = end;
        self.encoded_samples += read;
        self.forget_samples();
        Ok(())
    }

    /// Drops the samples before the first one the next frame to encode reads.
    fn forget_samples(&mut self) {
        let first_read = match &self.encoder {
            Encoder::Acoustic(enc) => enc.window_start(self.encoded.saturating_sub(1)),
            Encoder::WavLm(_) => {
                ((self.encoded / CHUNK_FRAMES) * NEW_SAMPLES) as isize - CONTEXT_SAMPLES as isize
            }
        };
        let keep_from = (first_read.max(0) as usize).clamp(self.sample_offset, self.received());
        self.samples.drain(..keep_from - self.sample_offset);
        self.sample_offset = keep_from;
    }
}

/// The samples a feed holds: `samples[0]` is sample `offset` of the speech.
struct Part<'a> {
    samples: &'a [f32],
    offset: usize,
}

impl Part<'_> {
    fn end(&self) -> usize {
        self.offset + self.samples.len()
    }
}

/// Encodes the acoustic frames from `from` on whose windows the samples cover (all up to `total` when
/// `last`): (end frame, features, samples read).
fn acoustic(
    enc: &mut AcousticEncoder,
    part: &Part<'_>,
    from: usize,
    total: usize,
    last: bool,
) -> Result<(usize, Vec<f32>, u64), Error> {
    let window_end = |enc: &AcousticEncoder, t: usize| enc.window_start(t) + WINDOW_SAMPLES as isize;
    let mut end = total;
    // A frame whose window runs past the samples received waits for more (or the end of the speech).
    while !last && end > from && window_end(enc, end - 1) > part.end() as isize {
        end -= 1;
    }
    if end == from {
        return Ok((end, vec![], 0));
    }
    let rows = enc.encode_part(part.samples, part.offset, from..end)?;
    let first_read = enc.window_start(from.saturating_sub(1)).max(0);
    let read = (window_end(enc, end - 1).min(part.end() as isize) - first_read).max(0) as u64;
    Ok((end, rows.data, read))
}

/// Encodes the WavLM chunks from frame `from` (a chunk's first frame) on whose samples have all
/// arrived (the partial last one too when `last`): (end frame, features, samples read).
fn wavlm_chunks(
    wavlm: &WavLm,
    part: &Part<'_>,
    from: usize,
    total: usize,
    last: bool,
) -> Result<(usize, Vec<f32>, u64), Error> {
    let (mut data, mut end, mut read) = (vec![], from, 0u64);
    while end < total {
        let chunk = end / CHUNK_FRAMES;
        if !last && (chunk + 1) * NEW_SAMPLES > part.end() {
            break;
        }
        let rows = wavlm.motion_rate_chunk(part.samples, part.offset, chunk, Layer::Last)?;
        data.extend_from_slice(&rows.data);
        read += WAVLM_SAMPLES as u64;
        end = ((chunk + 1) * CHUNK_FRAMES).min(total);
    }
    data.truncate((end - from) * wavlm.config().hidden_size);
    Ok((end, data, read))
}
