//! Errors of the audio crate: every one names the file (or the input) and what was wrong.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: unsupported audio: {what}")]
    Unsupported { path: PathBuf, what: String },
    #[error("{path}: corrupt audio: {what}")]
    Corrupt { path: PathBuf, what: String },
    #[error("{path}: no audio samples in the file")]
    Empty { path: PathBuf },
    #[error("{path}: {duration_s:.1} s of audio is longer than the limit of {max_s:.1} s (LoadOptions::max_duration_s)")]
    TooLong { path: PathBuf, duration_s: f64, max_s: f64 },
    #[error("resampling {from_hz} Hz to {to_hz} Hz: {what}")]
    Resample { from_hz: u32, to_hz: u32, what: String },
    #[error("{path}: {what}")]
    Weights { path: PathBuf, what: String },
    #[error("{what}")]
    Input { what: String },
    /// A setting out of its range; `name` is the setting as the CLI's flags and the service's fields
    /// spell it, and the message starts with it.
    #[error("{name} {value}: expected {expected}")]
    InvalidSetting { name: &'static str, value: String, expected: String },
}

impl Error {
    /// The setting at fault, for [`Error::InvalidSetting`].
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            Error::InvalidSetting { name, .. } => Some(name),
            _ => None,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
