//! Reading a prepared dataset: the manifest, the statistics and zero-copy windows into memory-mapped
//! shards.

use crate::cache::Stream;
use crate::error::{Error, Result};
use crate::layout::Split;
use crate::manifest::{Clip, Manifest, MANIFEST_FILE};
use crate::mapped::MappedF32;
use crate::shards::shard_path;
use motion::stats::{Stats, STATS_FILE};
use std::path::{Path, PathBuf};

/// One training window: slices into the shards, frame-major.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window<'a> {
    /// `window × 1141` normalised motion (the first `seed_frames` frames are the seed).
    pub motion: &'a [f32],
    /// `window × audio.dim` audio features.
    pub audio: &'a [f32],
    /// `window × text_dim` word vectors, for a text dataset.
    pub text: Option<&'a [f32]>,
    /// Index into the manifest's `emotions`.
    pub emotion: usize,
    /// The clip's name.
    pub clip: &'a str,
    /// Where the window starts in its clip, in frames.
    pub start_frame: usize,
}

/// The memory-mapped shards of one split.
#[derive(Debug)]
struct SplitShards {
    motion: MappedF32,
    audio: MappedF32,
    text: Option<MappedF32>,
    /// Indices (into the manifest's clips) of this split's clips, in window order.
    clips: Vec<usize>,
}

/// A prepared dataset, opened for reading.
#[derive(Debug)]
pub struct Dataset {
    dir: PathBuf,
    manifest: Manifest,
    stats: Stats,
    splits: [SplitShards; 2],
}

impl Dataset {
    /// Opens `dir`: reads and checks `manifest.json`, reads `stats.safetensors`, and maps the shards,
    /// checking each file's size against the manifest.
    pub fn open(dir: &Path) -> Result<Dataset> {
        if !dir.is_dir() {
            return Err(Error::NoFolder { path: dir.into() });
        }
        let manifest = Manifest::read(&dir.join(MANIFEST_FILE))?;
        let stats_path = dir.join(STATS_FILE);
        let stats = Stats::read_safetensors(&stats_path)?;
        if stats.dims() != manifest.features {
            return Err(Error::Manifest {
                path: stats_path,
                message: format!("{} dims, the manifest has {} features", stats.dims(), manifest.features),
            });
        }
        let splits = [open_split(dir, &manifest, Split::Train)?, open_split(dir, &manifest, Split::Valid)?];
        Ok(Dataset { dir: dir.into(), manifest, stats, splits })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The manifest: fps, window, stride, seed frames, feature widths, emotions, clips.
    pub fn info(&self) -> &Manifest {
        &self.manifest
    }

    /// The training statistics the motion was normalised with.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Number of windows in `split`.
    pub fn windows(&self, split: Split) -> usize {
        self.manifest.split(split).windows
    }

    /// The clips of `split`, in window order.
    pub fn clips(&self, split: Split) -> impl Iterator<Item = &Clip> {
        self.splits[split.index()].clips.iter().map(|&c| &self.manifest.clips[c])
    }

    /// Window `i` of `split` (windows numbered clip by clip, `stride` frames apart within a clip).
    ///
    /// Panics when `i >= self.windows(split)`, like slice indexing.
    pub fn window(&self, split: Split, i: usize) -> Window<'_> {
        let shards = &self.splits[split.index()];
        let total = self.windows(split);
        assert!(i < total, "window {i} of the {} split, which has {total}", split.name());
        let position = shards.clips.partition_point(|&c| self.manifest.clips[c].first_window <= i) - 1;
        let clip = &self.manifest.clips[shards.clips[position]];
        let m = &self.manifest;
        let start_frame = (i - clip.first_window) * m.stride;
        let first = clip.offset + start_frame;
        Window {
            motion: rows(shards.motion.values(), first, m.window, m.features),
            audio: rows(shards.audio.values(), first, m.window, m.audio.dim),
            text: shards.text.as_ref().zip(m.text_dim).map(|(t, dim)| rows(t.values(), first, m.window, dim)),
            emotion: clip.emotion,
            clip: &clip.name,
            start_frame,
        }
    }
}

/// Frames `first .. first + count` of a frame-major array of `dim` values a frame.
fn rows(values: &[f32], first: usize, count: usize, dim: usize) -> &[f32] {
    &values[first * dim..(first + count) * dim]
}

fn open_split(dir: &Path, manifest: &Manifest, split: Split) -> Result<SplitShards> {
    let frames = manifest.split(split).frames;
    let map = |stream: Stream, dim: usize| {
        let what = format!("{frames} frames × {dim} {} values of the {} split", stream.name(), split.name());
        MappedF32::open(&shard_path(dir, split, stream), frames * dim, &what)
    };
    Ok(SplitShards {
        motion: map(Stream::Motion, manifest.features)?,
        audio: map(Stream::Audio, manifest.audio.dim)?,
        text: manifest.text_dim.map(|dim| map(Stream::Text, dim)).transpose()?,
        clips: (0..manifest.clips.len()).filter(|&c| manifest.clips[c].split == split).collect(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_dataset_can_feed_worker_threads() {
        fn send_sync<T: Send + Sync>() {}
        send_sync::<super::Dataset>();
    }
}
