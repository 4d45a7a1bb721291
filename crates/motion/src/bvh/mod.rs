//! BVH motion files: [`Bvh`] holds a skeleton, the frame time and the raw channel values, exactly as
//! the file has them; [`Bvh::local_pose`] turns them into local rotations and translations.

mod cursor;
mod error;
mod pose;
mod reader;
mod writer;

pub use error::{BvhError, SyntaxError};

use crate::skeleton::Skeleton;
use std::path::Path;

/// How strictly to read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Accept a `Frames:` count larger than the motion lines present: read the lines there are and log a
    /// warning, instead of failing. (Lines beyond the count are always left with a warning.)
    pub lenient: bool,
}

/// A BVH motion: the skeleton, the frame time and every channel value.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    pub skeleton: Skeleton,
    /// Seconds between frames (`Frame Time:`); positive.
    pub frame_time_s: f64,
    /// `frames × skeleton.channel_count()` values, row-major, each row in file order (joint by joint, each
    /// joint's channels in its CHANNELS order). Positions in file units, rotations in degrees.
    pub values: Vec<f64>,
}

impl Bvh {
    /// Number of frames: `values.len() / channel_count` (0 when the skeleton has no channels).
    pub fn frames(&self) -> usize {
        self.values.len().checked_div(self.skeleton.channel_count()).unwrap_or(0)
    }

    /// Frames per second, `1 / frame_time_s`.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_s
    }

    /// Duration in seconds: `frames × frame_time_s`.
    pub fn duration_s(&self) -> f64 {
        self.frames() as f64 * self.frame_time_s
    }

    /// The values of one frame (one motion line); panics if `frame >= frames()`.
    pub fn frame(&self, frame: usize) -> &[f64] {
        let c = self.skeleton.channel_count();
        &self.values[frame * c..(frame + 1) * c]
    }

    /// Parses BVH text. `path_for_errors` only names the source in error messages.
    pub fn parse(text: &str, path_for_errors: impl AsRef<Path>, opts: ReadOptions) -> Result<Bvh, BvhError> {
        Self::parse_bytes(text.as_bytes(), path_for_errors, opts)
    }

    /// Parses BVH bytes (ASCII or UTF-8; invalid UTF-8 in names is replaced by U+FFFD).
    pub fn parse_bytes(
        bytes: &[u8],
        path_for_errors: impl AsRef<Path>,
        opts: ReadOptions,
    ) -> Result<Bvh, BvhError> {
        reader::parse(bytes, path_for_errors.as_ref(), opts)
    }

    /// Reads and parses a BVH file.
    pub fn read(path: impl AsRef<Path>, opts: ReadOptions) -> Result<Bvh, BvhError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| BvhError::Io { path: path.into(), source })?;
        Self::parse_bytes(&bytes, path, opts)
    }

    /// Writes the canonical text ([`std::fmt::Display`]) to `path` atomically. Fails, writing nothing, if a
    /// value or the frame time is not finite or the values do not fill whole frames.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), BvhError> {
        self.check_writable()?;
        fileio::write_atomic(path.as_ref(), self.to_string().as_bytes())?;
        Ok(())
    }

    fn check_writable(&self) -> Result<(), BvhError> {
        let columns = self.skeleton.channel_count();
        if !(self.frame_time_s.is_finite() && self.frame_time_s > 0.0) {
            return Err(BvhError::Invalid(format!("frame time {} s is not positive", self.frame_time_s)));
        }
        if self.values.len() != self.frames() * columns {
            let n = self.values.len();
            return Err(BvhError::Invalid(format!("{n} values do not fill whole frames of {columns}")));
        }
        match self.values.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(BvhError::Invalid(format!(
                "value {} of frame {} is {}",
                i % columns + 1,
                i / columns,
                self.values[i]
            ))),
            None => Ok(()),
        }
    }
}
