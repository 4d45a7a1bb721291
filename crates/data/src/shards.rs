//! The split shards: each clip's cached features concatenated, motion and speech features normalised
//! with the training statistics, as little-endian f32 (`train.motion.f32`, `train.audio.f32`,
//! `train.text.f32`, `valid.*`). Raw speech features span hundreds of units (dB, cepstra) against the
//! onset strength's few: normalised, every one starts on an equal footing in the audio projection.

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

/// f64 statistics of the raw motion of `clips` (the training split), with those of their speech
/// features (`audio_dim` values a frame) as [`Stats::audio`].
pub fn training_stats(cache: &TakeCache, clips: &[(&Clip, &CacheEntry)], audio_dim: usize) -> Result<Stats> {
    let of = |stream: Stream, dims: usize| -> Result<Stats> {
        let maps = map_all(cache, clips, stream)?;
        Ok(Stats::compute(maps.iter().map(|m| m.values()), dims)?)
    };
    let mut stats = of(Stream::Motion, motion::features::layout::DIMS)?;
    stats.audio = Some(Box::new(of(Stream::Audio, audio_dim)?));
    Ok(stats)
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
    write_normalised(&shard_path(dataset, split, Stream::Motion), &motion, stats)?;
    if let Some(audio_stats) = &stats.audio {
        let audio = map_all(cache, clips, Stream::Audio)?;
        write_normalised(&shard_path(dataset, split, Stream::Audio), &audio, audio_stats)?;
    }
    if text {
        let maps = map_all(cache, clips, Stream::Text)?;
        fileio::write_atomic_with(&shard_path(dataset, split, Stream::Text), |w| {
            maps.iter().try_for_each(|m| w.write_all(bytemuck::cast_slice(m.values())))
        })?;
    }
    Ok(())
}

/// The clips' features `(x − mean) / max(std, 0.01)` (in f64), as f32, into one shard.
fn write_normalised(path: &Path, clips: &[MappedF32], stats: &Stats) -> Result<()> {
    fileio::write_atomic_with(path, |w| {
        for m in clips {
            let raw: Vec<f64> = m.values().iter().map(|&x| x as f64).collect();
            let normalised = stats.normalise(&raw).map_err(std::io::Error::other)?;
            for x in normalised {
                w.write_all(&(x as f32).to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    Ok(())
}

fn map_all(cache: &TakeCache, clips: &[(&Clip, &CacheEntry)], stream: Stream) -> Result<Vec<MappedF32>> {
    clips.iter().map(|(clip, entry)| cache.map(&clip.name, entry, stream)).collect()
}
