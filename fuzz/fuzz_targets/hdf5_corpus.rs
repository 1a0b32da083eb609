//! Fuzzes the packed corpus reader (HDF5, `corpus pack`): the bytes are written to a file
//! (the HDF5 library reads files) and read back; a corpus or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("rgvlmd-fuzz-h5-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("corpus.h5");
    if std::fs::write(&path, data).is_ok() {
        let _ = engine::corpus::read_packed(&path);
    }
});
