//! MOSEI-shaped segment data with a known hidden relation, so tests can check that the
//! estimator learns what it should: valence is carried nonlinearly by the text features,
//! arousal by the audio features, the visual features carry both but are often unreliable,
//! and any modality can be degraded in a segment (its features turned to noise and its
//! reliability lowered), as tracking loss or silence does in real recordings.

use super::gbdt::Matrix;
use super::{Dataset, MODALITIES};
use engine_core::rng::Rng;

/// Generator settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthParams {
    /// Segments.
    pub segments: usize,
    /// Feature dimensions per modality (visual, audio, text); MOSEI's pooled sizes are
    /// 1426, 148 and 600.
    pub dims: [usize; MODALITIES],
    /// Probability that a segment's modality is degraded (visual, audio, text).
    pub degraded: [f64; MODALITIES],
    /// Seed.
    pub seed: u64,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            segments: 2000,
            dims: [1426, 148, 600],
            degraded: [0.5, 0.25, 0.25],
            seed: 7,
        }
    }
}

/// Generates a dataset.
pub fn generate(p: &SynthParams) -> Dataset {
    let mut rng = Rng::new(p.seed);
    let mut data: [Vec<f32>; MODALITIES] =
        std::array::from_fn(|m| Vec::with_capacity(p.segments * p.dims[m]));
    let (mut valence, mut arousal, mut reliability) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..p.segments {
        let v = (rng.unit() * 2.0 - 1.0).clamp(-1.0, 1.0);
        let a = rng.unit();
        let mut g = [0.0; MODALITIES];
        for m in 0..MODALITIES {
            let degraded = rng.unit() < p.degraded[m];
            g[m] = if degraded {
                rng.unit() * 0.3
            } else {
                0.7 + rng.unit() * 0.3
            };
            let d = p.dims[m];
            for k in 0..d {
                let noise = rng.normal();
                let value = if degraded {
                    noise * 1.5
                } else {
                    // The informative channels come first; the rest is noise, as in wide
                    // embeddings where few directions carry affect.
                    let signal = match (m, k) {
                        (2, 0) => (2.5 * v).sin(),
                        (2, 1) => v * v.abs(),
                        (2, 2) => v + 0.3 * a,
                        (1, 0) => a * a * 2.0 - 1.0,
                        (1, 1) => (3.0 * a).cos(),
                        (1, 2) => a + 0.3 * v,
                        (0, 0) => v,
                        (0, 1) => a * 2.0 - 1.0,
                        _ => 0.0,
                    };
                    signal + noise * if k < 3 { 0.1 } else { 1.0 }
                };
                data[m].push(value as f32);
            }
        }
        valence.push(v);
        arousal.push(a);
        reliability.push(g);
    }
    let features = std::array::from_fn(|m| {
        Matrix::new(p.segments, p.dims[m], std::mem::take(&mut data[m])).expect("sizes agree")
    });
    Dataset {
        features,
        reliability,
        valence,
        arousal,
    }
}
/// A small experts+gate estimator trained on generated data (200 segments of 6, 5 and 4
/// values; 20 trees an expert, 50 gate iterations) and that data: a trained estimator in a
/// second, for tests and examples.
pub fn small_trained_estimator() -> (super::Estimator, Dataset) {
    use super::{Estimator, EstimatorParams, GateParams, GbdtParams};
    let data = generate(&SynthParams {
        segments: 200,
        dims: [6, 5, 4],
        ..SynthParams::default()
    });
    let params = EstimatorParams {
        expert: GbdtParams {
            max_trees: 20,
            ..GbdtParams::default()
        },
        gate: GateParams {
            iterations: 50,
            ..GateParams::default()
        },
        ..EstimatorParams::default()
    };
    (Estimator::train(&data, &data, &params), data)
}
