//! Read-only memory maps of little-endian f32 files (shards and cached take features).

use crate::error::{io_at, Error, Result};
use memmap2::Mmap;
use std::path::Path;

// The files hold little-endian f32 and are viewed in place.
#[cfg(target_endian = "big")]
compile_error!(
    "the dataset files are little-endian f32 viewed in place; big-endian targets are not supported"
);

/// A file of f32 values, memory-mapped (an empty file is not mapped).
#[derive(Debug)]
pub struct MappedF32 {
    map: Option<Mmap>,
}

impl MappedF32 {
    /// Maps `path`, which must hold exactly `expected_values` f32 (`what` says what they are, for the
    /// error).
    pub fn open(path: &Path, expected_values: usize, what: &str) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(io_at(path))?;
        let found = file.metadata().map_err(io_at(path))?.len();
        let expected = expected_values as u64 * 4;
        if found != expected {
            return Err(Error::ShardSize { path: path.into(), what: what.into(), expected, found });
        }
        let map = if expected == 0 {
            None
        } else {
            // SAFETY: dataset and cache files are only ever replaced by an atomic rename, never
            // modified in place, so the mapped bytes do not change while mapped.
            Some(unsafe { Mmap::map(&file) }.map_err(io_at(path))?)
        };
        Ok(Self { map })
    }

    /// The values.
    pub fn values(&self) -> &[f32] {
        match &self.map {
            // A page-aligned map of a multiple of 4 bytes always casts.
            Some(m) => bytemuck::cast_slice(&m[..]),
            None => &[],
        }
    }
}

/// Writes `values` as little-endian f32 to `path`, atomically.
pub fn write_f32(path: &Path, values: &[f32]) -> Result<()> {
    Ok(fileio::write_atomic(path, bytemuck::cast_slice(values))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_what_was_written_and_checks_the_size() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.f32");
        write_f32(&path, &[1.0, -2.5, 3.25]).unwrap();
        assert_eq!(std::fs::read(&path).unwrap()[4..8], (-2.5f32).to_le_bytes());
        assert_eq!(MappedF32::open(&path, 3, "three values").unwrap().values(), [1.0, -2.5, 3.25]);
        let err = MappedF32::open(&path, 4, "four values").unwrap_err().to_string();
        assert!(err.ends_with("x.f32: expected 16 bytes (four values), found 12"), "{err}");
        write_f32(&path, &[]).unwrap();
        assert!(MappedF32::open(&path, 0, "nothing").unwrap().values().is_empty());
    }
}
