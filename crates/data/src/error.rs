//! Errors of the data crate: each names the file (and line or field) and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: no such folder", path.display())]
    NoFolder { path: PathBuf },
    #[error("{}: no usable takes ({found} BVH files found{detail})", dir.display())]
    NoTakes { dir: PathBuf, found: usize, detail: String },
    #[error("{}: no take of the training split; the statistics need at least one", dir.display())]
    NoTrainTakes { dir: PathBuf },
    #[error(
        "{}: not the 75-joint ZeroEGGS skeleton: the first missing joint is '{first_missing}' ({detail})",
        path.display()
    )]
    Skeleton { path: PathBuf, first_missing: String, detail: String },
    #[error(transparent)]
    Bvh(#[from] motion::BvhError),
    #[error("{}: {source}", path.display())]
    Features { path: PathBuf, source: motion::features::FeatureError },
    #[error(transparent)]
    Audio(#[from] audio::Error),
    #[error("{}: audio features: {source}", path.display())]
    AudioEncode { path: PathBuf, source: audio::Error },
    #[error(transparent)]
    Text(#[from] text::Error),
    #[error("{}: transcribing: {message}", path.display())]
    Transcribe { path: PathBuf, message: String },
    #[error("{}: the transcript has no word times; align it first (e.g. Montreal Forced Aligner)", path.display())]
    Untimed { path: PathBuf },
    #[error("{}:{line}: {message}", path.display())]
    Csv { path: PathBuf, line: usize, message: String },
    /// A bad setting (`fps`, `jobs`, `styles`), named as the command line's flags name it; the message
    /// starts with the name.
    #[error("{name} {message}")]
    Setting { name: &'static str, message: String },
    #[error("{0}")]
    Options(String),
    #[error("{}: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    #[error("{}: expected {expected} bytes ({what}), found {found}", path.display())]
    ShardSize { path: PathBuf, what: String, expected: u64, found: u64 },
    #[error(transparent)]
    Stats(#[from] motion::stats::StatsError),
    #[error(transparent)]
    File(#[from] fileio::Error),
    #[error("{count} of the takes failed; the first: {first}{others}")]
    Takes { count: usize, first: Box<Error>, others: String },
}

impl Error {
    /// The setting at fault, for [`Error::Setting`].
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            Error::Setting { name, .. } => Some(name),
            _ => None,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// `map_err` helper: an I/O error on `path`.
pub(crate) fn io_at(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}
