//! RAPID-Motion (paper 3.4): the teaching-act-conditioned diffusion model. The noise schedule,
//! the DDIM update and the cross-attention window are framework-independent; the denoiser and
//! its training run on burn (the `flex` CPU backend by default, `cuda` or `wgpu` with the
//! engine features of those names). Sampling runs the same weights through a CPU kernel
//! (`fast`), or through burn on the model's device when asked (`SampleOptions::burn`).

pub mod backprop;
pub mod config;
pub(crate) mod distill;
pub mod fast;
pub mod file;
pub(crate) mod input;
pub mod kernel_train;
pub mod model;
pub mod run;
pub mod sample;
pub mod schedule;
pub mod simd;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod train;
pub mod window;

pub use config::{ActHead, Conditioning, DenoiserConfig, NetworkShape, TrainConfig};
pub use file::{ModelMeta, RapidMotion, SHIPPED_MODELS};
pub use model::Denoiser;
pub use run::train;
pub use sample::{Conditions, SampleOptions};
pub use schedule::{NoiseSchedule, Prediction, StepDraw};
pub use train::{CurvePoint, RunControl, TrainOutcome, TrainPath, TrainProgress, snapshot_path};
pub use window::cross_attention_mask;

/// Why a model could not be trained, loaded or sampled.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// A bad training config.
    #[error("{file}: {message}")]
    Config {
        /// The file (or "training config").
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A model or checkpoint file that cannot be read or written.
    #[error("{file}: {message}")]
    Checkpoint {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A checkpoint made for another network, mode or representation.
    #[error("{file}: does not match: {message}")]
    Mismatch {
        /// The file.
        file: String,
        /// The first difference.
        message: String,
    },
    /// Conditioning or seed of the wrong size.
    #[error("{0}")]
    Input(String),
    /// The corpus.
    #[error(transparent)]
    Corpus(#[from] crate::corpus::CorpusError),
}

impl DiffusionError {
    /// The same error said of `file` (a config, model or checkpoint file, or what a value
    /// came from), for an error found before the file was known.
    pub fn in_file(self, file: impl Into<String>) -> DiffusionError {
        let file = file.into();
        match self {
            DiffusionError::Config { message, .. } => DiffusionError::Config { file, message },
            DiffusionError::Checkpoint { message, .. } => {
                DiffusionError::Checkpoint { file, message }
            }
            DiffusionError::Mismatch { message, .. } => DiffusionError::Mismatch { file, message },
            other => other,
        }
    }
}

/// A setting that cannot work, found before the file it came from is known.
pub(crate) fn setting_error(message: impl Into<String>) -> DiffusionError {
    DiffusionError::Config {
        file: "training config".into(),
        message: message.into(),
    }
}

/// The training path for a device: the CPU kernel on burn's `flex` CPU device, burn's
/// autodiff on any other (a GPU).
pub fn train_path_for(device: &burn::tensor::Device) -> TrainPath {
    if *device == burn::tensor::Device::flex() {
        TrainPath::Kernel
    } else {
        TrainPath::Burn
    }
}

/// The compute device: burn's `flex` CPU backend unless a GPU feature is built in and
/// `BURN_DEVICE` or the default order picks it.
pub fn default_device() -> burn::tensor::Device {
    burn::tensor::Device::default()
}
