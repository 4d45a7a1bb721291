use std::path::PathBuf;

/// Every failure of this crate says which input was wrong and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input array or parameter has the wrong shape or value.
    #[error("{what}: {message}")]
    Input { what: String, message: String },
    /// A numerical routine failed (e.g. an eigendecomposition did not converge).
    #[error("{0}")]
    Numeric(String),
    /// Reading or writing an array file failed.
    #[error(transparent)]
    File(#[from] fileio::Error),
    /// Any other I/O failure, with the file it concerns.
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
}

impl Error {
    pub(crate) fn input(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input { what: what.into(), message: message.into() }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
