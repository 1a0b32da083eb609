//! The procedural corpus: written in the BEAT layout and read back by the BEAT reader, with
//! acts that change within clips, speakers of different sizes, and act styles whose motion
//! statistics keep the ordering of the paper's Table 1.

mod common;

use engine::acts::TeachingAct;
use engine::corpus::{ActPatterns, SynthConfig, read_beat, synthesize_corpus};
use engine::metrics::ActStatistics;

#[test]
fn the_corpus_reads_back_as_beat_with_its_acts() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        clips: 24,
        speakers: 3,
        tts,
        ..SynthConfig::default()
    };
    let mut done = 0;
    let summary = synthesize_corpus(dir.path(), &config, &mut |n| done = n).unwrap();
    assert_eq!((summary.clips, done), (24, 24));
    assert!(dir.path().join("1/1_wayne_0_1_1.bvh").is_file());
    assert!(dir.path().join("2/2_scott_0_2_2.TextGrid").is_file());
    let raw = engine::motion::read_bvh_file(&dir.path().join("3/3_solomon_0_3_3.bvh")).unwrap();
    assert!((raw.fps() - 120.0).abs() < 1e-6, "BEAT's 120 fps");
    for joint in [
        "Spine3",
        "Neck1",
        "RightForeArm",
        "LeftHandIndex3",
        "RightToeBase",
    ] {
        assert!(raw.skeleton().find(joint).is_some(), "BEAT joint {joint}");
    }
    let patterns = ActPatterns::default();
    let (clips, report) = read_beat(dir.path(), None, 30.0, &patterns).unwrap();
    assert_eq!(report.read, 24, "{report}");
    assert!(report.skipped.is_empty(), "{report}");
    assert!(clips.iter().all(|c| c.acts_from_file));
    let changing = clips
        .iter()
        .filter(|c| c.schedule.windows(2).any(|w| w[0] != w[1]))
        .count();
    assert!(changing >= 6, "{changing} of 24 clips change act mid-clip");
    // The transcript patterns recover the acts the corpus was written with.
    let (mut agree, mut total) = (0, 0);
    for c in &clips {
        let pseudo = patterns.label(&c.words).words;
        agree += pseudo
            .iter()
            .zip(&c.word_acts)
            .filter(|(a, b)| a == b)
            .count();
        total += pseudo.len();
    }
    assert!(agree as f64 / total as f64 > 0.85, "{agree} of {total}");
    // Every clip, whatever its act, is a teaching turn long enough for a training window
    // (a 1 s seed and 4 s generated at 30 fps): short utterances are continued.
    for c in &clips {
        assert!(
            c.words.len() >= config.min_words,
            "{:?}: {} words",
            c.name,
            c.words.len()
        );
        assert!(
            c.motion.duration() >= 5.0,
            "{:?}: {} s",
            c.name,
            c.motion.duration()
        );
    }
    // Speakers differ in size.
    let height = |k: usize| {
        let c = clips.iter().find(|c| c.name.speaker == k as u32).unwrap();
        let s = c.motion.skeleton();
        s.joints()[s.find("Neck").unwrap()].offset.y
    };
    assert!((height(1) - height(2)).abs() > 1e-3 || (height(2) - height(3)).abs() > 1e-3);
    // The same seed writes the same corpus.
    let again = tempfile::tempdir().unwrap();
    let small = SynthConfig {
        clips: 2,
        ..config.clone()
    };
    synthesize_corpus(again.path(), &small, &mut |_| {}).unwrap();
    for f in ["1/1_wayne_0_1_1.bvh", "2/2_scott_0_2_2.acts.csv"] {
        assert_eq!(
            std::fs::read(dir.path().join(f)).unwrap(),
            std::fs::read(again.path().join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn motion_statistics_keep_the_order_of_table_1() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        clips: 160,
        tts,
        ..SynthConfig::default()
    };
    synthesize_corpus(dir.path(), &config, &mut |_| {}).unwrap();
    let patterns = ActPatterns::default();
    let (clips, _) = read_beat(dir.path(), None, 30.0, &patterns).unwrap();
    let mut stats = ActStatistics::default();
    for c in &clips {
        let roles = engine::motion::detect_family(c.motion.skeleton()).unwrap();
        stats.add(&c.motion, &roles, &c.schedule, 15);
    }
    let table = stats.table();
    let per = stats.per_act();
    let of = |a: TeachingAct| per[a.index()].unwrap_or_else(|| panic!("no {a:?}\n{table}"));
    use TeachingAct::*;
    // The paper's Table 1 covers these six acts.
    let table_acts = [Explain, Checkin, Challenge, Neutral, Praise, Unclear];
    for a in table_acts.into_iter().filter(|&a| a != Explain) {
        let (e, o) = (of(Explain), of(a));
        assert!(
            e.amplitude > o.amplitude,
            "amplitude: explain vs {a:?}\n{table}"
        );
        assert!(
            e.velocity > o.velocity,
            "velocity: explain vs {a:?}\n{table}"
        );
        assert!(e.jerk > o.jerk, "jerk: explain vs {a:?}\n{table}");
        assert!(e.energy > o.energy, "energy: explain vs {a:?}\n{table}");
    }
    for a in table_acts.into_iter().filter(|&a| a != Praise) {
        assert!(
            of(Praise).velocity < of(a).velocity,
            "velocity: praise vs {a:?}\n{table}"
        );
    }
    let mut ranges: Vec<f64> = table_acts.iter().map(|&a| of(a).range).collect();
    ranges.sort_by(f64::total_cmp);
    let median = (ranges[2] + ranges[3]) / 2.0;
    assert!(
        of(Praise).range > median,
        "praise range vs median {median}\n{table}"
    );
    assert!(of(Unclear).variability > of(Neutral).variability, "{table}");
}
