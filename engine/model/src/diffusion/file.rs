//! The model file: the denoiser's weights in safetensors, with everything sampling needs in the
//! header's metadata (the network shape, the corpus representation and skeleton, the
//! normalisation statistics, the training config), so that one file makes a BVH.

use std::collections::HashMap;
use std::path::Path;

use burn::module::Module;
use burn::store::{BurnpackStore, ModuleSnapshot, SafetensorsStore};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::DiffusionError;
use super::config::{DenoiserConfig, TrainConfig};
use super::model::Denoiser;
use crate::corpus::{PackedCorpus, Representation};

/// The `format` value of a model file's metadata.
pub const MODEL_FORMAT: &str = "rgvlmd-rapid-motion";
/// The metadata layout version.
pub const MODEL_VERSION: u32 = 1;
/// The safetensors metadata key holding [`ModelMeta`] as JSON.
pub const META_KEY: &str = "rgvlmd.model";

/// What a model file says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMeta {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Metadata layout version.
    pub version: u32,
    /// The network shape.
    pub config: DenoiserConfig,
    /// What the gesture, audio and text columns mean.
    pub representation: Representation,
    /// The skeleton generated motion is written on (BVH header, no frames).
    pub skeleton_bvh: String,
    /// Gesture column means (motion is generated normalised).
    pub gesture_mean: Vec<f32>,
    /// Gesture column standard deviations.
    pub gesture_std: Vec<f32>,
    /// Speech condition column means.
    pub condition_mean: Vec<f32>,
    /// Speech condition column standard deviations.
    pub condition_std: Vec<f32>,
    /// Frames generated per window.
    pub length: usize,
    /// Seed-prefix frames.
    pub seed_frames: usize,
    /// The act scales the model was trained with (the sampling defaults).
    pub lambda_c: f32,
    /// See `lambda_c`.
    pub lambda_f: f32,
    /// The training config.
    pub training: TrainConfig,
    /// Mean frame-to-frame step of the corpus motion (normalised units, L2 over the columns):
    /// the yardstick of seam continuity.
    pub frame_step_mean: f32,
    /// 95th percentile of those steps.
    pub frame_step_p95: f32,
}

impl ModelMeta {
    /// The guidance a sample of this model gets, for reports: the `requested` scale, or for
    /// a distilled model the teacher's scale it learned (the request does not change it).
    pub fn guidance_text(&self, requested: f32) -> String {
        if self.training.is_distillation() {
            format!(
                "guidance {} distilled (one call per step)",
                self.training.teacher_guidance
            )
        } else {
            format!("guidance {requested}")
        }
    }

    /// The metadata of a model trained with `config` on `corpus`.
    pub fn new(
        config: &TrainConfig,
        corpus: &PackedCorpus,
        condition_mean: Vec<f32>,
        condition_std: Vec<f32>,
    ) -> ModelMeta {
        ModelMeta {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            config: config.denoiser(corpus),
            representation: corpus.representation.clone(),
            skeleton_bvh: corpus.skeleton_bvh.clone(),
            gesture_mean: corpus.gesture_mean.clone(),
            gesture_std: corpus.gesture_std.clone(),
            condition_mean,
            condition_std,
            length: config.length,
            seed_frames: config.seed_frames,
            lambda_c: config.lambda_c,
            lambda_f: config.lambda_f,
            training: config.clone(),
            frame_step_mean: 0.0,
            frame_step_p95: 0.0,
        }
        .with_frame_steps(corpus)
    }

    /// Measures the corpus's frame-to-frame steps in normalised units.
    fn with_frame_steps(mut self, corpus: &PackedCorpus) -> ModelMeta {
        let dm = self.config.gesture_dim;
        let mut steps = Vec::new();
        for clip in &corpus.clips {
            for f in 1..clip.frames {
                let step: f32 = (0..dm)
                    .map(|k| {
                        let d = (clip.gesture[f * dm + k] - clip.gesture[(f - 1) * dm + k])
                            / self.gesture_std[k];
                        d * d
                    })
                    .sum::<f32>()
                    .sqrt();
                steps.push(step);
            }
        }
        steps.sort_by(f32::total_cmp);
        self.frame_step_mean = steps.iter().sum::<f32>() / steps.len().max(1) as f32;
        self.frame_step_p95 = steps
            .get((steps.len() as f32 * 0.95) as usize)
            .copied()
            .unwrap_or(0.0);
        self
    }

    /// Checks the lengths of the statistics against the shape.
    fn check(&self) -> Result<(), DiffusionError> {
        let c = &self.config;
        c.validate()?;
        let checks = [
            ("gesture_mean", self.gesture_mean.len(), c.gesture_dim),
            ("gesture_std", self.gesture_std.len(), c.gesture_dim),
            (
                "condition_mean",
                self.condition_mean.len(),
                c.condition_dim(),
            ),
            ("condition_std", self.condition_std.len(), c.condition_dim()),
            (
                "representation gesture columns",
                self.representation.gesture_dim(),
                c.gesture_dim,
            ),
            (
                "representation audio columns",
                self.representation.audio_dim(),
                c.audio_dim,
            ),
            (
                "representation text columns",
                self.representation.text_dim(),
                c.text_dim,
            ),
        ];
        for (name, found, expected) in checks {
            if found != expected {
                return Err(super::setting_error(format!(
                    "{name} has {found} values, the network {expected}"
                )));
            }
        }
        if self.length == 0 {
            return Err(super::setting_error("length must be at least 1"));
        }
        Ok(())
    }
}

/// A trained RAPID-Motion model ready to sample.
#[derive(Debug)]
pub struct RapidMotion {
    /// What the file says about itself.
    pub meta: ModelMeta,
    /// The network.
    pub net: Denoiser,
    /// Where it runs.
    pub device: Device,
    /// The same weights for the CPU sampling kernel.
    pub fast: super::fast::FastDenoiser,
}

/// The shipped default model, trained on the procedural corpus (its command, data seed and
/// training curve are beside it in `assets/models/`).
pub const DEFAULT_MODEL: &[u8] =
    include_bytes!("../../../../assets/models/rapid-motion.safetensors");

/// The models shipped with the default, embedded so that comparisons work out of the box: the
/// conditioning ablation's FiLM and `none` variants of the default model (the same corpus,
/// config and training seed), and the default's guidance-distilled student (one network call
/// per step); `assets/models/README.md`. Name and file bytes, the default first.
pub const SHIPPED_MODELS: [(&str, &[u8]); 4] = [
    ("default (additive)", DEFAULT_MODEL),
    (
        "FiLM",
        include_bytes!("../../../../assets/models/rapid-motion-film.safetensors"),
    ),
    (
        "none (speech only)",
        include_bytes!("../../../../assets/models/rapid-motion-none.safetensors"),
    ),
    (
        "additive, guidance distilled",
        include_bytes!("../../../../assets/models/rapid-motion-distilled.safetensors"),
    ),
];

fn checkpoint_err(file: &str, message: impl Into<String>) -> DiffusionError {
    DiffusionError::Checkpoint {
        file: file.to_string(),
        message: message.into(),
    }
}

/// The metadata map of a safetensors file (its header's `__metadata__`).
pub fn safetensors_metadata(
    bytes: &[u8],
    file: &str,
) -> Result<HashMap<String, String>, DiffusionError> {
    if bytes.len() < 8 {
        return Err(checkpoint_err(file, "shorter than a safetensors header"));
    }
    let len = u64::from_le_bytes(bytes[..8].try_into().unwrap_or([0; 8])) as usize;
    let header = bytes.get(8..8usize.saturating_add(len)).ok_or_else(|| {
        checkpoint_err(
            file,
            format!("the header claims {len} bytes, the file is shorter"),
        )
    })?;
    let value: serde_json::Value = serde_json::from_slice(header)
        .map_err(|e| checkpoint_err(file, format!("the safetensors header is not JSON: {e}")))?;
    Ok(value
        .get("__metadata__")
        .and_then(|m| m.as_object())
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| v.as_str().map(|s| (k.clone(), s.to_string())))
                .collect()
        })
        .unwrap_or_default())
}

/// Serialised weights of a network, with metadata.
pub(crate) fn weights_bytes(
    net: &Denoiser,
    metadata: Vec<(String, String)>,
) -> Result<Vec<u8>, DiffusionError> {
    let mut store = SafetensorsStore::from_bytes(None);
    for (k, v) in metadata {
        store = store.metadata(k, v);
    }
    net.save_into(&mut store)
        .map_err(|e| checkpoint_err("model", format!("saving the weights: {e:?}")))?;
    store
        .get_bytes()
        .map_err(|e| checkpoint_err("model", format!("saving the weights: {e:?}")))
}

/// Loads safetensors weights into a network of the same shape.
pub(crate) fn load_weights(mut net: Denoiser, path: &Path) -> Result<Denoiser, DiffusionError> {
    let bytes = std::fs::read(path)
        .map_err(|e| checkpoint_err(&path.display().to_string(), e.to_string()))?;
    apply_weights(&mut net, bytes, &path.display().to_string())?;
    Ok(net)
}

fn apply_weights(net: &mut Denoiser, bytes: Vec<u8>, file: &str) -> Result<(), DiffusionError> {
    let mut store = SafetensorsStore::from_bytes(Some(bytes)).validate(true);
    let result = net
        .load_from(&mut store)
        .map_err(|e| checkpoint_err(file, format!("the weights do not fit the network: {e:?}")))?;
    if !result.is_success() || !result.missing.is_empty() {
        return Err(checkpoint_err(
            file,
            format!("the weights do not fit the network: {result:?}"),
        ));
    }
    Ok(())
}

/// Saves a training network with its parameter identities (for the optimiser state).
/// The network as a burnpack (its parameters with their ids), the bytes of a checkpoint's
/// `live.bpk`; an error names `path`, the file they are for.
pub(crate) fn burnpack_bytes(net: &Denoiser, path: &Path) -> Result<Vec<u8>, DiffusionError> {
    let mut store = BurnpackStore::from_bytes(None);
    net.save_into(&mut store)
        .map_err(|e| checkpoint_err(&path.display().to_string(), format!("{e:?}")))?;
    let bytes = store
        .get_bytes()
        .map_err(|e| checkpoint_err(&path.display().to_string(), format!("{e:?}")))?;
    Ok(bytes.to_vec())
}

/// Loads a file of [`burnpack_bytes`].
pub(crate) fn load_burnpack(mut net: Denoiser, path: &Path) -> Result<Denoiser, DiffusionError> {
    let bytes = std::fs::read(path)
        .map_err(|e| checkpoint_err(&path.display().to_string(), e.to_string()))?;
    let mut store = BurnpackStore::from_bytes(Some(burn::tensor::Bytes::from_bytes_vec(bytes)));
    let result = net
        .load_from(&mut store)
        .map_err(|e| checkpoint_err(&path.display().to_string(), format!("{e:?}")))?;
    if !result.is_success() || !result.missing.is_empty() {
        return Err(checkpoint_err(
            &path.display().to_string(),
            format!("{result:?}"),
        ));
    }
    Ok(net)
}

/// Writes a file atomically (the engine's one writer), naming it in the error.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DiffusionError> {
    engine_core::io::write_atomic(path, bytes)
        .map_err(|e| checkpoint_err(&path.display().to_string(), e.to_string()))
}

impl RapidMotion {
    /// A model from its metadata and network.
    pub fn from_parts(meta: ModelMeta, net: Denoiser, device: Device) -> RapidMotion {
        RapidMotion {
            fast: super::fast::FastDenoiser::from(&net),
            meta,
            net,
            device,
        }
    }

    /// Reads a model file.
    pub fn load(path: &Path, device: &Device) -> Result<RapidMotion, DiffusionError> {
        let bytes = std::fs::read(path)
            .map_err(|e| checkpoint_err(&path.display().to_string(), e.to_string()))?;
        RapidMotion::from_bytes(bytes, &path.display().to_string(), device)
    }

    /// The shipped default model.
    pub fn default_model(device: &Device) -> Result<RapidMotion, DiffusionError> {
        RapidMotion::from_bytes(DEFAULT_MODEL.to_vec(), "the embedded default model", device)
    }

    /// A model from the bytes of a file called `name` in messages.
    pub fn from_bytes(
        bytes: Vec<u8>,
        name: &str,
        device: &Device,
    ) -> Result<RapidMotion, DiffusionError> {
        let metadata = safetensors_metadata(&bytes, name)?;
        let json = metadata.get(META_KEY).ok_or_else(|| {
            checkpoint_err(
                name,
                format!("no {META_KEY} metadata: not a RAPID-Motion model file"),
            )
        })?;
        let meta: ModelMeta = serde_json::from_str(json)
            .map_err(|e| checkpoint_err(name, format!("the {META_KEY} metadata: {e}")))?;
        if meta.format != MODEL_FORMAT || meta.version != MODEL_VERSION {
            return Err(checkpoint_err(
                name,
                format!(
                    "format {} v{}, expected {MODEL_FORMAT} v{MODEL_VERSION}",
                    meta.format, meta.version
                ),
            ));
        }
        meta.check().map_err(|e| e.in_file(name))?;
        // A header may claim any shape: the network is only built when the file holds at
        // least the weights of its attention and feed-forward blocks.
        let (c, n) = (&meta.config, &meta.config.network);
        let inputs = c
            .gesture_dim
            .saturating_add(c.audio_dim)
            .saturating_add(c.text_dim);
        let speech_path = if n.speech_window == 0 {
            0
        } else {
            n.speech_window
                .saturating_mul(2)
                .saturating_add(1)
                .saturating_mul(n.d_model)
                .saturating_mul(n.d_model)
        };
        let least = n
            .layers
            .saturating_mul(n.d_model)
            .saturating_mul(
                n.d_model
                    .saturating_mul(4)
                    .saturating_add(n.ff.saturating_mul(2)),
            )
            .saturating_add(inputs.saturating_mul(n.d_model))
            .saturating_add(speech_path);
        if least > bytes.len() / 4 {
            return Err(checkpoint_err(
                name,
                format!(
                    "the metadata describes a network of at least {least} weights \
                     ({} layers of width {} and feed-forward {}), but the file holds {} bytes",
                    n.layers,
                    n.d_model,
                    n.ff,
                    bytes.len()
                ),
            ));
        }
        let mut net = Denoiser::new(&meta.config, device).map_err(|e| e.in_file(name))?;
        apply_weights(&mut net, bytes, name)?;
        Ok(RapidMotion::from_parts(meta, net.valid(), device.clone()))
    }

    /// Loads a model and refuses it unless its shape and representation are `expected`'s,
    /// naming the first field that differs.
    pub fn load_expecting(
        path: &Path,
        expected: &DenoiserConfig,
        representation: &Representation,
        device: &Device,
    ) -> Result<RapidMotion, DiffusionError> {
        let model = RapidMotion::load(path, device)?;
        if let Some(diff) = first_difference(&model.meta.config, expected) {
            return Err(DiffusionError::Mismatch {
                file: path.display().to_string(),
                message: diff,
            });
        }
        if model.meta.representation != *representation {
            return Err(DiffusionError::Mismatch {
                file: path.display().to_string(),
                message: "the representation differs from the corpus's (joints, rotation or feature columns)".into(),
            });
        }
        Ok(model)
    }

    /// Trainable parameters of the network.
    pub fn parameters(&self) -> usize {
        self.net.num_params()
    }

    /// Writes the model file (atomically).
    pub fn save(&self, path: &Path) -> Result<(), DiffusionError> {
        let json = serde_json::to_string(&self.meta)
            .map_err(|e| checkpoint_err(&path.display().to_string(), e.to_string()))?;
        let bytes = weights_bytes(&self.net, vec![(META_KEY.to_string(), json)])?;
        write_atomic(path, &bytes)
    }
}

/// The fields on which two values of a config type differ, in field order: (name, first
/// value, second value), as JSON; one entry "unreadable" when they do not serialise to objects.
pub(crate) fn field_differences<T: Serialize>(
    a: &T,
    b: &T,
) -> Vec<(String, serde_json::Value, serde_json::Value)> {
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return vec![(
            "unreadable config".into(),
            Default::default(),
            Default::default(),
        )];
    };
    a.into_iter()
        .filter_map(|(k, v)| {
            let other = b.get(&k).cloned().unwrap_or_default();
            (other != v).then_some((k, v, other))
        })
        .collect()
}

/// The first field on which two network shapes differ, as `field: file value, expected value`.
pub fn first_difference(found: &DenoiserConfig, expected: &DenoiserConfig) -> Option<String> {
    field_differences(found, expected)
        .into_iter()
        .next()
        .map(|(k, v, e)| format!("{k} is {v} in the checkpoint but {e} is expected"))
}
