//! Fuzzes the BVH reader: any input must give a clip or an error, never a panic, and a clip
//! that was read must survive a write and a second read unchanged.
#![no_main]

use engine::motion::{parse_bvh, write_bvh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(clip) = parse_bvh(data, "fuzz.bvh") {
        let text = write_bvh(&clip);
        let again = parse_bvh(text.as_bytes(), "rewritten.bvh").expect("written BVH must parse");
        assert_eq!(clip, again);
    }
});
