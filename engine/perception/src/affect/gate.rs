//! Stage B of the affect estimator (paper 3.2): a softmax reliability gate. From the
//! reliability descriptor G (one value per modality) it computes z = G W^T + b and
//! w = softmax(z), and fuses the experts' predictions as sum_m w_m * prediction_m, the same
//! weights for valence and arousal. Trained by full-batch gradient descent (Adam) on the fused
//! squared error, with an optional entropy bonus that keeps it from collapsing early and a
//! reliability prior (an extension, see NOTES.md) that moves weight off unmeasured modalities
//! where the squared error cannot choose.

use serde::{Deserialize, Serialize};

/// Number of modalities (visual, audio, text).
pub const MODALITIES: usize = 3;

/// One training example of the gate: reliabilities, the experts' out-of-fold predictions and
/// the targets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateExample {
    /// Reliability per modality in [0, 1].
    pub reliability: [f64; MODALITIES],
    /// Each expert's valence prediction.
    pub valence: [f64; MODALITIES],
    /// Each expert's arousal prediction.
    pub arousal: [f64; MODALITIES],
    /// True valence.
    pub target_valence: f64,
    /// True arousal.
    pub target_arousal: f64,
}

/// Gate training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GateParams {
    /// Adam step size.
    pub learning_rate: f64,
    /// Full-batch iterations.
    pub iterations: usize,
    /// Weight of the entropy bonus (0: none).
    pub entropy: f64,
    /// Weight of the reliability prior: a penalty on the expected unreliability of the
    /// fusion, sum_m w_m (1 - G_m). Where every expert is poor the squared error barely
    /// prefers one over another, and without the prior the gate may lean on a modality that
    /// is missing altogether; with it, weight moves to whatever was measured (0: none).
    pub reliability_prior: f64,
}

impl Default for GateParams {
    fn default() -> Self {
        GateParams {
            learning_rate: 0.05,
            iterations: 1500,
            entropy: 0.001,
            reliability_prior: 0.2,
        }
    }
}

/// The gate's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gate {
    /// W, one row per modality.
    pub w: [[f64; MODALITIES]; MODALITIES],
    /// b.
    pub b: [f64; MODALITIES],
}

impl Default for Gate {
    /// Equal weights whatever the reliabilities.
    fn default() -> Self {
        Gate {
            w: [[0.0; MODALITIES]; MODALITIES],
            b: [0.0; MODALITIES],
        }
    }
}

fn softmax(z: [f64; MODALITIES]) -> [f64; MODALITIES] {
    let max = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e = z.map(|v| (v - max).exp());
    let sum: f64 = e.iter().sum();
    e.map(|v| v / sum)
}

impl Gate {
    /// The modality weights for a reliability descriptor.
    pub fn weights(&self, g: [f64; MODALITIES]) -> [f64; MODALITIES] {
        let z = std::array::from_fn(|m| {
            self.b[m] + (0..MODALITIES).map(|k| self.w[m][k] * g[k]).sum::<f64>()
        });
        softmax(z)
    }

    /// Fused (valence, arousal) and the weights.
    pub fn fuse(
        &self,
        g: [f64; MODALITIES],
        valence: [f64; MODALITIES],
        arousal: [f64; MODALITIES],
    ) -> (f64, f64, [f64; MODALITIES]) {
        let w = self.weights(g);
        let dot = |p: [f64; MODALITIES]| (0..MODALITIES).map(|m| w[m] * p[m]).sum::<f64>();
        (dot(valence), dot(arousal), w)
    }

    /// Mean fused squared error (valence plus arousal) on examples.
    pub fn loss(&self, examples: &[GateExample]) -> f64 {
        examples
            .iter()
            .map(|e| {
                let (v, a, _) = self.fuse(e.reliability, e.valence, e.arousal);
                (v - e.target_valence).powi(2) + (a - e.target_arousal).powi(2)
            })
            .sum::<f64>()
            / examples.len().max(1) as f64
    }

    /// Trains a gate from equal weights.
    pub fn train(examples: &[GateExample], params: &GateParams) -> Gate {
        let mut gate = Gate::default();
        let n = examples.len().max(1) as f64;
        const P: usize = MODALITIES * MODALITIES + MODALITIES;
        let (mut m1, mut m2) = ([0.0; P], [0.0; P]);
        let (beta1, beta2) = (0.9f64, 0.999f64);
        for step in 1..=params.iterations {
            let mut grad = [0.0; P];
            for e in examples {
                let (v, a, w) = gate.fuse(e.reliability, e.valence, e.arousal);
                let (rv, ra) = (v - e.target_valence, a - e.target_arousal);
                // d loss / d z_m = sum over targets 2 r w_m (p_m - fused), minus the entropy bonus.
                let entropy: f64 = -w.iter().map(|x| x * x.max(1e-12).ln()).sum::<f64>();
                let unreliability: f64 = (0..MODALITIES)
                    .map(|k| w[k] * (1.0 - e.reliability[k]))
                    .sum();
                for m in 0..MODALITIES {
                    let mut dz =
                        2.0 * rv * w[m] * (e.valence[m] - v) + 2.0 * ra * w[m] * (e.arousal[m] - a);
                    // dH/dz_m = -w_m (ln w_m + H)
                    dz += params.entropy * w[m] * (w[m].max(1e-12).ln() + entropy);
                    dz += params.reliability_prior
                        * w[m]
                        * ((1.0 - e.reliability[m]) - unreliability);
                    for k in 0..MODALITIES {
                        grad[m * MODALITIES + k] += dz * e.reliability[k] / n;
                    }
                    grad[MODALITIES * MODALITIES + m] += dz / n;
                }
            }
            let t = step as i32;
            for p in 0..P {
                m1[p] = beta1 * m1[p] + (1.0 - beta1) * grad[p];
                m2[p] = beta2 * m2[p] + (1.0 - beta2) * grad[p] * grad[p];
                let update = params.learning_rate * (m1[p] / (1.0 - beta1.powi(t)))
                    / ((m2[p] / (1.0 - beta2.powi(t))).sqrt() + 1e-8);
                if p < MODALITIES * MODALITIES {
                    gate.w[p / MODALITIES][p % MODALITIES] -= update;
                } else {
                    gate.b[p - MODALITIES * MODALITIES] -= update;
                }
            }
        }
        gate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one_and_follow_reliability_after_training() {
        // Modality k is right when reliable and wrong otherwise.
        let mut examples = Vec::new();
        let mut s = 1u64;
        for i in 0..600 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let reliable = [
                (s >> 20).is_multiple_of(2),
                (s >> 30).is_multiple_of(2),
                !(s >> 40).is_multiple_of(3),
            ];
            let target = ((i % 17) as f64 / 8.0) - 1.0;
            let g = reliable.map(|r| if r { 1.0 } else { 0.0 });
            let p = reliable.map(|r| if r { target } else { -target + 0.7 });
            examples.push(GateExample {
                reliability: g,
                valence: p,
                arousal: p.map(|x| x * 0.5),
                target_valence: target,
                target_arousal: target * 0.5,
            });
        }
        let before = Gate::default().loss(&examples);
        let gate = Gate::train(&examples, &GateParams::default());
        let after = gate.loss(&examples);
        assert!(after < 0.5 * before, "loss {before} -> {after}");
        let w = gate.weights([0.0, 1.0, 1.0]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            w[0] < 0.1,
            "an unreliable modality gets little weight: {w:?}"
        );
    }

    #[test]
    fn the_reliability_prior_moves_weight_off_a_missing_modality_when_experts_tie() {
        // Every expert is equally wrong, so the squared error has no preference; only the
        // prior can say that a modality with reliability 0 should not be trusted.
        let examples: Vec<GateExample> = (0..200)
            .map(|i| {
                let missing = i % 3;
                let mut g = [0.8; MODALITIES];
                g[missing] = 0.0;
                GateExample {
                    reliability: g,
                    valence: [0.3; MODALITIES],
                    arousal: [0.5; MODALITIES],
                    target_valence: ((i % 7) as f64 - 3.0) / 3.0,
                    target_arousal: (i % 5) as f64 / 4.0,
                }
            })
            .collect();
        let without = Gate::train(
            &examples,
            &GateParams {
                reliability_prior: 0.0,
                ..GateParams::default()
            },
        );
        let with = Gate::train(&examples, &GateParams::default());
        let g = [0.0, 0.8, 0.8];
        let (w0, w1) = (without.weights(g)[0], with.weights(g)[0]);
        assert!(
            (w0 - 1.0 / 3.0).abs() < 0.05,
            "no preference without the prior: {w0}"
        );
        assert!(w1 < 0.1, "the missing modality loses its weight: {w1}");
    }
}
