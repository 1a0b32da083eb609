//! Benchmark of the frame-aligned audio features: 10 s of 24 kHz speech-like audio (a gliding
//! harmonic tone with noise) to MFCC 40, log-mel 64, prosody and onsets at 30 frames/s; and
//! espeak-ng text to speech with word timings for a 15-word teaching sentence (skipped with a
//! message when espeak-ng is not installed).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use engine::speech::{Audio, FeatureParams, Tts, features};

fn bench(c: &mut Criterion) {
    let sr = 24000u32;
    let mut state = 1u64;
    let samples: Vec<f32> = (0..10 * sr as usize)
        .map(|i| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let t = i as f64 / sr as f64;
            let f0 = 120.0 + 40.0 * (t * 1.3).sin();
            let voice: f64 = (1..6)
                .map(|h| (std::f64::consts::TAU * f0 * h as f64 * t).sin() / h as f64)
                .sum();
            (0.3 * voice * (t * 3.0).sin().abs()
                + ((state >> 40) as f64 / (1u64 << 24) as f64 - 0.5) * 0.02) as f32
        })
        .collect();
    let audio = Audio {
        sample_rate: sr,
        samples,
    };
    let params = FeatureParams::default();
    c.bench_function("audio_features_10s_24khz", |b| {
        b.iter(|| features(black_box(&audio), &params, None).expect("features"))
    });
    let tts = Tts::default();
    let fifteen = "Great work on fractions, you got it. Now try adding three quarters to one half.";
    assert_eq!(engine::speech::tts::spoken_words(fifteen).len(), 15);
    match tts.synthesize(fifteen) {
        Ok(_) => {
            c.bench_function("tts_15_words_with_timings", |b| {
                b.iter(|| tts.synthesize(black_box(fifteen)).expect("tts"))
            });
        }
        Err(e) => eprintln!("tts benchmark skipped: {e}"),
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
