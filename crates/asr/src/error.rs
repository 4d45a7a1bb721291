//! Errors of speech recognition: each names the file and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A model folder or file that is not a Whisper checkpoint this crate can run.
    #[error("{path}: {what}")]
    Model { path: PathBuf, what: String },
    /// A `tokenizer.json` missing, unreadable, or not the model's.
    #[error("{path}: {what}")]
    Tokenizer { path: PathBuf, what: String },
    #[error(transparent)]
    Audio(#[from] audio::Error),
    /// A setting out of its range; `name` is the setting as the CLI spells it.
    #[error("{name} {value}: expected {expected}")]
    InvalidSetting { name: &'static str, value: String, expected: String },
    #[error("{what}")]
    Input { what: String },
}

impl Error {
    pub(crate) fn model(path: &std::path::Path, what: impl Into<String>) -> Self {
        Error::Model { path: path.to_owned(), what: what.into() }
    }

    pub(crate) fn tokenizer(path: &std::path::Path, what: impl Into<String>) -> Self {
        Error::Tokenizer { path: path.to_owned(), what: what.into() }
    }

    /// The setting at fault, for [`Error::InvalidSetting`].
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            Error::InvalidSetting { name, .. } => Some(name),
            _ => None,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
