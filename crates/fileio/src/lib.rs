//! Files shared by every ohgesture crate.
//!
//! * [`Array`]: an n-dimensional array with its shape, read from `.npy` files or members of `.npz`
//!   archives (plain or deflated, as `np.savez`/`np.savez_compressed` write them) and written as `.npy`.
//! * [`write_atomic`]: outputs go to a temporary file in the destination folder and are renamed into
//!   place, so a failure never leaves a half-written file or destroys the previous one.
//! * [`fixture`]: where the shared test fixtures are (`OHGESTURE_FIXTURES`), for tests and benchmarks.

mod array;
mod atomic;
mod fixtures;

pub use array::{read_npy, read_npz_member, write_npy, Array, Element, Npz};
pub use atomic::{write_atomic, write_atomic_with};
pub use fixtures::{fixture, fixtures_dir};

use std::path::PathBuf;

/// Every failure of this crate names the file (and the array member, where there is one).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a valid .npy/.npz file: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: no array named '{member}' (the archive holds: {available})")]
    MissingMember { path: PathBuf, member: String, available: String },
    #[error("{path}{member}: array has dtype {found}, expected {expected}")]
    DType { path: PathBuf, member: String, found: String, expected: &'static str },
}

pub type Result<T> = std::result::Result<T, Error>;
