use std::path::PathBuf;

/// Every failure of training names the file, field, step or dimension it is about.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {message}")]
    Config { path: PathBuf, message: String },
    #[error("training configuration: {0}")]
    Invalid(String),
    #[error("the {source_name} windows' {what} is {dataset}, but the model's {model_field} is {model}")]
    Dims {
        source_name: &'static str,
        what: &'static str,
        dataset: usize,
        model_field: &'static str,
        model: usize,
    },
    #[error("{0}")]
    Data(String),
    #[error("step {step}: the training loss is {loss} (not finite); stopped, the last checkpoint is kept")]
    NonFinite { step: u64, loss: f64 },
    #[error("{path}: {message}")]
    Run { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: as the initial weights: {source}")]
    Init { path: PathBuf, source: model::Error },
    #[error(transparent)]
    Dataset(#[from] data::Error),
    #[error(transparent)]
    Model(#[from] model::Error),
    #[error(transparent)]
    File(#[from] fileio::Error),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), source }
    }

    pub(crate) fn run(path: &std::path::Path, message: impl Into<String>) -> Self {
        Error::Run { path: path.to_path_buf(), message: message.into() }
    }
}
