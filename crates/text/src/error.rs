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
    /// A file that reads only once a setting chooses how (`setting`: e.g. `tier`, which TextGrid
    /// tier holds the words). Callers name the setting as they name settings (a flag, a field).
    #[error("{path}: {message}")]
    Unresolved { path: PathBuf, message: String, setting: &'static str },
    /// Options that do not fit the inputs (e.g. subword vectors asked of a `.vec`).
    #[error("{0}")]
    Options(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// The setting that would resolve this error, where one would.
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            Error::Unresolved { setting, .. } => Some(setting),
            _ => None,
        }
    }
}

/// A parse failure inside one text, before the file name is known: `line` is 1-based, 0 for "the whole
/// file".
#[derive(Debug, Clone, PartialEq)]
pub struct ParseError {
    pub line: usize,
    pub message: String,
    /// The setting that would choose another reading of the text (see [`Error::Unresolved`]).
    pub setting: Option<&'static str>,
}

impl ParseError {
    pub fn new(line: usize, message: impl Into<String>) -> Self {
        Self { line, message: message.into(), setting: None }
    }

    /// A text that reads once `setting` chooses how (see [`Error::Unresolved`]).
    pub fn unresolved(message: impl Into<String>, setting: &'static str) -> Self {
        Self { line: 0, message: message.into(), setting: Some(setting) }
    }

    /// Attaches the file name.
    pub fn at(self, path: &std::path::Path) -> Error {
        let path = path.to_path_buf();
        if let Some(setting) = self.setting {
            Error::Unresolved { path, message: self.message, setting }
        } else if self.line == 0 {
            Error::Invalid { path, message: self.message }
        } else {
            Error::Parse { path, line: self.line, message: self.message }
        }
    }
}

pub(crate) fn io_error(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}
