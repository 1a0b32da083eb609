//! The motion models the studio generates with: the shipped ones (the default and the
//! conditioning ablation's FiLM and `none` variants, all embedded) and model files opened or
//! dropped on the window. A file is checked when it is opened (a RAPID-Motion model of this
//! pipeline's speech and act columns), so choosing it later does not fail.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use engine::diffusion::{Conditioning, RapidMotion, SHIPPED_MODELS, default_device};

/// A model the studio can generate with.
#[derive(Clone)]
pub struct ModelEntry {
    /// The name in the model menu.
    pub name: String,
    /// The file it came from (None: embedded).
    pub path: Option<PathBuf>,
    /// How the model takes the teaching act.
    pub conditioning: Conditioning,
    /// The guidance distilled into the model (one call per step; the guidance knob has no
    /// effect), if it is a distilled student.
    pub distilled_guidance: Option<f32>,
    /// What the panel shows about it: conditioning, network, training and corpus.
    pub description: Vec<String>,
    bytes: Arc<Vec<u8>>,
}

impl std::fmt::Debug for ModelEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelEntry")
            .field("name", &self.name)
            .field("path", &self.path)
            .field("conditioning", &self.conditioning)
            .field("bytes", &self.bytes.len())
            .finish()
    }
}

impl ModelEntry {
    /// The shipped models, the default first.
    pub fn shipped() -> Vec<ModelEntry> {
        SHIPPED_MODELS
            .iter()
            .filter_map(|(name, bytes)| {
                ModelEntry::from_bytes(name.to_string(), None, bytes.to_vec()).ok()
            })
            .collect()
    }

    /// Reads and checks a model file.
    pub fn open(path: &Path) -> Result<ModelEntry, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        ModelEntry::from_bytes(name, Some(path.to_path_buf()), bytes)
    }

    fn from_bytes(
        name: String,
        path: Option<PathBuf>,
        bytes: Vec<u8>,
    ) -> Result<ModelEntry, String> {
        let source = path
            .as_ref()
            .map_or_else(|| name.clone(), |p| p.display().to_string());
        let model = RapidMotion::from_bytes(bytes.clone(), &source, &default_device())
            .map_err(|e| e.to_string())?;
        let vectors = engine::speech::WordVectors::embedded();
        if let Some(difference) =
            engine::corpus::pipeline_difference(&model.meta.representation, &vectors)
        {
            return Err(format!(
                "{source}: a model of another corpus representation: {difference}"
            ));
        }
        Ok(ModelEntry {
            name,
            path,
            conditioning: model.meta.config.network.conditioning,
            distilled_guidance: model
                .meta
                .training
                .is_distillation()
                .then_some(model.meta.training.teacher_guidance),
            description: describe(&model),
            bytes: Arc::new(bytes),
        })
    }

    /// The model, built from its bytes (checked when the entry was made).
    pub fn load(&self) -> Result<RapidMotion, String> {
        RapidMotion::from_bytes(self.bytes.to_vec(), &self.name, &default_device())
            .map_err(|e| e.to_string())
    }

    /// The labels of the model's two act scales (clip-level, frame-level), or None for a
    /// model that takes no act.
    pub fn scale_labels(&self) -> Option<[&'static str; 2]> {
        match self.conditioning {
            Conditioning::Additive => Some(["lambda_c (clip act)", "lambda_f (frame act)"]),
            Conditioning::Film => Some([
                "FiLM scale, clip act (gamma, beta)",
                "FiLM scale, frame act (gamma, beta)",
            ]),
            Conditioning::None => None,
        }
    }

    /// Whether two entries hold the same model file bytes.
    pub fn same_model(&self, other: &ModelEntry) -> bool {
        Arc::ptr_eq(&self.bytes, &other.bytes) || self.bytes == other.bytes
    }
}

/// The lines the model panel shows.
fn describe(model: &RapidMotion) -> Vec<String> {
    let m = &model.meta;
    let n = &m.config.network;
    let t = &m.training;
    let r = &m.representation;
    let how = match n.conditioning {
        Conditioning::Additive => "additive: h + lambda_c e_c + lambda_f e_t",
        Conditioning::Film => "FiLM: h (1 + gamma) + beta, gamma and beta from the acts",
        Conditioning::None => "none: the act is not an input",
    };
    let blocks = |b: &[(String, usize)]| {
        b.iter()
            .map(|(name, width)| format!("{name} {width}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut lines = vec![
        format!("conditioning: {how}"),
        format!(
            "network: width {}, {} heads, {} layers, {} parameters, {} prediction",
            n.d_model,
            n.heads,
            n.layers,
            model.parameters(),
            format!("{:?}", n.prediction).to_lowercase()
        ),
        format!(
            "trained: {} steps of {} windows ({}+{} frames), seed {}, lambda_c {} lambda_f {}",
            t.steps, t.batch, m.seed_frames, m.length, t.seed, m.lambda_c, m.lambda_f
        ),
        format!(
            "corpus: {} joints at {} fps; audio [{}]; text [{}]",
            r.joints.len(),
            r.fps,
            blocks(&r.audio),
            blocks(&r.text)
        ),
    ];
    if t.is_distillation() {
        lines.push(format!(
            "guidance distilled: learned from a teacher guided at {}, one network call per step",
            t.teacher_guidance
        ));
    }
    lines
}
