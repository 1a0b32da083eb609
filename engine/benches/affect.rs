//! Benchmarks of the affect estimator and the policy: training time on MOSEI-shaped data at
//! full pooled dimensions (visual 1426, audio 148, text 600), and the per-segment latency of
//! estimation plus the policy decision. `cargo bench --bench affect -- --segments N` changes
//! the training size (default 20,000).

use std::hint::black_box;
use std::time::Instant;

use engine::affect::synth::{SynthParams, generate};
use engine::affect::{Estimator, EstimatorParams};
use engine::policy::{AffectSample, Policy, Thresholds};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let segments = args
        .iter()
        .position(|a| a == "--segments")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(if bench { 20_000 } else { 300 });
    let dims = if bench {
        [1426, 148, 600]
    } else {
        [20, 10, 15]
    };
    let train = generate(&SynthParams {
        segments,
        dims,
        seed: 11,
        ..SynthParams::default()
    });
    let valid = generate(&SynthParams {
        segments: (segments / 5).max(50),
        dims,
        seed: 12,
        ..SynthParams::default()
    });
    let started = Instant::now();
    let estimator = Estimator::train(&train, &valid, &EstimatorParams::default());
    let training = started.elapsed().as_secs_f64();
    let trees: Vec<String> = estimator
        .experts
        .iter()
        .map(|(v, a)| format!("{}+{}", v.trees(), a.trees()))
        .collect();
    println!(
        "affect training: {segments} segments, dims {dims:?}: {training:.1} s (trees per modality v+a: {})",
        trees.join(", ")
    );

    let test = generate(&SynthParams {
        segments: 1000,
        dims,
        seed: 13,
        ..SynthParams::default()
    });
    let mut policy = Policy::new(Thresholds::default());
    let started = Instant::now();
    let rounds = if bench { 20 } else { 1 };
    for _ in 0..rounds {
        for i in 0..test.len() {
            let e = estimator.estimate(&test, i);
            let d = policy.step(AffectSample {
                valence: e.valence.clamp(-1.0, 1.0),
                arousal: e.arousal.clamp(0.0, 1.0),
                confidence: e.confidence.clamp(0.0, 1.0),
                disagreement: e.disagreement.clamp(0.0, 2.0),
            });
            black_box(d);
        }
    }
    let per = started.elapsed().as_secs_f64() / (rounds * test.len()) as f64;
    println!("estimate + policy: {:.1} us per segment", per * 1e6);
}
