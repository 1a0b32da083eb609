//! Affect perception (paper 3.2): per-modality gradient-boosted experts (Stage A) fused by a
//! softmax reliability gate (Stage B) into valence and arousal. This release holds the
//! estimator, its training (out-of-fold expert predictions for the gate, modality masking),
//! the metrics, and a generator of MOSEI-shaped data with a known hidden relation; the
//! CMU-SDK `.csd` reader, calibration and the CLI come next. [`AffectEstimator`] is the one
//! interface of every estimator (these experts and the pipeline's text estimate), and
//! [`AffectSample`] what each produces for the policy.

pub mod csd;
pub mod gate;
pub mod gbdt;
pub mod sample;
pub mod synth;

use serde::{Deserialize, Serialize};

pub use gate::{Gate, GateExample, GateParams, MODALITIES};
pub use gbdt::{Gbdt, GbdtParams, Loss, Matrix};
pub use sample::{AffectEstimator, AffectInput, AffectSample, ModalityFeatures};

/// Modality names, in the order of every per-modality array.
pub const MODALITY_NAMES: [&str; MODALITIES] = ["visual", "audio", "text"];

/// Segment-level features of every modality with their reliability, and the targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// One feature matrix per modality (rows are segments).
    pub features: [Matrix; MODALITIES],
    /// Reliability descriptor G per segment, one value per modality in [0, 1].
    pub reliability: Vec<[f64; MODALITIES]>,
    /// Valence targets in [-1, 1].
    pub valence: Vec<f64>,
    /// Arousal targets in [0, 1].
    pub arousal: Vec<f64>,
}

impl Dataset {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.valence.len()
    }

    /// True when there are no segments.
    pub fn is_empty(&self) -> bool {
        self.valence.is_empty()
    }

    /// The segments at `indices`.
    pub fn select(&self, indices: &[usize]) -> Dataset {
        Dataset {
            features: std::array::from_fn(|m| self.features[m].select(indices)),
            reliability: indices.iter().map(|&i| self.reliability[i]).collect(),
            valence: indices.iter().map(|&i| self.valence[i]).collect(),
            arousal: indices.iter().map(|&i| self.arousal[i]).collect(),
        }
    }

    /// A copy with modality `m` missing everywhere: features zeroed, reliability 0.
    pub fn masked(&self, m: usize) -> Dataset {
        let mut d = self.clone();
        d.features[m].data.iter_mut().for_each(|v| *v = 0.0);
        d.reliability.iter_mut().for_each(|g| g[m] = 0.0);
        d
    }
}

/// Training settings of the whole estimator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorParams {
    /// Expert settings; each modality's seed is offset from `expert.seed`.
    pub expert: GbdtParams,
    /// Gate settings.
    pub gate: GateParams,
    /// Folds for the out-of-fold expert predictions the gate learns from.
    pub folds: usize,
    /// Share of segments added again to the gate's examples with one modality masked
    /// (features zeroed, reliability 0).
    pub masking: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        EstimatorParams {
            expert: GbdtParams::default(),
            gate: GateParams::default(),
            folds: 3,
            masking: 0.5,
        }
    }
}

/// The trained estimator: a valence and an arousal expert per modality, the gate, and the
/// dev-set calibration of the fused outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimator {
    /// `experts[m] = (valence, arousal)`.
    pub experts: Vec<(Gbdt, Gbdt)>,
    /// The reliability gate.
    pub gate: Gate,
    /// Calibration of fused valence.
    #[serde(default)]
    pub valence_calibration: Calibration,
    /// Calibration of fused arousal.
    #[serde(default)]
    pub arousal_calibration: Calibration,
}

/// Errors of saving and loading an estimator.
#[derive(Debug, thiserror::Error)]
pub enum AffectError {
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A model file of another layout.
    #[error("{file}: not an RG-VLMD affect estimator ({message})")]
    Format {
        /// The file.
        file: String,
        /// What did not match.
        message: String,
    },
    /// A modality's feature row of another size than its experts were trained on.
    #[error("{modality} features: {found} values, the experts expect {expected}")]
    Features {
        /// The modality.
        modality: &'static str,
        /// Values the experts were trained on.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A reliability outside [0, 1].
    #[error("{modality} reliability must be in [0, 1], found {value}")]
    Reliability {
        /// The modality.
        modality: &'static str,
        /// The value given.
        value: f64,
    },
    /// An estimator built by hand with another number of expert pairs than modalities.
    #[error("the estimator has {found} expert pairs, expected {MODALITIES}")]
    Experts {
        /// Expert pairs found.
        found: usize,
    },
}

/// The model file inside an estimator directory.
pub const MODEL_FILE: &str = "estimator.json";

/// One segment's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Fused valence (unclipped).
    pub valence: f64,
    /// Fused arousal (unclipped).
    pub arousal: f64,
    /// Gate weights per modality.
    pub weights: [f64; MODALITIES],
    /// Each expert's valence.
    pub expert_valence: [f64; MODALITIES],
    /// Each expert's arousal.
    pub expert_arousal: [f64; MODALITIES],
    /// Reliability the fused estimate rests on: sum of weight times reliability.
    pub confidence: f64,
    /// Spread (max - min) of the valence of the experts whose modality is reliable (> 0.5).
    pub disagreement: f64,
}

fn expert_params(base: &GbdtParams, m: usize) -> GbdtParams {
    GbdtParams {
        seed: base.seed.wrapping_add(1000 * (m as u64 + 1)),
        ..base.clone()
    }
}

/// Trains one modality's two experts, with early stopping on `valid`.
fn train_experts(train: &Dataset, valid: &Dataset, m: usize, params: &GbdtParams) -> (Gbdt, Gbdt) {
    let p = expert_params(params, m);
    let v = Gbdt::fit(
        &train.features[m],
        &train.valence,
        Some((&valid.features[m], &valid.valence)),
        &p,
    );
    let a = Gbdt::fit(
        &train.features[m],
        &train.arousal,
        Some((&valid.features[m], &valid.arousal)),
        &p,
    );
    (v, a)
}

impl Estimator {
    /// Trains the experts on `train` (early stopping on `valid`), then the gate on out-of-fold
    /// expert predictions over `train`, with modality masking.
    pub fn train(train: &Dataset, valid: &Dataset, params: &EstimatorParams) -> Estimator {
        let n = train.len();
        let folds = params.folds.max(2).min(n.max(2));
        let mut oof = vec![([0.0; MODALITIES], [0.0; MODALITIES]); n];
        let mut masked_oof = vec![([0.0; MODALITIES], [0.0; MODALITIES]); n];
        for fold in 0..folds {
            let held: Vec<usize> = (0..n).filter(|i| i % folds == fold).collect();
            let rest: Vec<usize> = (0..n).filter(|i| i % folds != fold).collect();
            let (fit, out) = (train.select(&rest), train.select(&held));
            for m in 0..MODALITIES {
                let (ev, ea) = train_experts(&fit, valid, m, &params.expert);
                let zero = vec![0.0f32; train.features[m].cols];
                let (mv, ma) = (ev.predict(&zero), ea.predict(&zero));
                for (k, &i) in held.iter().enumerate() {
                    let row = out.features[m].row(k);
                    oof[i].0[m] = ev.predict(row);
                    oof[i].1[m] = ea.predict(row);
                    masked_oof[i].0[m] = mv;
                    masked_oof[i].1[m] = ma;
                }
            }
        }
        let mut rng = engine_core::rng::Rng::new(params.expert.seed ^ 0x5DEE_CE66);
        let mut examples = Vec::with_capacity(n * 2);
        for i in 0..n {
            let e = GateExample {
                reliability: train.reliability[i],
                valence: oof[i].0,
                arousal: oof[i].1,
                target_valence: train.valence[i],
                target_arousal: train.arousal[i],
            };
            examples.push(e);
            // Masking adds a copy of the segment with one modality missing (features zeroed,
            // reliability 0), so the gate learns what a missing modality looks like.
            if rng.unit() < params.masking {
                let m = rng.below(MODALITIES);
                let mut masked = e;
                masked.reliability[m] = 0.0;
                masked.valence[m] = masked_oof[i].0[m];
                masked.arousal[m] = masked_oof[i].1[m];
                examples.push(masked);
            }
        }
        let gate = Gate::train(&examples, &params.gate);
        let experts = (0..MODALITIES)
            .map(|m| train_experts(train, valid, m, &params.expert))
            .collect();
        let mut estimator = Estimator {
            experts,
            gate,
            valence_calibration: Calibration::default(),
            arousal_calibration: Calibration::default(),
        };
        estimator.calibrate(valid);
        estimator
    }

    /// Fits the output calibration on a development set.
    pub fn calibrate(&mut self, dev: &Dataset) {
        self.valence_calibration = Calibration::default();
        self.arousal_calibration = Calibration::default();
        let estimates: Vec<Estimate> = (0..dev.len()).map(|i| self.estimate(dev, i)).collect();
        let v: Vec<f64> = estimates.iter().map(|e| e.valence).collect();
        let a: Vec<f64> = estimates.iter().map(|e| e.arousal).collect();
        self.valence_calibration = Calibration::fit(&v, &dev.valence);
        self.arousal_calibration = Calibration::fit(&a, &dev.arousal);
    }

    /// Saves the estimator as one directory (`estimator.json`), atomically.
    pub fn save(&self, dir: &std::path::Path) -> Result<(), AffectError> {
        std::fs::create_dir_all(dir).map_err(|source| AffectError::Io {
            file: dir.display().to_string(),
            source,
        })?;
        let path = dir.join(MODEL_FILE);
        let saved = SavedEstimator {
            format: SAVED_FORMAT.into(),
            estimator: self.clone(),
        };
        let text = serde_json::to_string(&saved).map_err(|e| AffectError::Format {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        engine_core::io::write_atomic(&path, text.as_bytes()).map_err(|source| AffectError::Io {
            file: path.display().to_string(),
            source,
        })
    }

    /// Loads an estimator saved by [`Estimator::save`].
    pub fn load(dir: &std::path::Path) -> Result<Estimator, AffectError> {
        let path = dir.join(MODEL_FILE);
        let file = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|source| AffectError::Io {
            file: file.clone(),
            source,
        })?;
        let saved: SavedEstimator =
            serde_json::from_str(&text).map_err(|e| AffectError::Format {
                file: file.clone(),
                message: e.to_string(),
            })?;
        if saved.format != SAVED_FORMAT {
            return Err(AffectError::Format {
                file,
                message: format!("format {:?}, expected {SAVED_FORMAT:?}", saved.format),
            });
        }
        if saved.estimator.experts.len() != MODALITIES {
            let found = saved.estimator.experts.len();
            return Err(AffectError::Format {
                file,
                message: format!("{found} experts, expected {MODALITIES}"),
            });
        }
        Ok(saved.estimator)
    }

    /// Estimate for segment `i` of a dataset.
    pub fn estimate(&self, data: &Dataset, i: usize) -> Estimate {
        let rows: [&[f32]; MODALITIES] = std::array::from_fn(|m| data.features[m].row(i));
        self.estimate_rows(rows, data.reliability[i])
    }

    /// Estimate from one feature row per modality and the reliability descriptor.
    pub fn estimate_rows(&self, rows: [&[f32]; MODALITIES], g: [f64; MODALITIES]) -> Estimate {
        let ev: [f64; MODALITIES] = std::array::from_fn(|m| self.experts[m].0.predict(rows[m]));
        let ea: [f64; MODALITIES] = std::array::from_fn(|m| self.experts[m].1.predict(rows[m]));
        let (valence, arousal, weights) = self.gate.fuse(g, ev, ea);
        let (valence, arousal) = (
            self.valence_calibration.apply(valence),
            self.arousal_calibration.apply(arousal),
        );
        let reliable: Vec<f64> = (0..MODALITIES)
            .filter(|&m| g[m] > 0.5)
            .map(|m| ev[m])
            .collect();
        let disagreement = if reliable.len() > 1 {
            reliable.iter().copied().fold(f64::MIN, f64::max)
                - reliable.iter().copied().fold(f64::MAX, f64::min)
        } else {
            0.0
        };
        Estimate {
            valence,
            arousal,
            weights,
            expert_valence: ev,
            expert_arousal: ea,
            confidence: (0..MODALITIES).map(|m| weights[m] * g[m]).sum(),
            disagreement,
        }
    }
}

/// Dev-set calibration of one fused output (paper 3.5): an affine map fitted by least squares,
/// then variance matching, which rescales around the mean so the calibrated predictions
/// spread like the targets (gated ensembles compress their output range).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Multiplier.
    pub scale: f64,
    /// Offset.
    pub offset: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            scale: 1.0,
            offset: 0.0,
        }
    }
}

impl Calibration {
    /// Fits the calibration on development-set predictions and targets.
    pub fn fit(pred: &[f64], target: &[f64]) -> Calibration {
        let n = pred.len().min(target.len());
        if n < 2 {
            return Calibration::default();
        }
        let mean = |x: &[f64]| x[..n].iter().sum::<f64>() / n as f64;
        let (mp, mt) = (mean(pred), mean(target));
        let var =
            |x: &[f64], m: f64| x[..n].iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64;
        let (vp, vt) = (var(pred, mp), var(target, mt));
        if vp <= 1e-12 {
            return Calibration {
                scale: 0.0,
                offset: mt,
            };
        }
        // Affine least squares, then variance matching of the affine output.
        let cov = pred[..n]
            .iter()
            .zip(&target[..n])
            .map(|(p, t)| (p - mp) * (t - mt))
            .sum::<f64>()
            / n as f64;
        let slope = cov / vp;
        let matched = if slope.abs() > 1e-12 {
            slope.signum() * (vt / vp).sqrt()
        } else {
            slope
        };
        Calibration {
            scale: matched,
            offset: mt - matched * mp,
        }
    }

    /// Applies the calibration.
    pub fn apply(&self, x: f64) -> f64 {
        self.scale * x + self.offset
    }
}

const SAVED_FORMAT: &str = "rgvlmd-affect-estimator-1";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedEstimator {
    format: String,
    estimator: Estimator,
}

/// Regression metrics of predictions against targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Mean squared error.
    pub mse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Pearson correlation.
    pub pearson: f64,
    /// Concordance correlation coefficient.
    pub ccc: f64,
}

/// MSE, MAE, Pearson r and CCC.
pub fn metrics(pred: &[f64], target: &[f64]) -> Metrics {
    let n = pred.len().min(target.len()).max(1) as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / n;
    let (mp, mt) = (mean(pred), mean(target));
    let (mut vp, mut vt, mut cov, mut mse, mut mae) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (p, t) in pred.iter().zip(target) {
        vp += (p - mp).powi(2) / n;
        vt += (t - mt).powi(2) / n;
        cov += (p - mp) * (t - mt) / n;
        mse += (p - t).powi(2) / n;
        mae += (p - t).abs() / n;
    }
    let pearson = if vp > 0.0 && vt > 0.0 {
        cov / (vp * vt).sqrt()
    } else {
        0.0
    };
    let ccc = 2.0 * cov / (vp + vt + (mp - mt).powi(2)).max(1e-300);
    Metrics {
        mse,
        mae,
        pearson,
        ccc,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_restores_bias_and_spread() {
        let target: Vec<f64> = (0..100).map(|i| (i as f64 / 50.0) - 1.0).collect();
        let compressed: Vec<f64> = target.iter().map(|t| 0.3 * t + 0.2).collect();
        let c = Calibration::fit(&compressed, &target);
        for (p, t) in compressed.iter().zip(&target) {
            assert!((c.apply(*p) - t).abs() < 1e-9);
        }
        assert_eq!(
            Calibration::fit(&[0.5; 10], &target[..10]).apply(123.0),
            target[..10].iter().sum::<f64>() / 10.0
        );
    }

    #[test]
    fn save_and_load_round_trip_and_refuse_other_files() {
        let (estimator, _) = synth::small_trained_estimator();
        let dir = tempfile::tempdir().unwrap();
        estimator.save(dir.path()).unwrap();
        let loaded = Estimator::load(dir.path()).unwrap();
        assert!(
            loaded == estimator,
            "the loaded estimator differs from the saved one"
        );
        std::fs::write(
            dir.path().join(MODEL_FILE),
            "{\"format\": \"other\", \"estimator\": 3}",
        )
        .unwrap();
        let e = Estimator::load(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("estimator.json") && e.contains("not an RG-VLMD affect estimator"),
            "{e}"
        );
        assert!(Estimator::load(&dir.path().join("missing")).is_err());
    }

    #[test]
    fn metrics_of_known_series() {
        let t = [1.0, 2.0, 3.0, 4.0];
        let m = metrics(&t, &t);
        assert_eq!((m.mse, m.mae), (0.0, 0.0));
        assert!((m.pearson - 1.0).abs() < 1e-12 && (m.ccc - 1.0).abs() < 1e-12);
        let shifted = [2.0, 3.0, 4.0, 5.0];
        let m = metrics(&shifted, &t);
        assert!((m.mae - 1.0).abs() < 1e-12 && (m.pearson - 1.0).abs() < 1e-12);
        // CCC penalises the bias: 2 cov / (vp + vt + 1) = 2.5 / 3.5.
        assert!((m.ccc - 2.5 / 3.5).abs() < 1e-12);
    }
}
