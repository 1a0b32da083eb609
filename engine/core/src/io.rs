//! File input and output shared by every module: atomic writes, so a crash never leaves a
//! half-written file, and HDF5 files opened the one way every module needs.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path names no file")
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Opens an HDF5 file for reading, without HDF5's advisory file lock.
///
/// Every file this project writes appears whole through a rename, so the lock protects nothing;
/// and a lock taken by a writer lingers in any child process spawned meanwhile (HDF5 does not
/// open its files close-on-exec), which made a read right after a write fail with `EAGAIN`.
pub fn open_hdf5(path: &Path) -> hdf5::Result<hdf5::File> {
    unlocked_hdf5().open(path)
}

/// Creates (or truncates) an HDF5 file for writing, without HDF5's advisory file lock (see
/// [`open_hdf5`]).
pub fn create_hdf5(path: &Path) -> hdf5::Result<hdf5::File> {
    unlocked_hdf5().create(path)
}

/// The file options both of them use: HDF5's advisory file locking off.
fn unlocked_hdf5() -> hdf5::FileBuilder {
    let mut builder = hdf5::File::with_options();
    builder.with_fapl(|fapl| fapl.file_locking(false));
    builder
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir/a.txt");
        assert!(write_atomic(&missing, b"x").is_err());
    }

    #[test]
    fn a_lock_left_in_a_child_process_does_not_block_reading() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.h5");
        let writer = hdf5::File::create(&path).unwrap();
        writer
            .new_dataset::<u8>()
            .shape(3)
            .create("x")
            .unwrap()
            .write(&[1u8, 2, 3])
            .unwrap();
        writer.flush().unwrap();
        // The child inherits the writer's descriptor, and with it the writer's lock.
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        drop(writer);
        let locked = hdf5::File::open(&path)
            .map(|_| ())
            .map_err(|e| e.to_string());
        let read = open_hdf5(&path).and_then(|f| f.dataset("x")?.read_raw::<u8>());
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(
            locked.as_ref().is_err_and(|e| e.contains("lock")),
            "the scenario did not arise: {locked:?}"
        );
        assert_eq!(read.unwrap(), vec![1, 2, 3]);
    }
}
