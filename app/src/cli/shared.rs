//! Flags and readers several commands share: the sampling knobs, the LLM server, the learner's
//! input, teaching plans and acts, and the training config with its command-line overrides.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use engine::acts::TeachingAct;
use engine::diffusion::{Conditioning, Prediction, SampleOptions, TrainConfig};
use engine::reasoning::{Constraint, LlmConfig, Plan};

/// Sampling knobs shared by `motion sample`, `motion eval`, `eval ablation`, `demo` and `play`.
#[derive(Debug, clap::Args)]
pub struct SampleArgs {
    /// DDIM steps.
    #[arg(long, default_value_t = SampleOptions::default().steps)]
    pub steps: usize,
    /// Exponent of the DDIM step spacing (1 = evenly spaced, above 1 = more steps near the
    /// clean end).
    #[arg(long, default_value_t = SampleOptions::default().spacing)]
    pub spacing: f32,
    /// DDIM's eta: 0 is the deterministic sampler, 1 draws fresh noise at every step as DDPM
    /// does.
    #[arg(long, default_value_t = SampleOptions::default().eta)]
    pub eta: f32,
    /// Classifier-free guidance scale on the act (1 = off).
    #[arg(long, default_value_t = SampleOptions::default().guidance)]
    pub guidance: f32,
    /// Guide only the slow part of the act's effect: the standard deviation (frames) of the
    /// Gaussian filter that keeps it, the frame-to-frame rest unguided (0 = guide it all).
    #[arg(long, default_value_t = SampleOptions::default().guidance_filter)]
    pub guidance_filter: f32,
    /// Clip-level act scale lambda_c (the shipped model was trained at 1).
    #[arg(long, default_value_t = SampleOptions::default().lambda_c.unwrap_or(1.0))]
    pub lambda_c: f32,
    /// Frame-level act scale lambda_f (the shipped model was trained at 1).
    #[arg(long, default_value_t = SampleOptions::default().lambda_f.unwrap_or(1.0))]
    pub lambda_f: f32,
    /// Noise seed.
    #[arg(long, default_value_t = SampleOptions::default().seed)]
    pub seed: u64,
    /// Frames cross-faded between windows.
    #[arg(long, default_value_t = SampleOptions::default().fade)]
    pub fade: usize,
    /// Frames over which the jump at the seed seam is eased out (0 = off).
    #[arg(long, default_value_t = SampleOptions::default().seam_blend)]
    pub seam_blend: usize,
    /// Temporal Gaussian smoothing of the output, standard deviation in frames (0 = off).
    #[arg(long, default_value_t = SampleOptions::default().smoothing)]
    pub smoothing: f32,
    /// Run the denoiser through burn on the model's device instead of the CPU sampling kernel.
    #[arg(long)]
    pub burn: bool,
}

impl SampleArgs {
    /// The knobs as command-line flags (for the commands a report prints to reproduce it).
    pub fn flags(&self) -> String {
        format!(
            " --steps {} --spacing {} --eta {} --guidance {} --guidance-filter {} --lambda-c {} \
             --lambda-f {} --seed {} --fade {} --seam-blend {} --smoothing {}{}",
            self.steps,
            self.spacing,
            self.eta,
            self.guidance,
            self.guidance_filter,
            self.lambda_c,
            self.lambda_f,
            self.seed,
            self.fade,
            self.seam_blend,
            self.smoothing,
            if self.burn { " --burn" } else { "" }
        )
    }

    /// The knobs as sampling options.
    pub fn options(&self) -> SampleOptions {
        SampleOptions {
            steps: self.steps,
            spacing: self.spacing,
            eta: self.eta,
            guidance: self.guidance,
            guidance_filter: self.guidance_filter,
            lambda_c: Some(self.lambda_c),
            lambda_f: Some(self.lambda_f),
            seed: self.seed,
            fade: self.fade,
            seam_blend: self.seam_blend,
            smoothing: self.smoothing,
            burn: self.burn,
        }
    }
}

/// Which LLM server to use, if any.
#[derive(Debug, clap::Args)]
pub struct ServerArgs {
    /// Base URL of an OpenAI-compatible server, http or https (for example
    /// http://127.0.0.1:8080/v1); default: $OPENAI_BASE_URL. Without either the template
    /// reasoner answers. The bearer token is $OPENAI_API_KEY (or $RGVLMD_LLM_KEY).
    #[arg(long)]
    pub llm: Option<String>,
    /// The LLM's model name on the server.
    #[arg(long = "llm-model", default_value = "default")]
    pub llm_model: String,
    /// Refused: `--model` named the LLM's model here before it became `--llm-model`; the
    /// error names the new flags.
    #[arg(long = "model", hide = true)]
    pub old_model: Option<String>,
    /// Time limit of one attempt, milliseconds (a small model on a CPU needs seconds).
    #[arg(long, default_value_t = LlmConfig::DEFAULT_TIMEOUT.as_millis() as u64)]
    pub timeout_ms: u64,
    /// Retries after a failed request (timeouts, HTTP errors).
    #[arg(long, default_value_t = 2)]
    pub retries: usize,
    /// How decoding is constrained: auto (the JSON schema in the first form the server
    /// takes), json-schema, json-object-schema (llama-cpp-python), ollama, json-object or none
    /// (the prompt alone).
    #[arg(long, default_value = "auto")]
    pub constrain: String,
    /// Do not send an invalid answer back for repair.
    #[arg(long)]
    pub no_repair: bool,
}

/// What the chain answers and how: the learner's words, hand-set stages, the reasoner and
/// the sampling knobs. Shared by `rgvlmd demo` and `rgvlmd play`.
#[derive(Debug, clap::Args)]
pub struct LearnerArgs {
    /// What the learner said (default: a sentence about a hard fraction question).
    #[arg(long, conflicts_with = "text_file")]
    pub text: Option<String>,
    /// A UTF-8 text file holding what the learner said.
    #[arg(long)]
    pub text_file: Option<PathBuf>,
    /// Force the teaching act (praise, hint, explain, checkin, slow_down, challenge, neutral,
    /// unclear) instead of the policy's choice.
    #[arg(long)]
    pub act: Option<String>,
    /// Valence in [-1, 1] instead of the text estimate (needs --arousal).
    #[arg(long, requires = "arousal", allow_hyphen_values = true)]
    pub valence: Option<f64>,
    /// Arousal in [0, 1] instead of the text estimate (needs --valence).
    #[arg(long, requires = "valence")]
    pub arousal: Option<f64>,
    /// A teaching plan (JSON, as `rgvlmd reason plan` or the studio writes it) to speak
    /// instead of the reasoner's; `"source": {"kind": "authored"}` allows long scripts.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    #[command(flatten)]
    pub recording: RecordingArgs,
    /// The lesson topic.
    #[arg(long, default_value = "fractions")]
    pub topic: String,
    /// Seed of the reasoner's wording.
    #[arg(long, default_value_t = 1)]
    pub reasoner_seed: u64,
    /// A RAPID-Motion model file to generate the gesture with (default: the embedded one).
    #[arg(long)]
    pub gesture_model: Option<PathBuf>,
    #[command(flatten)]
    pub knobs: SampleArgs,
    #[command(flatten)]
    pub server: ServerArgs,
}

/// A recorded voice to speak instead of the TTS, and its word alignment.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RecordingArgs {
    /// A recorded voice to speak instead of the TTS (WAV at any rate, mono or stereo,
    /// 8/16/24/32-bit PCM or 32-bit float): the gesture is made for it, and it is what the
    /// robot plays. Without --plan its words (from --words) are the plan.
    #[arg(long)]
    pub speech: Option<PathBuf>,
    /// The word alignment of --speech: a Praat TextGrid, Gentle JSON or `start end word`
    /// lines. Without one the gesture follows the audio alone.
    #[arg(long, requires = "speech")]
    pub words: Option<PathBuf>,
}

impl RecordingArgs {
    /// The recording, read and checked against its alignment; `None` without --speech.
    /// Warns on standard error when there is no alignment.
    pub fn read(&self) -> Result<Option<std::sync::Arc<engine::speech::Recording>>> {
        let Some(wav) = &self.speech else {
            return Ok(None);
        };
        let recording = engine::speech::read_recording(wav, self.words.as_deref())?;
        if recording.words.is_none() {
            eprintln!(
                "warning: {} has no word alignment (--words): the gesture follows the audio \
                 alone, without the words' meaning, in one act throughout",
                wav.display()
            );
        }
        Ok(Some(std::sync::Arc::new(recording)))
    }
}

/// A non-empty environment variable.
fn env_value(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|v| !v.trim().is_empty())
}

/// The LLM client settings of the flags and the environment every OpenAI-compatible tool
/// reads (`OPENAI_BASE_URL`, `OPENAI_API_KEY`), or `None` when no server is given.
pub fn llm_config(args: &ServerArgs) -> Result<Option<LlmConfig>> {
    if let Some(value) = &args.old_model {
        bail!(
            "--model {value:?}: --model named the LLM's model on this command and is now \
             --llm-model; a gesture model file is --gesture-model"
        );
    }
    let Some(url) = args.llm.clone().or_else(|| env_value("OPENAI_BASE_URL")) else {
        return Ok(None);
    };
    if !(url.starts_with("http://") || url.starts_with("https://")) {
        bail!("LLM server URL {url:?} must start with http:// or https://");
    }
    let mut config = LlmConfig::new(&url);
    config.model = args.llm_model.clone();
    config.timeout = Duration::from_millis(args.timeout_ms);
    config.retries = args.retries;
    config.api_key = env_value("RGVLMD_LLM_KEY").or_else(|| env_value("OPENAI_API_KEY"));
    // The certificate bundle every OpenSSL-style client honours, for a private https server.
    if let Some(file) = env_value("SSL_CERT_FILE") {
        let pem = std::fs::read(&file)
            .with_context(|| format!("cannot read the certificates in SSL_CERT_FILE ({file})"))?;
        config.trust_pem(&pem, &file)?;
    }
    config.constraint = Constraint::parse(&args.constrain).with_context(|| {
        format!(
            "unknown --constrain {:?}; expected auto, json-schema, json-object-schema, ollama, json-object or none",
            args.constrain
        )
    })?;
    config.repair = !args.no_repair;
    Ok(Some(config))
}

/// Reads a teaching plan file (JSON, as `rgvlmd reason plan` or the studio writes it) and
/// checks its rules, the file named in every error.
pub fn read_plan(path: &Path) -> Result<Plan> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(Plan::from_json(&text, &path.display().to_string())?)
}

/// A teaching act by name, the error listing every act.
pub fn parse_act(name: &str) -> Result<TeachingAct> {
    TeachingAct::parse(name).with_context(|| {
        format!(
            "unknown teaching act {name:?}; expected one of {}",
            TeachingAct::ALL.map(|a| a.name()).join(", ")
        )
    })
}

/// The training config of a file (or the defaults) with the command line's overrides
/// (`motion train`, `eval ablation`).
pub fn train_config(
    config: Option<&Path>,
    steps: Option<usize>,
    seed: Option<u64>,
    conditioning: Option<&str>,
    prediction: Option<&str>,
) -> Result<TrainConfig> {
    let mut cfg = match config {
        Some(path) => TrainConfig::from_toml_file(path)?,
        None => TrainConfig::default(),
    };
    if let Some(s) = steps {
        cfg.steps = s;
    }
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(c) = conditioning {
        cfg.network.conditioning = Conditioning::parse(c)
            .with_context(|| format!("--conditioning {c:?}: expected none, film or additive"))?;
    }
    if let Some(p) = prediction {
        cfg.network.prediction = Prediction::parse(p)
            .with_context(|| format!("--prediction {p:?}: expected epsilon, x0, v or x0_skip"))?;
    }
    cfg.check().map_err(anyhow::Error::msg)?;
    Ok(cfg)
}
