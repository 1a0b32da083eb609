//! Fuzzes every TOML reader of a user's settings: the policy thresholds, the retargeting
//! config, the training config, both gesture style files, the act patterns and the MOSEI
//! arousal mapping. The first byte picks the reader; a config either loads or is refused.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    match which % 7 {
        0 => drop(engine::policy::Thresholds::from_toml(text, "policy.toml")),
        1 => drop(engine::robot::RetargetConfig::from_toml(text, "retarget.toml")),
        2 => drop(engine::diffusion::TrainConfig::from_toml_str(text)),
        3 => drop(engine::corpus::GestureStyles::from_toml(text, "gesture_styles.toml")),
        4 => drop(engine::corpus::ListeningStyles::from_toml(text, "gesture_styles_v2.toml")),
        5 => drop(engine::corpus::ActPatterns::from_toml(text, "act_patterns.toml")),
        _ => drop(engine::affect::csd::ArousalMapping::from_toml(text, "arousal.toml")),
    }
});
