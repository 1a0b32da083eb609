//! Fuzzes the Gentle JSON alignment reader: any text gives words or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(words) = engine::speech::align::read_gentle_json(text, "fuzz.json") {
        for w in &words {
            assert!(w.start.is_finite() && w.end.is_finite() && w.start <= w.end, "{w:?}");
        }
    }
});
