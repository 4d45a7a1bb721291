//! Per-take features cached inside the dataset (`cache/`), so runs are resumable and incremental.
//!
//! A take `NAME` has `NAME.motion.f32` (raw 1141-d features), `NAME.audio.f32`, `NAME.text.f32` (with
//! word vectors) and, written last as the commit point, `NAME.json`: a [`CacheEntry`] with the input
//! stamps, the key they hash to and the shapes. All are written atomically, so an interrupted run leaves
//! either a complete entry or none, and the next run computes only what is missing or changed.
//! Entries of takes no longer in the corpus are kept (a take skipped for a while is not recomputed
//! when it comes back); delete `cache/` to reclaim their space.

use crate::error::{Error, Result};
use crate::inputs::{sha256_parts, FileStamp};
use crate::mapped::{write_f32, MappedF32};
use crate::take::TakeFeatures;
use motion::features::layout::DIMS;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The folder inside a dataset.
pub const CACHE_DIR: &str = "cache";

/// What a cached take was computed from, and its shapes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CacheEntry {
    /// SHA-256 over the input hashes and the options ([`CacheEntry::key_of`]).
    pub key: String,
    pub bvh: FileStamp,
    pub wav: FileStamp,
    pub transcript: Option<FileStamp>,
    /// [`crate::take::FeatureOptions::fingerprint`].
    pub options: String,
    pub frames: usize,
    pub audio_dim: usize,
    pub text_dim: Option<usize>,
    pub words: usize,
    pub oov_words: usize,
}

impl CacheEntry {
    /// The key of a take's inputs.
    pub fn key_of(bvh: &FileStamp, wav: &FileStamp, transcript: Option<&FileStamp>, options: &str) -> String {
        let transcript = transcript.map_or("", |t| t.sha256.as_str());
        sha256_parts(&[bvh.sha256.as_str(), wav.sha256.as_str(), transcript, options])
    }
}

/// The three feature streams of a take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    Motion,
    Audio,
    Text,
}

impl Stream {
    pub fn name(self) -> &'static str {
        match self {
            Stream::Motion => "motion",
            Stream::Audio => "audio",
            Stream::Text => "text",
        }
    }
}

/// The cache folder of a dataset.
#[derive(Debug, Clone)]
pub struct TakeCache {
    dir: PathBuf,
}

impl TakeCache {
    /// The cache of the dataset at `dataset` (created when missing).
    pub fn new(dataset: &Path) -> Result<Self> {
        let dir = dataset.join(CACHE_DIR);
        std::fs::create_dir_all(&dir).map_err(crate::error::io_at(&dir))?;
        Ok(Self { dir })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn entry_path(&self, take: &str) -> PathBuf {
        self.dir.join(format!("{take}.json"))
    }

    pub fn stream_path(&self, take: &str, stream: Stream) -> PathBuf {
        self.dir.join(format!("{take}.{}.f32", stream.name()))
    }

    /// The entry of `take`, if one was written and parses (a broken one is logged and ignored).
    pub fn entry(&self, take: &str) -> Option<CacheEntry> {
        let path = self.entry_path(take);
        let text = std::fs::read_to_string(&path).ok()?;
        serde_json::from_str(&text)
            .map_err(|e| tracing::warn!("{}: unreadable cache entry ({e}); rebuilding", path.display()))
            .ok()
    }

    /// Removes the entry, writes the features, then the entry. Removing it first matters when the
    /// previous entry's key comes back (an input edited, the run killed, the edit undone): its stream
    /// files would otherwise be taken as complete while holding the killed run's features.
    pub fn write(&self, take: &str, entry: &CacheEntry, features: &TakeFeatures) -> Result<()> {
        let path = self.entry_path(take);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(crate::error::io_at(&path)(e)),
            _ => {}
        }
        write_f32(&self.stream_path(take, Stream::Motion), &features.motion)?;
        write_f32(&self.stream_path(take, Stream::Audio), &features.audio)?;
        if let Some(text) = &features.text {
            write_f32(&self.stream_path(take, Stream::Text), text)?;
        }
        self.write_entry(take, entry)
    }

    /// Writes only the entry (new stamps of unchanged inputs).
    pub fn write_entry(&self, take: &str, entry: &CacheEntry) -> Result<()> {
        let path = self.entry_path(take);
        let json = serde_json::to_vec_pretty(entry)
            .map_err(|e| Error::Manifest { path: path.clone(), message: e.to_string() })?;
        Ok(fileio::write_atomic(&path, &json)?)
    }

    /// Maps one stream of a cached take, checking its size against the entry.
    pub fn map(&self, take: &str, entry: &CacheEntry, stream: Stream) -> Result<MappedF32> {
        let dim = match stream {
            Stream::Motion => DIMS,
            Stream::Audio => entry.audio_dim,
            Stream::Text => entry.text_dim.unwrap_or(0),
        };
        let what = format!("{} frames × {dim} {} values", entry.frames, stream.name());
        MappedF32::open(&self.stream_path(take, stream), entry.frames * dim, &what)
    }

    /// Whether every stream file of the entry exists with the right size.
    pub fn is_complete(&self, take: &str, entry: &CacheEntry) -> bool {
        let mut streams = vec![Stream::Motion, Stream::Audio];
        if entry.text_dim.is_some() {
            streams.push(Stream::Text);
        }
        streams.into_iter().all(|s| self.map(take, entry, s).is_ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamp(name: &str) -> FileStamp {
        FileStamp { path: name.into(), bytes: 1, modified_ns: 0, sha256: name.into() }
    }

    fn entry(key: &str, text_dim: Option<usize>) -> CacheEntry {
        CacheEntry {
            key: key.into(),
            bvh: stamp("a.bvh"),
            wav: stamp("a.wav"),
            transcript: None,
            options: "o".into(),
            frames: 2,
            audio_dim: 3,
            text_dim,
            words: 0,
            oov_words: 0,
        }
    }

    fn features(value: f32, text: bool) -> TakeFeatures {
        TakeFeatures {
            frames: 2,
            motion: vec![value; 2 * DIMS],
            audio: vec![value; 6],
            text: text.then(|| vec![value; 8]),
            words: 0,
            oov_words: 0,
        }
    }

    #[test]
    fn an_interrupted_rewrite_leaves_no_entry_over_other_features() {
        let dir = tempfile::tempdir().unwrap();
        let cache = TakeCache::new(dir.path()).unwrap();
        cache.write("t", &entry("A", None), &features(1.0, false)).unwrap();
        assert!(cache.entry("t").is_some_and(|e| cache.is_complete("t", &e)));
        // The rewrite fails after the motion and audio files (a folder where the text file goes), as a
        // run killed there would stop: the old entry must not vouch for the new files.
        std::fs::create_dir(cache.stream_path("t", Stream::Text)).unwrap();
        assert!(cache.write("t", &entry("B", Some(4)), &features(2.0, true)).is_err());
        assert_eq!(cache.entry("t"), None);
    }
}
