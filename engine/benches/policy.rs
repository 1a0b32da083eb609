//! Re-deciding a whole valence/arousal trace, as the studio's trace view does on every frame a
//! threshold slider moves: 1,000 sentences through the smoothing and the rules.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use engine::policy::{AffectSample, Thresholds, decide_all};
use engine::rng::Rng;

/// A trace that wanders through every region of the valence/arousal plane.
fn trace(n: usize) -> Vec<AffectSample> {
    let mut rng = Rng::new(3);
    let (mut v, mut a) = (0.0f64, 0.5f64);
    (0..n)
        .map(|_| {
            v = (v + 0.3 * (rng.unit() - 0.5)).clamp(-1.0, 1.0);
            a = (a + 0.3 * (rng.unit() - 0.5)).clamp(0.0, 1.0);
            AffectSample::new(v, a)
        })
        .collect()
}

fn redecide(c: &mut Criterion) {
    let samples = trace(1_000);
    let thresholds = Thresholds::default();
    c.bench_function("policy: re-decide a 1,000-sentence trace", |b| {
        b.iter(|| decide_all(black_box(&thresholds), black_box(&samples)))
    });
}

criterion_group!(benches, redecide);
criterion_main!(benches);
