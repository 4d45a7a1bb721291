//! What the fuzz targets share: most readers take a path (they map, seek or sniff the file), so each
//! input is written to a scratch file of this process first.

use std::path::PathBuf;

/// Writes `data` to `name` in this process's scratch folder (in memory where `/dev/shm` exists) and
/// returns its path. The same name is overwritten by the next input.
pub fn scratch(name: &str, data: &[u8]) -> PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    let dir = base.join(format!("ohgesture-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(name);
    std::fs::write(&path, data).expect("scratch file");
    path
}
