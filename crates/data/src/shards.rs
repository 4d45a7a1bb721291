//! The split shards: each clip's cached features concatenated, motion normalised with the training
//! statistics, as little-endian f32 (`train.motion.f32`, `train.audio.f32`, `train.text.f32`, `valid.*`).

use crate::cache::{CacheEntry, Stream, TakeCache};
use crate::error::Result;
use crate::layout::Split;
use crate::manifest::Clip;
use crate::mapped::MappedF32;
use motion::stats::Stats;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `<dataset>/<split>.<stream>.f32`.
pub fn shard_path(dataset: &Path, split: Split, stream: Stream) -> PathBuf {
    dataset.join(format!("{}.{}.f32", split.name(), stream.name()))
}

/// f64 statistics of the raw motion of `clips` (the training split).
pub fn training_stats(cache: &TakeCache, clips: &[(&Clip, &CacheEntry)]) -> Result<Stats> {
    let maps = map_all(cache, clips, Stream::Motion)?;
    let frames = maps.iter().map(|m| m.values());
    Ok(Stats::compute(frames, motion::features::layout::DIMS)?)
}

/// Writes the shards of one split (`clips` in shard order), each file atomically.
pub fn write_split(
    dataset: &Path,
    split: Split,
    cache: &TakeCache,
    clips: &[(&Clip, &CacheEntry)],
    stats: &Stats,
    text: bool,
) -> Result<()> {
    let motion = map_all(cache, clips, Stream::Motion)?;
    fileio::write_atomic_with(&shard_path(dataset, split, Stream::Motion), |w| {
        for m in &motion {
            let raw: Vec<f64> = m.values().iter().map(|&x| x as f64).collect();
            let normalised = stats.normalise(&raw).map_err(std::io::Error::other)?;
            for x in normalised {
                w.write_all(&(x as f32).to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    let mut streams = vec![Stream::Audio];
    if text {
        streams.push(Stream::Text);
    }
    for stream in streams {
        let maps = map_all(cache, clips, stream)?;
        fileio::write_atomic_with(&shard_path(dataset, split, stream), |w| {
            maps.iter().try_for_each(|m| w.write_all(bytemuck::cast_slice(m.values())))
        })?;
    }
    Ok(())
}

fn map_all(cache: &TakeCache, clips: &[(&Clip, &CacheEntry)], stream: Stream) -> Result<Vec<MappedF32>> {
    clips.iter().map(|(clip, entry)| cache.map(&clip.name, entry, stream)).collect()
}
