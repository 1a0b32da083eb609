//! Fuzzes the WAV reader (a teacher's own recording): audio with a positive rate and at most
//! one sample per byte of the file, or an error; never a panic or an allocation the file's
//! size does not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(audio) = engine::speech::parse_wav(data, "fuzz.wav") {
        assert!(audio.sample_rate > 0 && !audio.samples.is_empty());
        assert!(audio.samples.len() <= data.len());
    }
});
