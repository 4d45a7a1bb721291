//! One take's features at the motion rate: 1141-d motion (raw, not yet normalised), audio features and,
//! with word vectors, the transcript's vectors per frame, all cut to the clip length
//! `L = min(motion frames, audio frames)`.

use crate::error::{Error, Result};
use crate::layout::Take;
use audio::wavlm::{encode::Layer, WavLm};
use motion::features::{encode_bvh, layout::DIMS, FeatureError, FrameRate};
use motion::zeggs::SkeletonMismatch;
use motion::{Bvh, ReadOptions};
use std::path::Path;
use std::sync::Arc;

/// Bumped whenever the per-take computation changes, so caches of older versions are rebuilt.
pub const FEATURES_VERSION: u32 = 1;

/// The audio encoder, as recorded in the manifest (`acoustic`, `wavlm-large`, …).
#[derive(Clone)]
pub enum AudioEncoder {
    /// `audio::acoustic` ([`audio::acoustic::ACOUSTIC_DIM`] values a frame).
    Acoustic,
    /// WavLM's last layer after the final layer norm, at 20 fps (the peers' windows).
    Wavlm { model: Arc<WavLm>, name: String, identity: String },
}

impl AudioEncoder {
    /// A WavLM loaded from `weights` (named `wavlm-large` for the Large shape, else `wavlm`).
    pub fn wavlm(model: WavLm, weights: &Path) -> Result<Self> {
        let c = model.config();
        let name = if c.hidden_size == 1024 && c.num_hidden_layers == 24 { "wavlm-large" } else { "wavlm" };
        Ok(AudioEncoder::Wavlm {
            name: name.into(),
            identity: crate::inputs::identity(weights)?,
            model: Arc::new(model),
        })
    }

    pub fn name(&self) -> &str {
        match self {
            AudioEncoder::Acoustic => "acoustic",
            AudioEncoder::Wavlm { name, .. } => name,
        }
    }

    /// Values per frame.
    pub fn dim(&self) -> usize {
        match self {
            AudioEncoder::Acoustic => audio::acoustic::ACOUSTIC_DIM,
            AudioEncoder::Wavlm { model, .. } => model.config().hidden_size,
        }
    }
}

/// Word vectors for the text condition, with the identity of their file.
#[derive(Clone)]
pub struct TextVectors {
    pub vectors: Arc<text::Vectors>,
    pub identity: String,
}

impl TextVectors {
    /// Opens a vector file (through its cache beside it, see [`text::Vectors::open`]).
    pub fn open(path: &Path) -> Result<Self> {
        let vectors = text::Vectors::open(path, &text::CachePolicy::Beside)?;
        Ok(Self { vectors: Arc::new(vectors), identity: crate::inputs::identity(path)? })
    }
}

/// Everything that decides a take's features.
#[derive(Clone)]
pub struct FeatureOptions {
    /// Motion frames per second (20 for the peers).
    pub fps: f64,
    pub audio: AudioEncoder,
    pub vectors: Option<TextVectors>,
    /// EBU R128 loudness normalisation of the speech to −23 LUFS before encoding.
    pub loudness: bool,
}

impl FeatureOptions {
    pub fn text_dim(&self) -> Option<usize> {
        self.vectors.as_ref().map(|v| v.vectors.dim())
    }

    /// A canonical description of these options: part of every take's cache key.
    pub fn fingerprint(&self) -> String {
        let encoder = match &self.audio {
            AudioEncoder::Acoustic => "acoustic".to_string(),
            AudioEncoder::Wavlm { name, identity, .. } => format!("{name} {identity}"),
        };
        let vectors = self.vectors.as_ref().map_or("none", |v| v.identity.as_str());
        format!(
            "features v{FEATURES_VERSION}; fps {}; audio {encoder}; loudness {}; vectors {vectors}",
            self.fps, self.loudness
        )
    }
}

/// A take's frames, row-major f32: `frames × 1141` motion, `frames × audio_dim`, `frames × text_dim`.
#[derive(Debug, Clone, PartialEq)]
pub struct TakeFeatures {
    pub frames: usize,
    pub motion: Vec<f32>,
    pub audio: Vec<f32>,
    pub text: Option<Vec<f32>>,
    /// Words placed from the transcript (0 without one).
    pub words: usize,
    /// Of those, words not in the vocabulary (zeros).
    pub oov_words: usize,
}

/// Computes the features of `take`.
pub fn compute(take: &Take, options: &FeatureOptions) -> Result<TakeFeatures> {
    let motion = motion_features(&take.bvh, options.fps)?;
    let motion_frames = motion.len() / DIMS;
    let (audio, audio_dim) = audio_features(&take.wav, options)?;
    let frames = motion_frames.min(audio.len() / audio_dim);
    let mut out = TakeFeatures {
        frames,
        motion: motion[..frames * DIMS].to_vec(),
        audio: audio[..frames * audio_dim].to_vec(),
        text: None,
        words: 0,
        oov_words: 0,
    };
    if let Some(v) = &options.vectors {
        out.text = Some(match &take.transcript {
            Some(path) => {
                let aligned = text_features(path, v, frames, options.fps)?;
                (out.words, out.oov_words) = (aligned.words, aligned.oov_words.len());
                aligned.data
            }
            None => vec![0.0; frames * v.vectors.dim()],
        });
    }
    Ok(out)
}

/// `frames × 1141` features of a BVH at `fps` (f64 as the peers compute them, stored f32).
fn motion_features(path: &Path, fps: f64) -> Result<Vec<f32>> {
    let bvh = Bvh::read(path, ReadOptions::default())?;
    let encoded = encode_bvh(&bvh, FrameRate::Fps(fps)).map_err(|source| match source {
        FeatureError::Skeleton(SkeletonMismatch::Joints { missing, unexpected }) if !missing.is_empty() => {
            Error::Skeleton {
                path: path.into(),
                first_missing: missing[0].clone(),
                detail: format!(
                    "{} of 75 joints missing, {} unexpected joints such as [{}]",
                    missing.len(),
                    unexpected.len(),
                    unexpected.iter().take(3).cloned().collect::<Vec<_>>().join(", ")
                ),
            }
        }
        source => Error::Features { path: path.into(), source },
    })?;
    Ok(encoded.values.iter().map(|&x| x as f32).collect())
}

/// Audio features at the motion rate, and their width.
fn audio_features(path: &Path, options: &FeatureOptions) -> Result<(Vec<f32>, usize)> {
    let mut load = audio::LoadOptions::default();
    if options.loudness {
        load = load.with_loudness();
    }
    let wave = audio::load(path, &load)?;
    let encode_err = |source| Error::AudioEncode { path: path.into(), source };
    let mat = match &options.audio {
        AudioEncoder::Acoustic => {
            audio::acoustic::encode(&wave.samples, wave.sample_rate_hz, options.fps).map_err(encode_err)?
        }
        AudioEncoder::Wavlm { model, .. } => {
            model.encode_motion_rate(&wave.samples, Layer::Last, &mut |_, _| {}).map_err(encode_err)?
        }
    };
    Ok((mat.data, mat.cols))
}

/// The transcript's word vectors on `frames` frames (OHGesture's alignment).
fn text_features(path: &Path, v: &TextVectors, frames: usize, fps: f64) -> Result<text::Aligned> {
    let transcript = text::read_transcript(path, &text::ReadOptions::default())?;
    if !transcript.timed {
        return Err(Error::Untimed { path: path.into() });
    }
    // As `generate` aligns: fastText subword vectors for unknown words when the file has them.
    let oov = if v.vectors.subwords().is_some() { text::Oov::Subword } else { text::Oov::Zeros };
    let options = text::AlignOptions { fps, n_frames: frames, oov, lookup: text::Lookup::Fallback };
    Ok(text::align(&transcript.words, &v.vectors, &options)?)
}
