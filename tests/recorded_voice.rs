//! A recorded voice in place of the TTS, on the shared DiffuseStyleGesture utterance (another
//! system's TTS at 24 kHz with its Gentle alignment, the nearest thing to a teacher's
//! recording here): re-encoded as 44.1 kHz stereo 24-bit with a TextGrid and as 16 kHz mono,
//! its speech features agree within the stated tolerance, and its gestures line up with its
//! speech as well as those of espeak-ng saying the same words (`rgvlmd eval voice` writes the
//! same comparison as screenshots/voice/report.md).

mod common;

use engine::acts::TeachingAct;
use engine::diffusion::{RapidMotion, SampleOptions, default_device};
use engine::experiments::voice::compare_voices;
use engine::speech::read_recording;

/// The tolerance of the features of one recording at 44.1 kHz stereo and at 16 kHz mono, as
/// the mean |difference| per block in units of the model's training spread: the prosody
/// (pitch, energy) and the log-mel energies hardly move; the MFCC, whose higher
/// coefficients weigh the 8 to 11 kHz band that a 16 kHz recording does not hold, move most.
const TOLERANCE: [(&str, f64); 4] = [
    ("mfcc", 0.75),
    ("log_mel", 0.15),
    ("prosody", 0.05),
    ("onset", 0.25),
];

/// How much lower than the TTS's the recording's beat margin may be (the margin is beat
/// consistency with the prosodic prominences minus that with shifted ones).
const MARGIN_SLACK: f64 = 0.03;

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn a_recording_at_any_rate_drives_the_gesture_as_the_tts_does() {
    let (Some(wav), Some(gentle)) = (
        common::shared_file("data/speech/tts.wav"),
        common::shared_file("data/speech/tts_align.txt"),
    ) else {
        eprintln!("RGVLMD_SHARED not set: the recorded voice is not compared");
        return;
    };
    let original = read_recording(&wav, Some(&gentle)).unwrap();
    assert_eq!(original.audio.sample_rate, 24_000);
    let model = RapidMotion::default_model(&default_device()).unwrap();
    let scratch = tempfile::tempdir().unwrap();
    let seeds: Vec<u64> = (0..16).collect();
    let c = compare_voices(
        &model,
        &original,
        TeachingAct::Explain,
        &SampleOptions::default(),
        &seeds,
        scratch.path(),
    )
    .unwrap();
    // The re-encodings went through the readers: two channels averaged, every word back.
    assert_eq!(c.channels, 2);
    assert_eq!(c.textgrid_words, original.words.as_ref().unwrap().len());
    for (name, columns, mean_diff, p95) in &c.agreement.blocks {
        let limit = TOLERANCE.iter().find(|t| t.0 == name).unwrap().1;
        eprintln!("{name} ({columns} columns): mean {mean_diff:.3}, p95 {p95:.3}");
        assert!(
            *mean_diff <= limit,
            "{name}: 44.1 kHz and 16 kHz differ by {mean_diff:.3} on average (tolerance {limit})"
        );
    }
    let margin = |i: usize| {
        let s = &c.versions[i].scores;
        mean(&s.prominences) - mean(&s.prominences_shifted)
    };
    let word_margin = |i: usize| {
        let s = &c.versions[i].scores;
        mean(&s.words) - mean(&s.words_shifted)
    };
    for (i, v) in c.versions.iter().enumerate() {
        eprintln!(
            "{}: prominence margin {:+.3}, word margin {:+.3}, {:.2} beats/s",
            v.name,
            margin(i),
            word_margin(i),
            mean(&v.scores.beat_rate)
        );
    }
    // The recording, as recorded and at 16 kHz, against espeak-ng saying its words.
    for i in [0, 1] {
        assert!(
            margin(i) >= margin(2) - MARGIN_SLACK,
            "{}: margin {:.3} against the TTS's {:.3}",
            c.versions[i].name,
            margin(i),
            margin(2)
        );
    }
}
