//! HDF5 files damaged so that libhdf5 itself fails on them (found by fuzzing, `fuzz/report.md`):
//! the readers answer with an error naming the file, and the process reading them goes on.

use std::path::Path;

use hdf5::types::VarLenUnicode;

/// A file whose root attribute `format` is a variable-length string, with the length of that
/// string in libhdf5's global heap rewritten to `length`.
fn vlen_string_with_length(path: &Path, length: u64) {
    {
        let file = hdf5::File::create(path).unwrap();
        let text: VarLenUnicode = "rgvlmd-corpus".parse().unwrap();
        file.new_attr::<VarLenUnicode>()
            .create("format")
            .unwrap()
            .write_scalar(&text)
            .unwrap();
    }
    let mut bytes = std::fs::read(path).unwrap();
    let heap = bytes
        .windows(4)
        .position(|w| w == b"GCOL")
        .expect("a global heap collection");
    // Collection: signature, version, 3 reserved bytes, collection size (8); then each object:
    // index (2), reference count (2), reserved (4), size (8), data.
    let object = heap + 16;
    let size = object + 8;
    assert_eq!(
        u64::from_le_bytes(bytes[size..size + 8].try_into().unwrap()),
        13,
        "the string's stored length"
    );
    bytes[size..size + 8].copy_from_slice(&length.to_le_bytes());
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_vlen_string_claiming_64_gb_is_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corpus.h5");
    vlen_string_with_length(&path, 64_424_654_652);
    let e = engine::corpus::read_packed(&path).unwrap_err().to_string();
    println!("{e}");
    assert!(e.starts_with(&path.display().to_string()), "{e}");
}

#[test]
fn a_csd_file_whose_sizes_ask_for_383_gb_is_refused_with_the_file_named() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile/csd_asks_383gb.csd");
    let e = engine::affect::csd::read_stream(&path)
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(e.starts_with(&path.display().to_string()), "{e}");
}
