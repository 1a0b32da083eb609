//! Fuzzes the teaching plan reader (`play --plan`, `motion sample --plan`, the studio): a plan
//! it accepts passes the plan rules and survives a write and a second read unchanged.
#![no_main]

use engine::reasoning::Plan;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(plan) = Plan::from_json(text, "fuzz.json") {
        let written = serde_json::to_string(&plan).expect("a plan serialises");
        let again = Plan::from_json(&written, "rewritten.json").expect("a written plan reads");
        assert_eq!(plan, again);
    }
});
