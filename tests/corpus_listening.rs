//! The second procedural corpus (v2): written in the BEAT layout with BEAT's split table,
//! read back by the BEAT reader and packed with each clip's split; test clips come from
//! speakers, voices and sentence frames no training clip has, and strokes follow the
//! prosody measured from each clip's own audio.

mod common;

use engine::corpus::listening::audio_events;
use engine::corpus::{
    ActPatterns, ListeningConfig, Split, pack_corpus, read_beat, read_packed,
    synthesize_listening_corpus,
};
use engine::experiments::speaker_motion::{motion_by_speaker, speaker_table};
use engine::speech::{WordVectors, read_wav};
use std::collections::{HashMap, HashSet};

#[test]
fn the_v2_corpus_reads_back_as_beat_with_its_splits_and_prosody_driven_strokes() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let config = ListeningConfig {
        clips: 20,
        tts,
        ..ListeningConfig::default()
    };
    let mut done = 0;
    let summary = synthesize_listening_corpus(dir.path(), &config, &mut |n| done = n).unwrap();
    assert_eq!((summary.clips, done), (20, 20));
    let table = std::fs::read_to_string(dir.path().join("train_test_split.csv")).unwrap();
    assert!(table.starts_with("id,type\n"), "{table}");
    assert!(table.contains("8_kieks_0_8_8,val\n"), "{table}");
    assert!(table.contains("10_zhao_0_10_10,test\n"), "{table}");
    let patterns = ActPatterns::default();
    let (clips, report) = read_beat(dir.path(), None, 30.0, &patterns).unwrap();
    assert_eq!(report.read, 20, "{report}");
    assert!(
        clips
            .iter()
            .all(|c| c.acts_from_file && c.motion.duration() >= 5.0)
    );
    // Strokes sit on prominences of the clip's own audio: one falls inside each stroke's
    // phases (preparation start to hold end in the semantic file), give or take the 0.25 s
    // by which the most irregular act shifts its strokes.
    let mut near = (0, 0);
    for k in [1, 2, 9] {
        let speaker_dir = dir.path().join(k.to_string());
        let stem = std::fs::read_dir(&speaker_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|e| e == "wav"))
            .unwrap();
        let events = audio_events(&read_wav(&stem).unwrap()).unwrap();
        let rows = std::fs::read_to_string(stem.with_extension("txt")).unwrap();
        let kinds: HashSet<&str> = rows
            .lines()
            .map(|l| l.split('\t').next().unwrap())
            .collect();
        assert!(!kinds.is_empty(), "{rows}");
        for line in rows.lines() {
            let f: Vec<&str> = line.split('\t').collect();
            let (start, end): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
            near.1 += 1;
            if events
                .prominences
                .iter()
                .any(|p| p.time > start - 0.3 && p.time < end + 0.3)
            {
                near.0 += 1;
            }
        }
    }
    assert!(near.0 == near.1 && near.1 > 0, "{near:?}");
    // Packing carries the splits and normalises with the training clips only.
    let packed = dir.path().join("data.h5");
    let vectors = WordVectors::embedded();
    pack_corpus(
        dir.path(),
        &packed,
        30.0,
        &vectors,
        &patterns,
        None,
        &mut |_, _| {},
    )
    .unwrap();
    let corpus = read_packed(&packed).unwrap();
    let by_speaker: HashMap<u32, Split> = corpus
        .clips
        .iter()
        .map(|c| (c.speaker_id, c.split))
        .collect();
    assert_eq!(by_speaker[&1], Split::Train);
    assert_eq!(by_speaker[&8], Split::Dev);
    assert_eq!(
        (by_speaker[&9], by_speaker[&10]),
        (Split::Test, Split::Test)
    );
    speakers_differ_by_how_fast_they_move(&corpus);
    let summary = corpus.summary();
    assert!(summary.contains("test  4 clips"), "{summary}");
    assert!(summary.contains("speakers 9,10"), "{summary}");
    let train = corpus.only(Split::Train);
    let dm = corpus.representation.gesture_dim();
    let frames: usize = train.clips.iter().map(|c| c.frames).sum();
    let mean0: f64 = train
        .clips
        .iter()
        .flat_map(|c| c.gesture.chunks(dm).map(|r| r[0] as f64))
        .sum::<f64>()
        / frames as f64;
    assert!((mean0 - corpus.gesture_mean[0] as f64).abs() < 1e-4);
    // The same seed writes the same corpus.
    let again = tempfile::tempdir().unwrap();
    let small = ListeningConfig {
        clips: 2,
        ..config.clone()
    };
    synthesize_listening_corpus(again.path(), &small, &mut |_| {}).unwrap();
    for f in ["1/1_wayne_0_1_1.bvh", "2/2_scott_0_2_2.txt"] {
        assert_eq!(
            std::fs::read(dir.path().join(f)).unwrap(),
            std::fs::read(again.path().join(f)).unwrap(),
            "{f}"
        );
    }
}

/// The speaker table reads each speaker's split, and a clip played twice as fast (every other
/// frame) moves twice as fast and more sharply: eight times the jerk where the motion is
/// smooth, the same where it is frame-to-frame jitter, so between the two for real motion.
fn speakers_differ_by_how_fast_they_move(corpus: &engine::corpus::PackedCorpus) {
    let rows = motion_by_speaker(corpus, 30, 60).unwrap();
    let split_of = |s: u32| rows.iter().find(|r| r.speaker == s).unwrap().split;
    assert_eq!(rows.len(), 10, "{rows:?}");
    assert_eq!(
        (split_of(1), split_of(8), split_of(10)),
        (Split::Train, Split::Dev, Split::Test)
    );
    let dm = corpus.representation.gesture_dim();
    let mut fast = corpus.clone();
    let mut clip = corpus
        .clips
        .iter()
        .find(|c| c.speaker_id == 1)
        .unwrap()
        .clone();
    let slow_clip = clip.clone();
    clip.gesture = clip
        .gesture
        .chunks(dm)
        .step_by(2)
        .flatten()
        .copied()
        .collect();
    clip.frames = clip.gesture.len() / dm;
    clip.speaker_id = 99;
    fast.clips = vec![slow_clip, clip];
    let both = motion_by_speaker(&fast, 0, 60).unwrap();
    let (slow, quick) = (&both[0], &both[1]);
    assert_eq!((slow.speaker, quick.speaker), (1, 99));
    let speed = quick.speed / slow.speed;
    let jerk = quick.jerk / slow.jerk;
    assert!((1.7..2.3).contains(&speed), "speed x{speed}");
    assert!((2.0..8.5).contains(&jerk), "jerk x{jerk}");
    let table = speaker_table(&rows);
    assert!(table.contains("dev: speed"), "{table}");
}

#[test]
fn every_word_of_the_v2_corpus_falls_on_its_speech() {
    // The TextGrids once put about one clip in nine with a word on the pause between two
    // sentences (the TTS timing spread the words over the whole utterance, pauses included,
    // whenever its stretches of speech did not match its clauses one to one), so that
    // `motion sample --speech --words` refused the corpus's own clips and their text features
    // sat off their words. Every clip's words are checked against its audio as a recorded
    // voice's are.
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let config = ListeningConfig {
        clips: 48,
        tts,
        ..ListeningConfig::default()
    };
    synthesize_listening_corpus(dir.path(), &config, &mut |_| {}).unwrap();
    let mut checked = 0;
    for speaker in std::fs::read_dir(dir.path()).unwrap() {
        let speaker = speaker.unwrap().path();
        if !speaker.is_dir() {
            continue;
        }
        for file in std::fs::read_dir(&speaker).unwrap() {
            let grid = file.unwrap().path();
            if grid.extension().is_none_or(|e| e != "TextGrid") {
                continue;
            }
            let wav = grid.with_extension("wav");
            engine::speech::recording::read_recording(&wav, Some(&grid))
                .unwrap_or_else(|e| panic!("{}: {e}", grid.display()));
            checked += 1;
        }
    }
    assert_eq!(checked, 48);
}
