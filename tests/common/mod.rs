//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared reference folder when `RGVLMD_SHARED` points at it; `None` otherwise.
/// When the variable is set, a missing file is a test failure, not a skip.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(std::env::var_os("RGVLMD_SHARED")?);
    assert!(
        dir.is_dir(),
        "RGVLMD_SHARED={} is not a directory",
        dir.display()
    );
    Some(dir)
}

/// A file under the shared folder, which must exist.
pub fn shared_file(relative: &str) -> Option<PathBuf> {
    let path = shared_dir()?.join(relative);
    assert!(path.is_file(), "missing shared file {}", path.display());
    Some(path)
}
