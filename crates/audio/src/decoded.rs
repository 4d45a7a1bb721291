//! What every decoder returns, and the duration limit every decoder applies.

use crate::{Error, Result};
use std::path::PathBuf;

/// Decoded audio before the mono mix: interleaved samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    pub interleaved: Vec<f32>,
    pub channels: usize,
    pub sample_rate_hz: u32,
}

impl Decoded {
    /// The channel mean, one value per frame.
    pub fn to_mono(&self) -> Vec<f32> {
        if self.channels == 1 {
            return self.interleaved.clone();
        }
        self.interleaved
            .chunks_exact(self.channels)
            .map(|f| (f.iter().map(|&s| s as f64).sum::<f64>() / self.channels as f64) as f32)
            .collect()
    }
}

/// The duration check, applied to the header's length and again while samples arrive.
pub(crate) struct DurationLimit {
    pub path: PathBuf,
    pub max_s: f64,
}

impl DurationLimit {
    pub fn check(&self, frames: u64, rate_hz: u32) -> Result<()> {
        let duration_s = frames as f64 / rate_hz.max(1) as f64;
        if duration_s > self.max_s {
            return Err(Error::TooLong { path: self.path.clone(), duration_s, max_s: self.max_s });
        }
        Ok(())
    }
}
