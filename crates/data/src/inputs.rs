//! Fingerprints of a take's inputs, so `prepare` rebuilds exactly the takes whose inputs changed.
//!
//! Each input file gets a [`FileStamp`]: its size, modification time and SHA-256. The hash is
//! recomputed only when size or modification time differ from the previous run's stamp (as build tools
//! do), and a take is rebuilt only when a hash (or the options) differ: rewriting a file with the same
//! bytes rebuilds nothing. Large shared inputs (word vectors, WavLM weights) are identified by
//! [`identity`] (path, size, modification time) instead of their content.

use crate::error::{io_at, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

/// What is known about one input file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileStamp {
    pub path: PathBuf,
    pub bytes: u64,
    /// Modification time, nanoseconds since the Unix epoch (0 where the file system has none).
    pub modified_ns: u64,
    /// SHA-256 of the content, lower-case hex.
    pub sha256: String,
}

impl FileStamp {
    /// The stamp of `path`, reusing `previous`'s hash when path, size and modification time match.
    pub fn of(path: &Path, previous: Option<&FileStamp>) -> Result<FileStamp> {
        let (bytes, modified_ns) = size_and_mtime(path)?;
        if let Some(p) =
            previous.filter(|p| p.path == path && p.bytes == bytes && p.modified_ns == modified_ns)
        {
            return Ok(p.clone());
        }
        Ok(FileStamp { path: path.into(), bytes, modified_ns, sha256: sha256_file(path)? })
    }
}

fn size_and_mtime(path: &Path) -> Result<(u64, u64)> {
    let meta = std::fs::metadata(path).map_err(io_at(path))?;
    let mtime = meta.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok());
    Ok((meta.len(), mtime.map_or(0, |d| d.as_nanos() as u64)))
}

/// `path (bytes, modified ns)` of a file: its identity without reading it.
pub fn identity(path: &Path) -> Result<String> {
    let full = std::fs::canonicalize(path).map_err(io_at(path))?;
    let (bytes, modified_ns) = size_and_mtime(&full)?;
    Ok(format!("{} ({bytes} bytes, modified {modified_ns} ns)", full.display()))
}

/// SHA-256 of a file's content, hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let mut file = std::fs::File::open(path).map_err(io_at(path))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf).map_err(io_at(path))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// SHA-256 of `parts`, each length-prefixed (so `["ab", "c"]` and `["a", "bc"]` differ), hex.
pub fn sha256_parts<S: AsRef<[u8]>>(parts: &[S]) -> String {
    let mut hasher = Sha256::new();
    for part in parts {
        let part = part.as_ref();
        hasher.update((part.len() as u64).to_le_bytes());
        hasher.update(part);
    }
    hex(&hasher.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_are_sha256_and_reused_only_for_the_same_stamp() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        std::fs::write(&path, b"abc").unwrap();
        let stamp = FileStamp::of(&path, None).unwrap();
        assert_eq!(stamp.sha256, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        assert_eq!(stamp.bytes, 3);
        // A stale stamp with the same size and time is trusted (no read); another size is rehashed.
        let forged = FileStamp { sha256: "forged".into(), ..stamp.clone() };
        assert_eq!(FileStamp::of(&path, Some(&forged)).unwrap().sha256, "forged");
        let other_size = FileStamp { bytes: 4, ..forged };
        assert_eq!(FileStamp::of(&path, Some(&other_size)).unwrap(), stamp);
        assert_ne!(sha256_parts(&["ab", "c"]), sha256_parts(&["a", "bc"]));
        assert!(identity(&path).unwrap().contains("(3 bytes"));
        assert!(FileStamp::of(&dir.path().join("missing"), None)
            .unwrap_err()
            .to_string()
            .contains("missing"));
    }
}
