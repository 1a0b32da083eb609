//! Fuzzes the CMU Multimodal SDK `.csd` stream reader (HDF5): the bytes are written to a file
//! and read; a stream or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("rgvlmd-fuzz-csd-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("stream.csd");
    if std::fs::write(&path, data).is_ok() {
        let _ = engine::affect::csd::read_stream(&path);
    }
});
