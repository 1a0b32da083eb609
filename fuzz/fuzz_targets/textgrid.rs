//! Fuzzes the Praat TextGrid reader: any text gives words or an error, never a panic, and
//! the words it gives have finite, ordered times.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(words) = engine::speech::align::read_textgrid(text, "fuzz.TextGrid") {
        for w in &words {
            assert!(w.start.is_finite() && w.end.is_finite() && w.start <= w.end, "{w:?}");
        }
    }
});
