use std::path::PathBuf;

/// Every failure of the model crate names the file, tensor or input it is about and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a valid checkpoint: {message}")]
    Format { path: PathBuf, message: String },
    #[error(
        "{path}: the pickle calls `{global}`, which a state dict never needs; refusing to load it \
         (only torch tensor rebuilders, torch storages and collections.OrderedDict are allowed)"
    )]
    UnsafePickle { path: PathBuf, global: String },
    #[error("{context}: the weights do not fit the {variant} network:{details}")]
    Keys { context: String, variant: String, details: String },
    #[error("{path}: {message}")]
    Config { path: PathBuf, message: String },
    #[error("input '{name}': {message}")]
    Input { name: String, message: String },
    #[error(transparent)]
    File(#[from] fileio::Error),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn input(name: &str, message: impl Into<String>) -> Self {
        Error::Input { name: name.to_string(), message: message.into() }
    }
}
