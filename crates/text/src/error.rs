use std::path::PathBuf;

/// Every failure names the file, and the line where there is one (1-based).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}:{line}: {message}")]
    Parse { path: PathBuf, line: usize, message: String },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    /// Options that do not fit the inputs (e.g. subword vectors asked of a `.vec`).
    #[error("{0}")]
    Options(String),
}

pub type Result<T> = std::result::Result<T, Error>;

/// A parse failure inside one text, before the file name is known: `line` is 1-based, 0 for "the whole
/// file".
#[derive(Debug, Clone, PartialEq)]
pub struct ParseError {
    pub line: usize,
    pub message: String,
}

impl ParseError {
    pub fn new(line: usize, message: impl Into<String>) -> Self {
        Self { line, message: message.into() }
    }

    /// Attaches the file name.
    pub fn at(self, path: &std::path::Path) -> Error {
        let path = path.to_path_buf();
        if self.line == 0 {
            Error::Invalid { path, message: self.message }
        } else {
            Error::Parse { path, line: self.line, message: self.message }
        }
    }
}

pub(crate) fn io_error(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}
