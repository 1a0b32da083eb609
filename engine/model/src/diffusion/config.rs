//! The configuration types of RAPID-Motion: the conditioning mode, the network's shape, the
//! denoiser's full configuration (shape plus the corpus's column counts) and the training
//! config, which embeds the same shape. Nothing here depends on burn.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::schedule::{Prediction, StepDraw};
use super::{DiffusionError, setting_error};
use crate::corpus::PackedCorpus;
use engine_perception::reasoning::ACTS;

/// How the teaching act reaches the denoiser, chosen per model (the ablation of section 4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Conditioning {
    /// No act signal: the DiffuseStyleGesture+-style baseline.
    None,
    /// FiLM: the act embeddings scale and shift the motion latent.
    Film,
    /// Additive latent conditioning, h' = h + lambda_c e_c + lambda_f e_t (section 3.4.3).
    Additive,
}

impl Conditioning {
    /// Parses `none`, `film` or `additive`.
    pub fn parse(text: &str) -> Option<Conditioning> {
        match text {
            "none" => Some(Conditioning::None),
            "film" => Some(Conditioning::Film),
            "additive" => Some(Conditioning::Additive),
            _ => None,
        }
    }

    /// The mode's name as the configs spell it.
    pub fn name(self) -> &'static str {
        match self {
            Conditioning::None => "none",
            Conditioning::Film => "film",
            Conditioning::Additive => "additive",
        }
    }
}

/// What the auxiliary act classifier reads (beyond the paper: the paper's head reads the
/// middle block's latent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActHead {
    /// The middle block's latent, pooled over the generated frames (the paper). That latent has
    /// the act embedding added, so the head can be right without the motion carrying the act.
    #[default]
    Latent,
    /// The clean-motion estimate the network gives: each gesture column's mean, deviation and
    /// mean absolute change over the generated frames, the features an act recogniser reads, so
    /// that the loss pushes the motion itself to show the act.
    Motion,
}

/// The shape of a denoiser: what a checkpoint must match to be loaded into it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenoiserConfig {
    /// Columns of a gesture frame.
    pub gesture_dim: usize,
    /// Columns of an audio feature frame.
    pub audio_dim: usize,
    /// Columns of a text feature frame.
    pub text_dim: usize,
    /// Teaching acts.
    pub acts: usize,
    /// The corpus-independent shape, as a training config gives it.
    #[serde(flatten)]
    pub network: NetworkShape,
}

impl DenoiserConfig {
    /// Columns of the normalised speech condition the network reads: audio, text and the
    /// columns derived from them (`word_phase`, `prominence_phase`).
    pub fn condition_dim(&self) -> usize {
        self.audio_dim + self.text_dim + super::input::DerivedColumns::of(&self.network).width()
    }

    /// Checks that the sizes make a network (heads divide the width, nothing is zero).
    pub fn validate(&self) -> Result<(), DiffusionError> {
        let sizes = [
            ("gesture_dim", self.gesture_dim),
            ("audio_dim + text_dim", self.condition_dim()),
            ("acts", self.acts),
            ("d_model", self.network.d_model),
            ("heads", self.network.heads),
            ("layers", self.network.layers),
            ("ff", self.network.ff),
            ("diffusion_steps", self.network.diffusion_steps),
        ];
        if let Some((name, _)) = sizes.iter().find(|(_, v)| *v == 0) {
            return Err(setting_error(format!("{name} must be at least 1")));
        }
        // Far beyond any model of this kind; a file claiming more is damaged or hostile.
        const MOST: usize = 1 << 16;
        if let Some((name, v)) = sizes.iter().find(|(_, v)| *v > MOST) {
            return Err(setting_error(format!("{name} is {v}, more than {MOST}")));
        }
        // Ten seconds either side at 30 fps is more than any gesture phase needs.
        const WIDEST_SPEECH_WINDOW: usize = 300;
        if self.network.speech_window > WIDEST_SPEECH_WINDOW {
            return Err(setting_error(format!(
                "speech_window is {}, more than {WIDEST_SPEECH_WINDOW} frames",
                self.network.speech_window
            )));
        }
        if self.network.prominence_phase && !super::input::holds_prosody(self.audio_dim) {
            return Err(setting_error(format!(
                "prominence_phase reads the pitch and energy of the packed audio layout, but the \
                 audio rows have {} columns, fewer than {}",
                self.audio_dim,
                crate::corpus::pack::ENERGY_COLUMN + 1
            )));
        }
        if !self.network.d_model.is_multiple_of(self.network.heads)
            || !self.network.d_model.is_multiple_of(2)
        {
            return Err(setting_error(format!(
                "d_model {} must be even and divisible by heads {}",
                self.network.d_model, self.network.heads
            )));
        }
        Ok(())
    }

    /// The block whose output feeds the auxiliary act classifier (the middle one).
    pub fn act_head_block(&self) -> usize {
        (self.network.layers.saturating_sub(1)) / 2
    }
}

/// The network's shape apart from the corpus's column counts: what a training config chooses
/// and a model file records. [`DenoiserConfig`] and [`TrainConfig`] both embed it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NetworkShape {
    /// Width of the latent.
    pub d_model: usize,
    /// Attention heads.
    pub heads: usize,
    /// Transformer blocks.
    pub layers: usize,
    /// Hidden width of the feed-forward layers.
    pub ff: usize,
    /// Half-width W of the cross-attention window, frames.
    pub window: usize,
    /// Act conditioning mode.
    pub conditioning: Conditioning,
    /// What the network predicts.
    pub prediction: Prediction,
    /// Training diffusion steps T.
    pub diffusion_steps: usize,
    /// What the auxiliary act classifier reads (files without the key: the latent).
    #[serde(default)]
    pub act_head: ActHead,
    /// Beyond the paper: add to the output the noisy motion times a per-column gain learnt
    /// from the noise level (starting at zero), so that the network need not rebuild a nearly
    /// clean motion through its latent, which loses the fine dynamics (files without the key:
    /// off).
    #[serde(default)]
    pub input_skip: bool,
    /// Beyond the paper: each frame also reads the projected speech of the frames up to this
    /// many either side of it, side by side through one linear layer (a convolution along
    /// time), added to its input, so that a stroke can be timed against a prominence without
    /// attention working out where in its window the prominence lies (0, and files without
    /// the key: off).
    #[serde(default)]
    pub speech_window: usize,
    /// Beyond the paper: beat-aware positional input. Each frame also reads how near it lies
    /// to the start of the word before it and of the word after it (decaying over 0.1 and
    /// 0.33 s), taken from the text columns' word changes, so that a stroke can be placed on a
    /// word's onset without attention measuring the distance (files without the key: off).
    #[serde(default)]
    pub word_phase: bool,
    /// Beyond the paper: beat-aware positional input from the audio. Each frame also reads
    /// how near it lies to the prosodic prominence before it and the one after it (decaying
    /// over 0.1 and 0.33 s, scaled by the prominence's strength), found in the audio rows'
    /// pitch and energy as the corpus finds the prominences it places strokes on (files
    /// without the key: off).
    #[serde(default)]
    pub prominence_phase: bool,
    /// Beyond the paper: classifier-free guidance on the speech as well as the act. A training
    /// window whose act is dropped also loses its speech (its condition rows set to the
    /// corpus mean), and the sampler's unconditioned branch reads no speech either, so that
    /// guidance strengthens what the speech asks for, as it does the act (files without the
    /// key: off, the unconditioned branch keeps the speech).
    #[serde(default)]
    pub guide_speech: bool,
}

impl Default for NetworkShape {
    fn default() -> NetworkShape {
        NetworkShape {
            d_model: 128,
            heads: 4,
            layers: 4,
            ff: 256,
            window: 15,
            conditioning: Conditioning::Additive,
            prediction: Prediction::Epsilon,
            diffusion_steps: 1000,
            act_head: ActHead::Latent,
            input_skip: false,
            speech_window: 0,
            word_phase: false,
            prominence_phase: false,
            guide_speech: false,
        }
    }
}

/// Everything a training run is given (a TOML file; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// The network's shape (the same keys as before, at the top level of the file).
    #[serde(flatten)]
    pub network: NetworkShape,
    /// Frames generated per window.
    pub length: usize,
    /// Seed-prefix frames before them.
    pub seed_frames: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Windows per step.
    pub batch: usize,
    /// Peak learning rate.
    pub learning_rate: f64,
    /// Linear warm-up steps.
    pub warmup: usize,
    /// AdamW decoupled weight decay.
    pub weight_decay: f32,
    /// Gradient-norm clip (0 turns it off).
    pub grad_clip: f32,
    /// EMA decay of the weights the model file keeps.
    pub ema_decay: f32,
    /// Weight of the auxiliary act loss.
    pub lambda_act: f32,
    /// Clip-level act scale in training (and the default at sampling).
    pub lambda_c: f32,
    /// Frame-level act scale in training (and the default at sampling).
    pub lambda_f: f32,
    /// Probability of dropping the act signal for a window (for guidance).
    pub act_dropout: f32,
    /// Weight of a velocity loss on the clean-motion estimate (0 is the paper's plain loss).
    pub velocity_weight: f32,
    /// Weight of a timing loss on the clean-motion estimate (beyond the paper): the squared
    /// error of each frame's pose speed (the norm of its change over every gesture column),
    /// which does not depend on a stroke's direction, so that the estimate keeps its strokes
    /// where the speech puts them even when it cannot know which way they go (0 turns it off).
    pub speed_weight: f32,
    /// How each training window's noise level is drawn (`uniform`, the paper's, or `edm`);
    /// validation windows are always drawn uniformly, so that validation losses compare
    /// across draws.
    pub step_draw: StepDraw,
    /// Draw each batch's windows cycling through the acts (by the act on most of a window's
    /// frames), so that rare acts are learned as well as common ones.
    pub balance_acts: bool,
    /// Every how many steps the validation loss is measured (and a checkpoint written).
    pub validate_every: usize,
    /// Held-out windows in the validation loss.
    pub validation_windows: usize,
    /// Every how many clips one is held out for validation.
    pub hold_out_every: usize,
    /// Seed of the initial weights and of every draw.
    pub seed: u64,
    /// Guidance distillation (beyond the paper): the model file of a teacher whose
    /// classifier-free-guided prediction this network learns to give in one call per step,
    /// starting from the teacher's weights; empty for ordinary training.
    pub teacher: String,
    /// The guidance scale of the teacher's prediction in distillation (at the act scales
    /// `lambda_c` and `lambda_f`).
    pub teacher_guidance: f32,
}

/// Floor under a squared pose speed in the timing loss ([`TrainConfig::speed_weight`]), so
/// that a still frame's speed has a gradient; both training paths add it.
pub(crate) const SPEED_FLOOR: f32 = 1e-6;

impl Default for TrainConfig {
    fn default() -> TrainConfig {
        TrainConfig {
            network: NetworkShape::default(),
            length: 120,
            seed_frames: 30,
            steps: 3000,
            batch: 16,
            learning_rate: 1e-3,
            warmup: 100,
            weight_decay: 1e-4,
            grad_clip: 1.0,
            ema_decay: 0.995,
            lambda_act: 0.1,
            lambda_c: 1.0,
            lambda_f: 1.0,
            act_dropout: 0.1,
            velocity_weight: 0.0,
            speed_weight: 0.0,
            step_draw: StepDraw::Uniform,
            balance_acts: false,
            validate_every: 250,
            validation_windows: 32,
            hold_out_every: 10,
            seed: 1,
            teacher: String::new(),
            teacher_guidance: 2.5,
        }
    }
}

impl TrainConfig {
    /// Reads a TOML config, naming the file and the bad field.
    pub fn from_toml_file(path: &Path) -> Result<TrainConfig, DiffusionError> {
        let text = std::fs::read_to_string(path).map_err(|e| DiffusionError::Config {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        let file = path.display().to_string();
        let config = TrainConfig::from_toml_str(&text).map_err(|e| e.in_file(&file))?;
        config.check().map_err(|e| e.in_file(&file))?;
        Ok(config)
    }

    /// Parses a config's TOML text; a key that is no field of the config is an error that
    /// names it and the known keys.
    pub fn from_toml_str(text: &str) -> Result<TrainConfig, DiffusionError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| setting_error(e.to_string()))?;
        let known = toml::Table::try_from(TrainConfig::default())
            .map_err(|e| setting_error(e.to_string()))?;
        if let Some(key) = table.keys().find(|k| !known.contains_key(*k)) {
            let names: Vec<&str> = known.keys().map(String::as_str).collect();
            return Err(setting_error(format!(
                "unknown field `{key}`, expected one of {}",
                names.join(", ")
            )));
        }
        table.clone().try_into().map_err(|e: toml::de::Error| {
            // Beside a flattened struct, serde's error no longer names the key; the key whose
            // value alone fails is the one to name.
            let culprit = table.iter().find(|(key, value)| {
                let mut one = toml::Table::new();
                one.insert((*key).clone(), (*value).clone());
                one.try_into::<TrainConfig>().is_err()
            });
            setting_error(match culprit {
                Some((key, _)) => format!("field `{key}`: {e}"),
                None => e.to_string(),
            })
        })
    }

    /// Range checks beyond the types.
    pub fn check(&self) -> Result<(), DiffusionError> {
        if self.steps == 0 || self.batch == 0 || self.length == 0 {
            return Err(setting_error("steps, batch and length must be at least 1"));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(setting_error(format!(
                "learning_rate must be positive, not {}",
                self.learning_rate
            )));
        }
        if !(0.0..1.0).contains(&self.ema_decay) || !(0.0..1.0).contains(&self.act_dropout) {
            return Err(setting_error(
                "ema_decay and act_dropout must lie in [0, 1)",
            ));
        }
        let weights = [
            ("lambda_act", self.lambda_act),
            ("velocity_weight", self.velocity_weight),
            ("speed_weight", self.speed_weight),
        ];
        if let Some((name, w)) = weights.iter().find(|(_, w)| !(*w >= 0.0 && w.is_finite())) {
            return Err(setting_error(format!(
                "{name} must be zero or positive, not {w}"
            )));
        }
        if self.validate_every == 0 || self.hold_out_every < 2 {
            return Err(setting_error(
                "validate_every must be at least 1 and hold_out_every at least 2",
            ));
        }
        if self.is_distillation() {
            if !(self.teacher_guidance >= 1.0 && self.teacher_guidance.is_finite()) {
                return Err(setting_error(format!(
                    "teacher_guidance must be at least 1, not {}",
                    self.teacher_guidance
                )));
            }
            if self.network.conditioning == Conditioning::None {
                return Err(setting_error(
                    "a model without act conditioning has no guidance to distil",
                ));
            }
        }
        Ok(())
    }

    /// Whether this run distils a guided teacher (`teacher` names its file).
    pub fn is_distillation(&self) -> bool {
        !self.teacher.is_empty()
    }

    /// The network shape this config gives on a corpus.
    pub fn denoiser(&self, corpus: &PackedCorpus) -> DenoiserConfig {
        let r = &corpus.representation;
        DenoiserConfig {
            gesture_dim: r.gesture_dim(),
            audio_dim: r.audio_dim(),
            text_dim: r.text_dim(),
            acts: ACTS,
            network: self.network.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A denoiser of 4 gesture, 3 audio and 2 text columns with the default network.
    fn small_config() -> DenoiserConfig {
        DenoiserConfig {
            gesture_dim: 4,
            audio_dim: 3,
            text_dim: 2,
            acts: 8,
            network: NetworkShape::default(),
        }
    }

    #[test]
    fn a_speech_window_beyond_ten_seconds_is_refused() {
        let mut config = small_config();
        config.network.speech_window = 300;
        assert!(config.validate().is_ok());
        config.network.speech_window = 301;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("speech_window is 301"), "{err}");
    }

    #[test]
    fn prominence_phase_needs_the_packed_audio_layout_and_widens_the_condition() {
        let mut config = small_config();
        config.network.prominence_phase = true;
        let err = config.validate().unwrap_err().to_string();
        assert!(
            err.contains("prominence_phase") && err.contains("3 columns"),
            "{err}"
        );
        config.audio_dim = crate::corpus::pack::ENERGY_COLUMN + 4;
        assert!(config.validate().is_ok());
        assert_eq!(config.condition_dim(), config.audio_dim + 2 + 4);
        let parsed = TrainConfig::from_toml_str("prominence_phase = true").unwrap();
        assert!(parsed.network.prominence_phase);
    }

    #[test]
    fn a_negative_or_missing_loss_weight_is_refused_by_name() {
        let config = TrainConfig::from_toml_str("speed_weight = 0.5").unwrap();
        assert_eq!(config.speed_weight, 0.5);
        assert!(config.check().is_ok());
        let negative = TrainConfig::from_toml_str("speed_weight = -1.0").unwrap();
        let err = negative.check().unwrap_err().to_string();
        assert!(
            err.contains("speed_weight must be zero or positive, not -1"),
            "{err}"
        );
        let nan = TrainConfig {
            velocity_weight: f32::NAN,
            ..TrainConfig::default()
        };
        assert!(
            nan.check()
                .unwrap_err()
                .to_string()
                .contains("velocity_weight")
        );
    }

    #[test]
    fn training_configs_keep_their_flat_keys_and_refuse_unknown_ones() {
        // The shipped config names the network's shape at the top level, as before the shape
        // became a struct of its own.
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/config/rapid_motion.toml");
        let shipped = TrainConfig::from_toml_file(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let d_model: usize = text
            .lines()
            .find_map(|l| l.strip_prefix("d_model = "))
            .and_then(|v| v.trim().parse().ok())
            .expect("the shipped config sets d_model");
        assert_eq!(shipped.network.d_model, d_model);
        let config = TrainConfig::from_toml_str("layers = 2\nsteps = 5\n").unwrap();
        assert_eq!(config.network.layers, 2);
        assert_eq!(config.steps, 5);
        assert_eq!(config.network.heads, NetworkShape::default().heads);
        let err = TrainConfig::from_toml_str("layers = 2\nlayer_count = 3\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("unknown field `layer_count`") && err.contains("d_model"),
            "{err}"
        );
        let err = TrainConfig::from_toml_str("steps = 3\nheads = \"four\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("field `heads`"), "{err}");
        assert_eq!(shipped.step_draw, StepDraw::Uniform);
        let config = TrainConfig::from_toml_str("step_draw = \"edm\"\n").unwrap();
        assert_eq!(config.step_draw, StepDraw::Edm);
        let err = TrainConfig::from_toml_str("step_draw = \"lognormal\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("uniform") && err.contains("edm"), "{err}");
        // Written back, the keys stay flat, so a model file's training record reads as before.
        let table = toml::Table::try_from(&shipped).unwrap();
        assert!(table.contains_key("d_model") && !table.contains_key("network"));
        let json = serde_json::to_value(DenoiserConfig {
            gesture_dim: 3,
            audio_dim: 2,
            text_dim: 1,
            acts: ACTS,
            network: shipped.network.clone(),
        })
        .unwrap();
        assert_eq!(json["d_model"], d_model);
        assert!(json.get("network").is_none());
    }
}
