use std::path::PathBuf;

/// The shared fixtures folder from `OHGESTURE_FIXTURES`, or `None` (with a printed reason) when it is
/// unset. A set variable that names no folder is a broken setup, so it panics: CI must fail loudly.
pub fn fixtures_dir() -> Option<PathBuf> {
    match std::env::var_os("OHGESTURE_FIXTURES") {
        None => {
            eprintln!("skipped: OHGESTURE_FIXTURES is not set (CI sets it to ../shared/fixtures)");
            None
        }
        Some(dir) => {
            let dir = PathBuf::from(dir);
            assert!(dir.is_dir(), "OHGESTURE_FIXTURES={} is not a folder", dir.display());
            Some(dir)
        }
    }
}

/// A file under the fixtures folder, e.g. `fixture("golden/fk_cmu_01_01.npz")`. `None` (test skipped)
/// when `OHGESTURE_FIXTURES` is unset; panics when the folder is set but the file is missing.
pub fn fixture(relative: &str) -> Option<PathBuf> {
    let path = fixtures_dir()?.join(relative);
    assert!(path.is_file(), "fixture {} is missing", path.display());
    Some(path)
}
