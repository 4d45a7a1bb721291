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

/// Lets panics that the code under test catches itself stay caught (audio turns a panic inside
/// symphonia into an error): libfuzzer-sys's hook aborts at every panic, before any unwinding. A
/// panic nobody catches still ends the run, as libfuzzer-sys aborts when one reaches the target's
/// boundary; this hook prints it first.
pub fn let_caught_panics_unwind() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        drop(std::panic::take_hook());
        std::panic::set_hook(Box::new(|info| eprintln!("{info}")));
    });
}
