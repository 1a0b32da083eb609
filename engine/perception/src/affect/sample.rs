//! What every affect estimator produces and the one trait they share, so that the pipeline
//! can run any of them: DESIGN.md's `StudentInput {text, optional features} ->
//! affect::Estimator -> AffectSample`. The trained experts and gate ([`Estimator`]) read the
//! per-modality features; the word-vector estimate of the pipeline reads the text. The
//! estimators do not smooth: the policy turns the samples into its smoothed state.

use super::{AffectError, Estimator, MODALITIES, MODALITY_NAMES};

/// One sentence's affect estimate, as the policy reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffectSample {
    /// Valence in [-1, 1].
    pub valence: f64,
    /// Arousal in [0, 1].
    pub arousal: f64,
    /// Gate confidence in [0, 1] (1 when unknown).
    pub confidence: f64,
    /// Spread of the experts' valence predictions (0 when unknown).
    pub disagreement: f64,
}

impl AffectSample {
    /// A sample with full confidence and no disagreement.
    pub fn new(valence: f64, arousal: f64) -> AffectSample {
        AffectSample {
            valence,
            arousal,
            confidence: 1.0,
            disagreement: 0.0,
        }
    }
}

/// One segment's pooled features of every modality (visual, audio, text, as in
/// [`MODALITY_NAMES`]) and how far each can be trusted.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalityFeatures {
    /// One feature row per modality; a missing modality is an empty row (or zeros) with
    /// reliability 0, as the gate was trained to see it.
    pub rows: [Vec<f32>; MODALITIES],
    /// Reliability descriptor G, one value per modality in [0, 1].
    pub reliability: [f64; MODALITIES],
}

/// What an estimator reads of the learner's turn: the sentence, and the per-modality
/// features where a recording gave some. (A hand-set valence and arousal is not an input:
/// the pipeline lets it replace the estimate.)
#[derive(Debug, Clone, Copy)]
pub struct AffectInput<'a> {
    /// The learner's sentence (or paragraph).
    pub text: &'a str,
    /// Features of the same turn, if any.
    pub features: Option<&'a ModalityFeatures>,
}

/// An affect estimator: the learner's input to one [`AffectSample`] within the policy's
/// ranges. `Send + Sync` so that a pipeline session holding one can move to a worker thread.
pub trait AffectEstimator: Send + Sync {
    /// A short name for reports ("text", "experts+gate").
    fn name(&self) -> &str;

    /// The estimate of one learner turn; an error names the input that does not fit.
    fn estimate(&self, input: &AffectInput<'_>) -> Result<AffectSample, AffectError>;
}

impl Estimator {
    /// The fused estimate of one turn's features as a policy sample: valence clipped to
    /// [-1, 1], arousal to [0, 1], disagreement to [0, 2]; the confidence is the gate's.
    /// A modality given as an empty row counts as missing (zeros); any other row must have
    /// as many values as the experts were trained on, and reliabilities must be in [0, 1].
    pub fn sample(&self, features: &ModalityFeatures) -> Result<AffectSample, AffectError> {
        if self.experts.len() != MODALITIES {
            return Err(AffectError::Experts {
                found: self.experts.len(),
            });
        }
        let mut zero_rows: [Vec<f32>; MODALITIES] = Default::default();
        for m in 0..MODALITIES {
            let name = MODALITY_NAMES[m];
            let expected = self.experts[m].0.features.max(self.experts[m].1.features);
            let g = features.reliability[m];
            if !(0.0..=1.0).contains(&g) {
                return Err(AffectError::Reliability {
                    modality: name,
                    value: g,
                });
            }
            match features.rows[m].len() {
                0 => zero_rows[m] = vec![0.0; expected],
                found if found != expected => {
                    return Err(AffectError::Features {
                        modality: name,
                        expected,
                        found,
                    });
                }
                _ => {}
            }
        }
        let rows: [&[f32]; MODALITIES] = std::array::from_fn(|m| {
            if features.rows[m].is_empty() {
                zero_rows[m].as_slice()
            } else {
                features.rows[m].as_slice()
            }
        });
        let e = self.estimate_rows(rows, features.reliability);
        let finite_or = |x: f64, default: f64| if x.is_finite() { x } else { default };
        Ok(AffectSample {
            valence: finite_or(e.valence, 0.0).clamp(-1.0, 1.0),
            arousal: finite_or(e.arousal, 0.5).clamp(0.0, 1.0),
            confidence: finite_or(e.confidence, 0.0).clamp(0.0, 1.0),
            disagreement: finite_or(e.disagreement, 0.0).clamp(0.0, 2.0),
        })
    }
}

/// The trained experts and gate read the features only; a turn without features is a turn
/// with every modality missing, which the gate answers with zero confidence (the policy then
/// says `unclear`).
impl AffectEstimator for Estimator {
    fn name(&self) -> &str {
        "experts+gate"
    }

    fn estimate(&self, input: &AffectInput<'_>) -> Result<AffectSample, AffectError> {
        match input.features {
            Some(features) => self.sample(features),
            None => self.sample(&ModalityFeatures {
                rows: Default::default(),
                reliability: [0.0; MODALITIES],
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> (Estimator, crate::affect::Dataset) {
        crate::affect::synth::small_trained_estimator()
    }

    #[test]
    fn the_sample_is_the_fused_estimate_within_the_policy_ranges() {
        let (estimator, data) = tiny();
        for i in 0..20 {
            let features = ModalityFeatures {
                rows: std::array::from_fn(|m| data.features[m].row(i).to_vec()),
                reliability: data.reliability[i],
            };
            let input = AffectInput {
                text: "ignored",
                features: Some(&features),
            };
            let s = AffectEstimator::estimate(&estimator, &input).unwrap();
            let e = estimator.estimate(&data, i);
            assert_eq!(s.valence, e.valence.clamp(-1.0, 1.0));
            assert_eq!(s.arousal, e.arousal.clamp(0.0, 1.0));
            assert_eq!(s.confidence, e.confidence.clamp(0.0, 1.0));
            crate::policy::Policy::validate_sample(&s, i).unwrap();
        }
    }

    #[test]
    fn missing_features_give_no_confidence_and_wrong_sizes_are_named() {
        let (estimator, _) = tiny();
        let none = AffectInput {
            text: "hello",
            features: None,
        };
        let s = AffectEstimator::estimate(&estimator, &none).unwrap();
        assert_eq!(s.confidence, 0.0);
        let short = ModalityFeatures {
            rows: [vec![0.0; 6], vec![0.0; 2], vec![]],
            reliability: [1.0, 1.0, 0.0],
        };
        let e = estimator.sample(&short).unwrap_err().to_string();
        assert!(
            e.contains("audio") && e.contains('5') && e.contains('2'),
            "{e}"
        );
        let unreliable = ModalityFeatures {
            rows: Default::default(),
            reliability: [0.0, 1.5, 0.0],
        };
        let e = estimator.sample(&unreliable).unwrap_err().to_string();
        assert!(e.contains("audio") && e.contains("1.5"), "{e}");
    }
}
