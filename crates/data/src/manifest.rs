//! `manifest.json`: what a dataset holds and where (DESIGN.md §4).
//!
//! Shards are per split, frame-aligned: clip `c` of split `s` occupies frames `offset .. offset + frames`
//! of `s.motion.f32` (`× features` values a frame), `s.audio.f32` (`× audio.dim`) and, for text
//! datasets, `s.text.f32` (`× text_dim`). Its windows are numbered `first_window ..` within the split;
//! window `k` of the clip starts at clip frame `k · stride`.

use crate::error::{io_at, Error, Result};
use crate::inputs::FileStamp;
use crate::layout::Split;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const MANIFEST_FILE: &str = "manifest.json";
/// The `format` field of every manifest.
pub const FORMAT: &str = "ohgesture-dataset";
/// Bumped when the layout changes incompatibly.
/// 2: audio shards hold speech features normalised with the training statistics (1: raw).
pub const FORMAT_VERSION: u32 = 2;

/// Windows of `window` frames every `stride` frames in a clip of `frames` frames:
/// `floor((frames − window) / stride) + 1`, or 0 for a clip shorter than one window.
///
/// The peers compute `floor((L − 88) / 10)` (PEERS.md §C.7, no `+ 1`), dropping the last window that
/// fits; we keep it.
pub fn window_count(frames: usize, window: usize, stride: usize) -> usize {
    if frames < window || stride == 0 {
        0
    } else {
        (frames - window) / stride + 1
    }
}

/// The audio features of a dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AudioInfo {
    /// `acoustic`, `wavlm-large`, … (a checkpoint's `audio.encoder`).
    pub encoder: String,
    pub dim: usize,
}

/// Totals of one split.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitInfo {
    pub clips: usize,
    pub frames: usize,
    pub windows: usize,
}

/// The input files a clip was built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipInputs {
    pub bvh: FileStamp,
    pub wav: FileStamp,
    pub transcript: Option<FileStamp>,
}

/// One take in the dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    pub name: String,
    pub style: String,
    /// Index into the manifest's `emotions`.
    pub emotion: usize,
    pub split: Split,
    /// Clip length `L = min(motion frames, audio frames)`.
    pub frames: usize,
    /// First frame of the clip in its split's shards.
    pub offset: usize,
    /// Index of the clip's first window among its split's windows.
    pub first_window: usize,
    pub windows: usize,
    /// Whether a transcript gave its text (else zeros, in a text dataset).
    pub transcript: bool,
    /// The cache key of its inputs and options.
    pub key: String,
    pub inputs: ClipInputs,
}

/// The dataset description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// Frames per second of every stream.
    pub fps: f64,
    /// Frames per training window (seed frames included).
    pub window: usize,
    pub stride: usize,
    pub seed_frames: usize,
    /// Motion values per frame (1141).
    pub features: usize,
    pub audio: AudioInfo,
    /// Word-vector values per frame, `None` without text.
    pub text_dim: Option<usize>,
    /// Emotion names in one-hot order.
    pub emotions: Vec<String>,
    pub train: SplitInfo,
    pub valid: SplitInfo,
    /// Clips of the training split first, then the validation split, each in shard order.
    pub clips: Vec<Clip>,
    /// SHA-256 over everything the shards depend on: an equal key means the shards are up to date.
    pub build_key: String,
}

impl Manifest {
    pub fn split(&self, split: Split) -> &SplitInfo {
        match split {
            Split::Train => &self.train,
            Split::Valid => &self.valid,
        }
    }

    /// Reads and checks a manifest.
    pub fn read(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path).map_err(io_at(path))?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| Error::Manifest {
            path: path.into(),
            message: format!("not a dataset manifest: {e}"),
        })?;
        manifest.check().map_err(|message| Error::Manifest { path: path.into(), message })?;
        Ok(manifest)
    }

    /// Writes it atomically (pretty JSON).
    pub fn write(&self, path: &Path) -> Result<()> {
        let json = serde_json::to_vec_pretty(self)
            .map_err(|e| Error::Manifest { path: path.into(), message: e.to_string() })?;
        Ok(fileio::write_atomic(path, &json)?)
    }

    /// Internal consistency: format, version, shapes, and that the clips tile each split's shards and
    /// windows exactly as the totals say.
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.format != FORMAT || self.version != FORMAT_VERSION {
            return Err(format!(
                "format '{}' version {}, expected '{FORMAT}' version {FORMAT_VERSION} (prepare it again)",
                self.format, self.version
            ));
        }
        let dims = motion::features::layout::DIMS;
        if self.features != dims || self.window == 0 || self.stride == 0 || self.seed_frames > self.window {
            return Err(format!(
                "features {} (expected {dims}), window {}, stride {}, seed_frames {} do not fit",
                self.features, self.window, self.stride, self.seed_frames
            ));
        }
        for split in Split::ALL {
            let mut total = SplitInfo::default();
            for c in self.clips.iter().filter(|c| c.split == split) {
                let expected = window_count(c.frames, self.window, self.stride);
                if c.offset != total.frames || c.first_window != total.windows || c.windows != expected {
                    return Err(format!(
                        "clip '{}': offset {}, first_window {}, windows {} (expected {}, {}, {expected})",
                        c.name, c.offset, c.first_window, c.windows, total.frames, total.windows
                    ));
                }
                if c.emotion >= self.emotions.len() {
                    return Err(format!(
                        "clip '{}': emotion {} of {}",
                        c.name,
                        c.emotion,
                        self.emotions.len()
                    ));
                }
                total.clips += 1;
                total.frames += c.frames;
                total.windows += c.windows;
            }
            if &total != self.split(split) {
                return Err(format!(
                    "{} totals {:?} disagree with its clips {total:?}",
                    split.name(),
                    self.split(split)
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_keep_the_last_one_that_fits() {
        assert_eq!(window_count(87, 88, 10), 0);
        assert_eq!(window_count(88, 88, 10), 1);
        assert_eq!(window_count(97, 88, 10), 1);
        assert_eq!(window_count(98, 88, 10), 2);
        // The OHG dump's 2359-frame clip: the peers' 227 windows, plus the last one.
        assert_eq!(window_count(2359, 88, 10), 228);
        assert_eq!(window_count(100, 88, 0), 0);
    }
}
