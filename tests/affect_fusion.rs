//! Acceptance of the affect estimator on MOSEI-shaped data with a known hidden relation: where
//! reliability varies across segments, the reliability-gated fusion beats the best single
//! expert's MAE by at least 10%, and a masked modality gets a mean gate weight under 0.1.

#![allow(clippy::needless_range_loop)] // per-modality arrays read clearer by index

use engine::affect::synth::{SynthParams, generate};
use engine::affect::{Dataset, Estimator, EstimatorParams, MODALITIES, MODALITY_NAMES, metrics};

fn split() -> (Dataset, Dataset, Dataset) {
    let make = |segments, seed| {
        generate(&SynthParams {
            segments,
            dims: [40, 20, 30],
            seed,
            ..SynthParams::default()
        })
    };
    (make(3000, 1), make(800, 2), make(2000, 3))
}

fn mae(pred: &[f64], target: &[f64]) -> f64 {
    metrics(pred, target).mae
}

#[test]
fn fusion_beats_the_best_expert_and_ignores_masked_modalities() {
    let (train, valid, test) = split();
    let estimator = Estimator::train(&train, &valid, &EstimatorParams::default());
    let estimates: Vec<_> = (0..test.len())
        .map(|i| estimator.estimate(&test, i))
        .collect();
    let fused_v: Vec<f64> = estimates.iter().map(|e| e.valence).collect();
    let fused_a: Vec<f64> = estimates.iter().map(|e| e.arousal).collect();
    let fused = (mae(&fused_v, &test.valence) + mae(&fused_a, &test.arousal)) / 2.0;
    let mut best = f64::INFINITY;
    let mut table = vec![format!(
        "fused: valence MAE {:.4}, arousal MAE {:.4}, mean {fused:.4}",
        mae(&fused_v, &test.valence),
        mae(&fused_a, &test.arousal)
    )];
    for m in 0..MODALITIES {
        let v: Vec<f64> = estimates.iter().map(|e| e.expert_valence[m]).collect();
        let a: Vec<f64> = estimates.iter().map(|e| e.expert_arousal[m]).collect();
        let single = (mae(&v, &test.valence) + mae(&a, &test.arousal)) / 2.0;
        table.push(format!(
            "{}: valence MAE {:.4}, arousal MAE {:.4}, mean {single:.4}",
            MODALITY_NAMES[m],
            mae(&v, &test.valence),
            mae(&a, &test.arousal)
        ));
        best = best.min(single);
    }
    for m in 0..MODALITIES {
        let masked = test.masked(m);
        let weight = (0..masked.len())
            .map(|i| estimator.estimate(&masked, i).weights[m])
            .sum::<f64>()
            / masked.len() as f64;
        table.push(format!(
            "{} masked: mean gate weight {weight:.4}",
            MODALITY_NAMES[m]
        ));
        assert!(weight < 0.1, "{}", table.join("\n"));
    }
    let gain = 1.0 - fused / best;
    table.push(format!(
        "fused MAE is {:.1}% below the best single expert",
        gain * 100.0
    ));
    eprintln!("{}", table.join("\n"));
    assert!(gain >= 0.10, "{}", table.join("\n"));
}
