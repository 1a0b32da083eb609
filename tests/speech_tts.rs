//! espeak-ng text to speech: the audio, word timings that follow the speech, and an act
//! schedule built from them.

mod common;

use engine::acts::TeachingAct;
use engine::reasoning::{Plan, PlanSource, Segment};
use engine::speech::{read_wav, write_wav};

/// RMS of the audio between two times.
fn rms(samples: &[f32], rate: u32, from: f64, to: f64) -> f32 {
    let (a, b) = ((from * rate as f64) as usize, (to * rate as f64) as usize);
    let s = &samples[a.min(samples.len())..b.min(samples.len())];
    (s.iter().map(|x| x * x).sum::<f32>() / s.len().max(1) as f32).sqrt()
}

#[test]
fn words_are_timed_in_order_inside_the_audio_and_pauses_fall_between_clauses() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let text = "Well done, that is exactly right. Now try a harder one.";
    let u = tts.synthesize(text).unwrap();
    let names: Vec<&str> = u.words.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(
        names,
        [
            "Well", "done,", "that", "is", "exactly", "right.", "Now", "try", "a", "harder", "one."
        ]
    );
    let duration = u.audio.duration();
    assert!(duration > 2.0 && duration < 6.0, "{duration}");
    for pair in u.words.windows(2) {
        assert!(
            pair[0].start < pair[0].end && pair[0].end <= pair[1].start,
            "{pair:?}"
        );
    }
    assert!(u.words.last().unwrap().end <= duration + 1e-9);
    // Every word's interval holds speech, louder than the pause between the sentences.
    let (rate, s) = (u.audio.sample_rate, &u.audio.samples);
    let pause = rms(s, rate, u.words[5].end, u.words[6].start);
    assert!(
        u.words[6].start - u.words[5].end > 0.08,
        "{:?}",
        &u.words[5..7]
    );
    for w in &u.words {
        let loud = rms(s, rate, w.start, w.end);
        assert!(
            loud > 4.0 * pause.max(1e-4),
            "{w:?}: {loud} vs pause {pause}"
        );
    }
    // Longer words take longer: "exactly" outlasts "a".
    let len = |i: usize| u.words[i].end - u.words[i].start;
    assert!(len(4) > len(8), "{:?}", u.words);
}

#[test]
fn the_schedule_switches_act_where_the_second_sentence_is_spoken() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let plan = Plan::from_segments(
        TeachingAct::Praise,
        vec![
            Segment {
                act: TeachingAct::Praise,
                text: "Well done, that is exactly right.".into(),
            },
            Segment {
                act: TeachingAct::Challenge,
                text: "Now try a harder one.".into(),
            },
        ],
        PlanSource::Template,
    )
    .unwrap();
    let u = tts.synthesize(&plan.speech).unwrap();
    let frames = (u.audio.duration() * 30.0).ceil() as usize;
    let schedule = plan.schedule(&u.words, frames, 30.0).unwrap();
    let switch = schedule
        .iter()
        .position(|&a| a == TeachingAct::Challenge)
        .unwrap();
    let now = u.words[6].start;
    assert!(
        ((switch as f64 + 0.5) / 30.0 - now).abs() <= 1.0 / 30.0,
        "{switch} vs {now}"
    );
    assert!(schedule[..switch].iter().all(|&a| a == TeachingAct::Praise));
    assert!(
        schedule[switch..]
            .iter()
            .all(|&a| a == TeachingAct::Challenge)
    );
}

#[test]
fn the_wav_round_trips() {
    let Some(tts) = common::espeak_tts() else {
        return;
    };
    let u = tts.synthesize("Take your time.").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("speech.wav");
    write_wav(&path, &u.audio).unwrap();
    let back = read_wav(&path).unwrap();
    assert_eq!(back.sample_rate, u.audio.sample_rate);
    assert_eq!(back.samples.len(), u.audio.samples.len());
    let worst = back
        .samples
        .iter()
        .zip(&u.audio.samples)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "{worst}");
    assert!(tts.synthesize("\u{7}bell").is_err());
}
