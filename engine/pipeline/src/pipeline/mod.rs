//! The whole chain of the paper (section 3.1): a learner's sentence to affect, teaching act,
//! plan, speech, speech features, motion, BVH clip and NAO trajectory, in one [`Session`] that
//! recomputes only what a change touches. The studio and `rgvlmd demo` are thin shells over it.
//!
//! Every stage can be overridden: valence and arousal from sliders replace the estimate, an
//! act chosen by hand replaces the policy's, an edited plan (another act on a segment, other
//! words) replaces the reasoner's. Speech and speech features are cached by their text, so
//! editing a segment's act re-uses the synthesised voice, and a new lambda only resamples the
//! motion.
//!
//! The affect comes from the session's [`AffectEstimator`]: the word-vector estimate
//! ([`TextAffect`]) unless [`Session::set_affect_estimator`] sets another, such as the trained
//! experts and gate of [`engine_perception::affect::Estimator`] reading the features given with
//! [`Session::set_affect_features`].

pub mod bundle;
pub mod lesson;
pub mod settings;
pub mod text_affect;

use std::collections::HashMap;
use std::fmt;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use engine_core::acts::TeachingAct;
use engine_core::motion::{Clip, MotionError, detect_family};
use engine_core::speech::{Recording, SpeechError, Tts, Utterance};
use engine_model::diffusion::{Conditions, DiffusionError, RapidMotion, SampleOptions};
use engine_perception::affect::{AffectError, AffectEstimator, AffectInput, ModalityFeatures};
use engine_perception::policy::{AffectSample, Decision, Policy, PolicyError, Thresholds};
use engine_perception::reasoning::{
    LlmConfig, LlmReasoner, Plan, Reasoner, ReasoningError, Request, TemplateReasoner,
};
use engine_robot::robot::{
    LimitEnforcer, Nao, NaoTrajectory, RetargetConfig, Retargeted, Retargeter, RobotError,
    check_continuation,
};

pub use bundle::{
    BUNDLE_FORMATS, BundleError, BundleFileError, BundleParts, RobotParts, write_bundle,
};
pub use settings::SessionSettings;
pub use text_affect::{
    TextAffect, TextAffectError, TextAffectSettings, TextAnalysis, TextEstimate, WordAffect,
    WordSource,
};

/// The sentence the demo, `play` and the studio answer when no learner text is given.
pub const DEFAULT_LEARNER_TEXT: &str =
    "I think I finally get it, but that last fraction question was really hard.";

/// Most characters of the learner's text handed to the reasoner (the end of it: the latest
/// words). The affect estimate reads the whole text.
pub const REASONER_TEXT_LIMIT: usize = 1_000;

/// A stage of the chain, in data-flow order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Valence and arousal of the learner's words.
    Affect,
    /// The teaching act.
    Policy,
    /// The teaching plan.
    Reasoning,
    /// The spoken utterance.
    Speech,
    /// Speech features and the act schedule.
    Features,
    /// RAPID-Motion sampling and decoding to a clip.
    Motion,
    /// Retargeting to NAO within its limits.
    Retarget,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 7] = [
        Stage::Affect,
        Stage::Policy,
        Stage::Reasoning,
        Stage::Speech,
        Stage::Features,
        Stage::Motion,
        Stage::Retarget,
    ];

    /// The stage's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Affect => "affect",
            Stage::Policy => "policy",
            Stage::Reasoning => "reasoning",
            Stage::Speech => "speech",
            Stage::Features => "features",
            Stage::Motion => "motion",
            Stage::Retarget => "retarget",
        }
    }
}

/// A stage that failed, and the error of the module that failed it.
///
/// It reads `<stage> stage: <cause>`. The cause's text is part of this error's, so
/// [`std::error::Error::source`] continues with the cause's own source (an `{:#}` or anyhow
/// chain then names every error once); the cause itself, typed, is [`PipelineError::cause`].
#[derive(Debug)]
pub struct PipelineError {
    /// The stage.
    pub stage: Stage,
    /// What went wrong, as the failing module reported it.
    pub cause: StageError,
}

impl fmt::Display for PipelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} stage: {}", self.stage.name(), self.cause)
    }
}

impl std::error::Error for PipelineError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.cause.source()
    }
}

/// Why a stage failed: a module's error, or a result missing from the stage before.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The affect estimator refused the learner's input (features of the wrong size).
    #[error(transparent)]
    Affect(#[from] AffectError),
    /// Affect or policy input out of range, or policy thresholds that do not hold together.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A plan that breaks a rule.
    #[error(transparent)]
    Reasoning(#[from] ReasoningError),
    /// Speech synthesis or alignment.
    #[error(transparent)]
    Speech(#[from] SpeechError),
    /// The motion model: loading, conditioning, sampling or decoding.
    #[error(transparent)]
    Diffusion(#[from] DiffusionError),
    /// A clip or skeleton (the model's skeleton's family, assembling streamed pieces).
    #[error(transparent)]
    Motion(#[from] MotionError),
    /// The robot: its model, retargeting or its limits.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// A streamed window that fails the safety check from the posture before it.
    #[error("unsafe motion: {0}")]
    UnsafeMotion(String),
    /// A stage ran before the stage whose output it needs had produced it.
    #[error("an earlier stage left no result")]
    MissingInput,
    /// Every stage had run, yet a result is missing.
    #[error("a stage left no result")]
    MissingResult,
    /// Nothing was out of date, yet there were no results.
    #[error("no results")]
    NoResults,
    /// The retargeter could not be kept for the model's skeleton.
    #[error("no retargeter for the model's skeleton")]
    NoRetargeter,
}

/// The error of a `stage` that failed with `cause`, for `map_err`.
fn failed<E: Into<StageError>>(stage: Stage) -> impl Fn(E) -> PipelineError {
    move |cause| PipelineError {
        stage,
        cause: cause.into(),
    }
}

/// Which reasoner writes the plans.
#[derive(Debug, Clone, PartialEq)]
pub enum ReasonerChoice {
    /// The embedded template reasoner.
    Template,
    /// An OpenAI-compatible server (with the template reasoner as its fallback).
    Llm(LlmConfig),
}

/// What the stages run on. Every field has an embedded default.
#[derive(Debug, Clone)]
pub struct SessionConfig {
    /// Policy thresholds.
    pub thresholds: Thresholds,
    /// The lesson topic the reasoner writes for.
    pub topic: String,
    /// The reasoner.
    pub reasoner: ReasonerChoice,
    /// Seed of the reasoner's choices.
    pub reasoner_seed: u64,
    /// The TTS.
    pub tts: Tts,
    /// Sampling knobs (steps, guidance, lambda_c, lambda_f, seed...).
    pub sample: SampleOptions,
    /// Retargeting settings.
    pub retarget: RetargetConfig,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            thresholds: Thresholds::default(),
            topic: "fractions".into(),
            reasoner: ReasonerChoice::Template,
            reasoner_seed: 1,
            tts: Tts::default(),
            sample: SampleOptions::default(),
            retarget: RetargetConfig::default(),
        }
    }
}

/// Hand-set values that replace a stage's output.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Valence, arousal (and confidence) instead of the estimator's.
    pub affect: Option<AffectSample>,
    /// The teaching act instead of the policy's.
    pub act: Option<TeachingAct>,
    /// A plan instead of the reasoner's (an edited schedule is an edited plan).
    pub plan: Option<Plan>,
    /// A recorded voice instead of the TTS: its words (when aligned) are the plan's speech,
    /// and it is what the robot plays.
    pub recording: Option<Arc<Recording>>,
    /// The act every frame of the motion (and the clip) is conditioned on, whatever the plan
    /// schedules: a probe of the act signal apart from the plan (`motion sample --act`).
    pub conditioning_act: Option<TeachingAct>,
}

/// Everything one run produced, stage by stage.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The text estimate, for the report (present also when the affect was overridden or came
    /// from another estimator).
    pub text_affect: TextEstimate,
    /// The affect the policy saw: the session's estimator's, or the override.
    pub affect: AffectSample,
    /// Whether `affect` came from an override.
    pub affect_overridden: bool,
    /// The name of the session's affect estimator ([`AffectEstimator::name`]).
    pub affect_estimator: String,
    /// The policy's decision (its rule reads "chosen by hand" for an overridden act).
    pub decision: Decision,
    /// The teaching plan.
    pub plan: Plan,
    /// The synthesised speech.
    pub utterance: Utterance,
    /// The diffusion conditions.
    pub conditions: Conditions,
    /// Normalised generated motion (`frames x gesture_dim`).
    pub motion: Vec<f32>,
    /// The gesture on the model's skeleton.
    pub clip: Clip,
    /// The NAO trajectory and limit report.
    pub retargeted: Retargeted,
}

/// The last time of each stage that ran, and which stages ran on the last call.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunLog {
    /// Stages the last `run` recomputed, in order (cache hits are in `cached` instead).
    pub ran: Vec<Stage>,
    /// Stages served from a cache on the last `run` (speech and features).
    pub cached: Vec<Stage>,
    /// Wall time of each stage when it last ran.
    pub timings: Vec<(Stage, Duration)>,
}

impl RunLog {
    /// The last time of a stage.
    pub fn time(&self, stage: Stage) -> Option<Duration> {
        self.timings.iter().find(|t| t.0 == stage).map(|t| t.1)
    }

    fn record(&mut self, stage: Stage, took: Duration) {
        self.ran.push(stage);
        match self.timings.iter_mut().find(|t| t.0 == stage) {
            Some(t) => t.1 = took,
            None => self.timings.push((stage, took)),
        }
        self.timings.sort_by_key(|t| t.0);
    }
}

/// A piece of the NAO trajectory handed over while the utterance is still being generated
/// ([`Session::run_streaming`]): frames `first_frame..first_frame + angles.len()` of the
/// motion, safe to execute right after the piece before it.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamedWindow {
    /// 0 for the first piece.
    pub index: usize,
    /// The motion frame of the first posture.
    pub first_frame: usize,
    /// Seconds between frames.
    pub frame_time: f64,
    /// Safe postures, one per frame, in [`engine_robot::robot::UPPER_BODY`] order.
    pub angles: Vec<[f64; 14]>,
    /// When the piece was ready, from the start of the run.
    pub ready_after: Duration,
}

impl StreamedWindow {
    /// Key times of the piece as one `angleInterpolation` call made when the frame before it
    /// is reached: frame `first_frame + k` at `(k + 1) * frame_time`.
    pub fn call_times(&self) -> Vec<f64> {
        (0..self.angles.len())
            .map(|k| (k + 1) as f64 * self.frame_time)
            .collect()
    }

    /// The piece as a trajectory for the safety check and the exports.
    pub fn trajectory(&self, speed_fraction: f64) -> Result<NaoTrajectory, PipelineError> {
        NaoTrajectory::new(self.call_times(), self.angles.clone(), speed_fraction)
            .map_err(failed(Stage::Retarget))
    }
}

/// Partial results: each stage's output once computed.
#[derive(Debug, Clone, Default)]
struct Partial {
    text_affect: Option<TextEstimate>,
    affect: Option<(AffectSample, bool)>,
    decision: Option<Decision>,
    plan: Option<Plan>,
    utterance: Option<Utterance>,
    conditions: Option<Conditions>,
    motion: Option<(Vec<f32>, Clip)>,
    retargeted: Option<Retargeted>,
}

/// Motion of another model or other settings for the same turn ([`Session::variant`]).
#[derive(Debug, Clone)]
pub struct Variant {
    /// Generated gesture rows (normalised).
    pub motion: Vec<f32>,
    /// The motion as a clip on the model's skeleton.
    pub clip: Clip,
    /// The clip on NAO within its limits.
    pub retargeted: Retargeted,
}

/// A tutoring session: the models, the learner's current sentence, overrides and caches.
pub struct Session {
    config: SessionConfig,
    /// The text model: the word vectors of the speech features and the text report.
    text_affect: TextAffect,
    /// What turns the learner's input into the affect (the text model unless set).
    affect_estimator: Box<dyn AffectEstimator>,
    /// Per-modality features of the current sentence, for a trained estimator.
    affect_features: Option<ModalityFeatures>,
    model: RapidMotion,
    /// Which gesture model that is, for reports.
    model_name: String,
    nao: Nao,
    retargeter: Option<Retargeter>,
    /// The policy's smoothing state before the current sentence.
    history: Policy,
    learner_text: String,
    overrides: Overrides,
    /// The first stage whose output is out of date.
    dirty: Option<Stage>,
    partial: Partial,
    speech_cache: HashMap<(String, String), Utterance>,
    feature_cache: HashMap<String, Conditions>,
    log: RunLog,
}

/// What a session calls the gesture model it starts with.
pub const EMBEDDED_MODEL_NAME: &str = "the embedded default";

/// Cache entries kept per kind before the oldest are dropped.
const CACHE_LIMIT: usize = 64;

impl Session {
    /// A session on the embedded defaults: the text affect model, the default RAPID-Motion
    /// model and the embedded NAO.
    pub fn embedded(config: SessionConfig) -> Result<Session, PipelineError> {
        let device = engine_model::diffusion::default_device();
        let model = RapidMotion::default_model(&device).map_err(failed(Stage::Motion))?;
        let nao = Nao::embedded().map_err(failed(Stage::Retarget))?;
        Ok(Session::new(config, TextAffect::embedded(), model, nao))
    }

    /// A session on the given models.
    pub fn new(
        config: SessionConfig,
        text_affect: TextAffect,
        model: RapidMotion,
        nao: Nao,
    ) -> Session {
        let history = Policy::new(config.thresholds.clone());
        // A clearance out of range keeps the robot's own; the retargeter refuses that config
        // with the reason when it is built.
        let mut nao = nao;
        let _ = nao.set_clearance(config.retarget.clearance);
        Session {
            config,
            affect_estimator: Box::new(text_affect.clone()),
            affect_features: None,
            text_affect,
            model,
            model_name: EMBEDDED_MODEL_NAME.to_string(),
            nao,
            retargeter: None,
            history,
            learner_text: String::new(),
            overrides: Overrides::default(),
            dirty: Some(Stage::Affect),
            partial: Partial::default(),
            speech_cache: HashMap::new(),
            feature_cache: HashMap::new(),
            log: RunLog::default(),
        }
    }

    fn invalidate(&mut self, from: Stage) {
        self.dirty = Some(self.dirty.map_or(from, |d| d.min(from)));
    }

    /// The settings in use.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// The overrides in use.
    pub fn overrides(&self) -> &Overrides {
        &self.overrides
    }

    /// The motion model.
    pub fn model(&self) -> &RapidMotion {
        &self.model
    }

    /// Which gesture model generates: the name [`Session::set_model`] was given, or
    /// [`EMBEDDED_MODEL_NAME`].
    pub fn model_name(&self) -> &str {
        &self.model_name
    }

    /// The robot.
    pub fn nao(&self) -> &Nao {
        &self.nao
    }

    /// The learner's current sentence.
    pub fn learner_text(&self) -> &str {
        &self.learner_text
    }

    /// What the last runs did and how long each stage took.
    pub fn log(&self) -> &RunLog {
        &self.log
    }

    /// Sets the learner's sentence (affect and everything after it).
    pub fn set_learner_text(&mut self, text: &str) {
        if text != self.learner_text {
            self.learner_text = text.to_string();
            self.invalidate(Stage::Affect);
        }
    }

    /// Estimates the affect with `estimator` from now on; `None` goes back to the text
    /// estimate. An affect override still replaces whatever it estimates.
    pub fn set_affect_estimator(&mut self, estimator: Option<Box<dyn AffectEstimator>>) {
        self.affect_estimator = estimator.unwrap_or_else(|| Box::new(self.text_affect.clone()));
        self.invalidate(Stage::Affect);
    }

    /// The affect estimator in use.
    pub fn affect_estimator(&self) -> &dyn AffectEstimator {
        self.affect_estimator.as_ref()
    }

    /// Sets (or clears) the per-modality features of the current sentence, for an estimator
    /// that reads them; [`Session::commit_turn`] clears them with the sentence.
    pub fn set_affect_features(&mut self, features: Option<ModalityFeatures>) {
        if features != self.affect_features {
            self.affect_features = features;
            self.invalidate(Stage::Affect);
        }
    }

    /// The per-modality features of the current sentence.
    pub fn affect_features(&self) -> Option<&ModalityFeatures> {
        self.affect_features.as_ref()
    }

    /// Replaces (or, with `None`, stops replacing) the affect estimate.
    pub fn set_affect(&mut self, affect: Option<AffectSample>) {
        if affect != self.overrides.affect {
            self.overrides.affect = affect;
            self.invalidate(Stage::Affect);
        }
    }

    /// Forces (or, with `None`, releases) the teaching act.
    pub fn set_act(&mut self, act: Option<TeachingAct>) {
        if act != self.overrides.act {
            self.overrides.act = act;
            self.invalidate(Stage::Policy);
        }
    }

    /// Conditions the whole motion on one act, whatever the plan schedules (or, with `None`,
    /// on the plan's schedule again).
    pub fn set_conditioning_act(&mut self, act: Option<TeachingAct>) {
        if act != self.overrides.conditioning_act {
            self.overrides.conditioning_act = act;
            self.invalidate(Stage::Features);
        }
    }

    /// Replaces (or releases) the plan; it must pass validation.
    pub fn set_plan(&mut self, plan: Option<Plan>) -> Result<(), PipelineError> {
        if let Some(p) = &plan {
            p.validate().map_err(failed(Stage::Reasoning))?;
        }
        if plan != self.overrides.plan {
            self.overrides.plan = plan;
            self.invalidate(Stage::Reasoning);
        }
        Ok(())
    }

    /// Speaks with a recorded voice instead of the TTS (or, with `None`, with the TTS again).
    /// Without a plan of its own, the plan is the recording's aligned words, all in the
    /// policy's act; with one, the plan's words must be the recording's.
    pub fn set_recording(&mut self, recording: Option<Arc<Recording>>) {
        if recording != self.overrides.recording {
            self.overrides.recording = recording;
            self.invalidate(Stage::Reasoning);
        }
    }

    /// Sets the policy thresholds (policy and everything after it).
    pub fn set_thresholds(&mut self, thresholds: Thresholds) -> Result<(), PipelineError> {
        thresholds
            .validate("the thresholds")
            .map_err(failed(Stage::Policy))?;
        if thresholds != self.config.thresholds {
            self.history.thresholds = thresholds.clone();
            self.config.thresholds = thresholds;
            self.invalidate(Stage::Policy);
        }
        Ok(())
    }

    /// Sets the sampling knobs (motion and retargeting only).
    pub fn set_sample_options(&mut self, options: SampleOptions) {
        if options != self.config.sample {
            self.config.sample = options;
            self.invalidate(Stage::Motion);
        }
    }

    /// Sets the retargeting settings (retargeting only); they must pass validation.
    pub fn set_retarget_config(&mut self, config: RetargetConfig) -> Result<(), PipelineError> {
        config.validate().map_err(failed(Stage::Retarget))?;
        if config != self.config.retarget {
            self.nao
                .set_clearance(config.clearance)
                .map_err(failed(Stage::Retarget))?;
            self.config.retarget = config;
            self.retargeter = None;
            self.invalidate(Stage::Retarget);
        }
        Ok(())
    }

    /// Retargets to another robot from now on (retargeting only), keeping the configured
    /// clearance.
    pub fn set_nao(&mut self, nao: Nao) {
        self.nao = nao;
        // The config was validated when it was set, so its clearance is in range.
        let _ = self.nao.set_clearance(self.config.retarget.clearance);
        self.retargeter = None;
        self.invalidate(Stage::Retarget);
    }

    /// Generates with `model` from now on (`name` for messages). A model whose speech or act
    /// columns are not the ones this pipeline makes is refused with the first difference, and
    /// the session keeps its model.
    pub fn set_model(&mut self, model: RapidMotion, name: &str) -> Result<(), PipelineError> {
        if let Some(difference) = engine_model::corpus::pipeline_difference(
            &model.meta.representation,
            self.text_affect.vectors(),
        ) {
            return Err(failed(Stage::Motion)(DiffusionError::Mismatch {
                file: name.to_string(),
                message: difference,
            }));
        }
        let same_skeleton = model.meta.skeleton_bvh == self.model.meta.skeleton_bvh;
        let same_fps = model.meta.representation.fps == self.model.meta.representation.fps;
        self.model = model;
        self.model_name = name.to_string();
        if !same_skeleton {
            self.retargeter = None;
        }
        if !same_fps {
            self.feature_cache.clear();
            self.invalidate(Stage::Features);
        }
        self.invalidate(Stage::Motion);
        Ok(())
    }

    /// The motion `model` makes with `options` for the turn of the last run (its plan, speech
    /// and the options' noise seed), retargeted through this session's safety layer; the
    /// session's own results stay as they are. For comparing models or settings on equal
    /// input. Fails with [`StageError::MissingInput`] before a run.
    pub fn variant(
        &mut self,
        model: Option<&RapidMotion>,
        options: &SampleOptions,
    ) -> Result<Variant, PipelineError> {
        let model = model.unwrap_or(&self.model);
        let plan = self
            .partial
            .plan
            .as_ref()
            .ok_or_else(missing(Stage::Motion))?;
        let utterance = self
            .partial
            .utterance
            .as_ref()
            .ok_or_else(missing(Stage::Motion))?;
        let representation = &model.meta.representation;
        let conditions = match &self.partial.conditions {
            Some(c)
                if representation.fps == self.model.meta.representation.fps
                    && representation.speech_rate == self.model.meta.representation.speech_rate =>
            {
                c.clone()
            }
            _ => Conditions::from_plan(plan, utterance, self.text_affect.vectors(), representation)
                .map_err(failed(Stage::Features))?,
        };
        let motion = model
            .generate(&conditions, None, options)
            .map_err(failed(Stage::Motion))?;
        let clip = model.to_clip(&motion).map_err(failed(Stage::Motion))?;
        let mut own = None;
        let slot = if model.meta.skeleton_bvh == self.model.meta.skeleton_bvh {
            &mut self.retargeter
        } else {
            &mut own
        };
        let retargeter = retargeter_for(slot, &self.nao, &self.config.retarget, &clip)?;
        let retargeted = retargeter
            .retarget(&clip)
            .map_err(failed(Stage::Retarget))?;
        Ok(Variant {
            motion,
            clip,
            retargeted,
        })
    }

    /// Sets the reasoner's seed (a new wording of the same act).
    pub fn set_reasoner_seed(&mut self, seed: u64) {
        if seed != self.config.reasoner_seed {
            self.config.reasoner_seed = seed;
            self.invalidate(Stage::Reasoning);
        }
    }

    /// Ends the current sentence: its affect becomes history for the policy's smoothing and
    /// trends, and the next sentence starts fresh.
    pub fn commit_turn(&mut self) {
        // Only a sentence whose results are up to date counts, and only once.
        if self.dirty.is_none()
            && let Some((sample, _)) = self.partial.affect.take()
        {
            self.history.observe(sample);
        }
        self.learner_text.clear();
        self.affect_features = None;
        self.invalidate(Stage::Affect);
    }

    /// The current results, if a run has completed and nothing has changed since.
    pub fn outcome(&self) -> Option<Outcome> {
        if self.dirty.is_some() {
            return None;
        }
        let p = &self.partial;
        Some(Outcome {
            text_affect: p.text_affect.clone()?,
            affect: p.affect?.0,
            affect_overridden: p.affect?.1,
            affect_estimator: self.affect_estimator.name().to_string(),
            decision: p.decision.clone()?,
            plan: p.plan.clone()?,
            utterance: p.utterance.clone()?,
            conditions: p.conditions.clone()?,
            motion: p.motion.as_ref()?.0.clone(),
            clip: p.motion.as_ref()?.1.clone(),
            retargeted: p.retargeted.clone()?,
        })
    }

    /// Writes the current results into `dir` with [`write_bundle`]: the plan, the speech, the
    /// gesture, the NAO trajectory on the session's robot in every [`BUNDLE_FORMATS`] and a
    /// Choregraphe project of it with the speech. Refused while a run is due.
    pub fn write_bundle(&self, dir: &Path) -> Result<Vec<PathBuf>, BundleError> {
        let p = &self.partial;
        let (Some(plan), Some(utterance), Some((_, clip)), Some(retargeted), None) =
            (&p.plan, &p.utterance, &p.motion, &p.retargeted, self.dirty)
        else {
            return Err(BundleError::NoResults);
        };
        let parts = BundleParts {
            plan: Some(plan),
            audio: Some(&utterance.audio),
            clip: Some(clip),
            robot: Some(RobotParts {
                nao: &self.nao,
                trajectory: &retargeted.trajectory,
                formats: &BUNDLE_FORMATS,
            }),
            choregraphe: true,
        };
        write_bundle(dir, &parts)
    }

    /// Runs every out-of-date stage and returns the results.
    pub fn run(&mut self) -> Result<Outcome, PipelineError> {
        self.log.ran.clear();
        self.log.cached.clear();
        let Some(from) = self.dirty else {
            return self
                .outcome()
                .ok_or_else(|| failed(Stage::Affect)(StageError::NoResults));
        };
        self.run_stages(from, Stage::Retarget)?;
        self.dirty = None;
        self.outcome()
            .ok_or_else(|| failed(Stage::Retarget)(StageError::MissingResult))
    }

    /// Runs the stages `from..=to`, timing each; a failure leaves its stage out of date.
    fn run_stages(&mut self, from: Stage, to: Stage) -> Result<(), PipelineError> {
        for stage in Stage::ALL.into_iter().filter(|s| *s >= from && *s <= to) {
            let started = Instant::now();
            let result = self.run_stage(stage);
            if let Err(e) = result {
                self.dirty = Some(stage);
                return Err(e);
            }
            // A stage served from its cache keeps the time it took when it was computed.
            if !self.log.cached.contains(&stage) {
                self.log.record(stage, started.elapsed());
            }
        }
        Ok(())
    }

    /// Runs the stages up to the speech features, for a caller that needs the plan and the
    /// speech before the motion (a delivery sends the speech first).
    pub fn prepare(&mut self) -> Result<(Plan, Utterance), PipelineError> {
        self.log.ran.clear();
        self.log.cached.clear();
        if let Some(from) = self.dirty
            && from <= Stage::Features
        {
            self.run_stages(from, Stage::Features)?;
            self.dirty = Some(Stage::Motion);
        }
        let missing = || failed(Stage::Features)(StageError::MissingInput);
        let plan = self.partial.plan.clone().ok_or_else(missing)?;
        let utterance = self.partial.utterance.clone().ok_or_else(missing)?;
        Ok((plan, utterance))
    }

    /// The posture a streamed delivery starts from: the model's seed pose (the corpus mean
    /// pose every utterance's motion starts from) on NAO, within its limits. The robot is
    /// brought there before the first window, while the motion is being generated.
    pub fn start_posture(&mut self) -> Result<[f64; 14], PipelineError> {
        let seed = self.seed_clip()?;
        let retargeter = retargeter_for(
            &mut self.retargeter,
            &self.nao,
            &self.config.retarget,
            &seed,
        )?;
        let raw = retargeter.raw_angles(&seed);
        let mut enforcer = LimitEnforcer::new(
            &self.nao,
            seed.frame_time(),
            self.config.retarget.speed_fraction,
            None,
        )
        .map_err(failed(Stage::Retarget))?;
        Ok(enforcer.push(&raw[0]))
    }

    /// Runs the chain like [`Session::run`], but hands the NAO trajectory over piece by piece
    /// while the motion is generated window by window, each piece as soon as no later window
    /// can change it. The trajectory continues from `from`, where the robot is (see
    /// [`Session::start_posture`]), and every piece passes the safety check from the posture
    /// before it. Breaking from `on_window` stops generation: the result is then `None` and
    /// the motion stays out of date. The whole outcome's trajectory holds the same postures,
    /// timed from the lead-in like [`Session::run`]'s.
    pub fn run_streaming(
        &mut self,
        from: [f64; 14],
        on_window: &mut dyn FnMut(&StreamedWindow) -> ControlFlow<()>,
    ) -> Result<Option<Outcome>, PipelineError> {
        let started = Instant::now();
        self.log.ran.clear();
        self.log.cached.clear();
        let first = self.dirty.unwrap_or(Stage::Motion).min(Stage::Motion);
        self.invalidate(Stage::Motion);
        self.run_stages(first, Stage::Features)?;
        let motion_started = Instant::now();
        let conditions = self
            .partial
            .conditions
            .clone()
            .ok_or_else(|| failed(Stage::Features)(StageError::MissingInput))?;
        let probe = self.seed_clip()?;
        let frame_time = probe.frame_time();
        let speed_fraction = self.config.retarget.speed_fraction;
        let enforcer = LimitEnforcer::new(&self.nao, frame_time, speed_fraction, Some(from))
            .map_err(failed(Stage::Retarget))?;
        let (model, nao, options) = (&self.model, &self.nao, &self.config.sample);
        let retargeter = retargeter_for(&mut self.retargeter, nao, &self.config.retarget, &probe)?;
        let mut stream = WindowStream {
            model,
            nao,
            retargeter,
            enforcer,
            from,
            frame_time,
            speed_fraction,
            started,
            values: Vec::new(),
            last_frame: None,
            raw_all: Vec::new(),
            safe_all: Vec::new(),
            failure: None,
            retarget_time: Duration::ZERO,
            index: 0,
            stopped: false,
        };
        let rows = model
            .generate_streaming(
                &conditions,
                None,
                options,
                &mut |first_frame: usize, rows: &[f32]| {
                    stream.on_rows(first_frame, rows, on_window)
                },
            )
            .map_err(failed(Stage::Motion))?;
        if let Some(e) = stream.failure {
            return Err(e);
        }
        if stream.stopped {
            return Ok(None);
        }
        let clip = Clip::new(probe.skeleton().clone(), frame_time, stream.values)
            .map_err(failed(Stage::Motion))?;
        let enforcer = stream.enforcer;
        let times = (0..stream.safe_all.len())
            .map(|f| enforcer.time_of(f))
            .collect();
        let trajectory = NaoTrajectory::new(times, stream.safe_all, speed_fraction)
            .map_err(failed(Stage::Retarget))?;
        let report = enforcer.into_report();
        let retarget_time = stream.retarget_time;
        let motion_time = motion_started.elapsed().saturating_sub(retarget_time);
        self.partial.motion = Some((rows, clip));
        self.partial.retargeted = Some(Retargeted {
            trajectory,
            report,
            raw: stream.raw_all,
        });
        self.log.record(Stage::Motion, motion_time);
        self.log.record(Stage::Retarget, retarget_time);
        self.dirty = None;
        Ok(self.outcome())
    }

    /// One frame of the model's seed pose (the corpus mean pose) on its skeleton.
    fn seed_clip(&self) -> Result<Clip, PipelineError> {
        let dm = self.model.meta.config.gesture_dim;
        self.model
            .to_clip(&vec![0.0; dm])
            .map_err(failed(Stage::Motion))
    }

    fn run_stage(&mut self, stage: Stage) -> Result<(), PipelineError> {
        match stage {
            Stage::Affect => self.run_affect(),
            Stage::Policy => self.run_policy(),
            Stage::Reasoning => self.run_reasoning(),
            Stage::Speech => self.run_speech(),
            Stage::Features => self.run_features(),
            Stage::Motion => self.run_motion(),
            Stage::Retarget => self.run_retarget(),
        }
    }

    /// The text estimate of the learner's words (for the report), and the affect the policy
    /// sees: the override, checked, where there is one, else the estimator's.
    fn run_affect(&mut self) -> Result<(), PipelineError> {
        let estimate = self.text_affect.estimate(&self.learner_text);
        let affect = match self.overrides.affect {
            Some(a) => {
                Policy::validate_sample(&a, 0).map_err(failed(Stage::Affect))?;
                (a, true)
            }
            None => {
                let input = AffectInput {
                    text: &self.learner_text,
                    features: self.affect_features.as_ref(),
                };
                let sample = self
                    .affect_estimator
                    .estimate(&input)
                    .map_err(failed(Stage::Affect))?;
                Policy::validate_sample(&sample, 0).map_err(failed(Stage::Affect))?;
                (sample, false)
            }
        };
        self.partial.text_affect = Some(estimate);
        self.partial.affect = Some(affect);
        Ok(())
    }

    /// The policy's decision on the current sentence, evaluated on a copy of the history
    /// (see [`Session::commit_turn`]); an act chosen by hand replaces the policy's.
    fn run_policy(&mut self) -> Result<(), PipelineError> {
        let (sample, _) = self.partial.affect.ok_or_else(missing(Stage::Policy))?;
        let mut policy = self.history.clone();
        let mut decision = policy.step(sample);
        if let Some(act) = self.overrides.act
            && act != decision.act
        {
            decision.reason = format!(
                "chosen by hand; the policy would say {} ({})",
                decision.act.name(),
                decision.reason
            );
            decision.act = act;
            decision.rule = "override: chosen by hand";
        }
        self.partial.decision = Some(decision);
        Ok(())
    }

    /// The plan: the override where there is one, else the reasoner's for the decision;
    /// either way it must pass validation.
    fn run_reasoning(&mut self) -> Result<(), PipelineError> {
        let decision = self
            .partial
            .decision
            .as_ref()
            .ok_or_else(missing(Stage::Reasoning))?;
        let plan = match (&self.overrides.plan, &self.overrides.recording) {
            (Some(p), _) => p.clone(),
            (None, Some(recording)) => {
                Plan::of_recording(decision.act, recording).map_err(failed(Stage::Reasoning))?
            }
            (None, None) => {
                let request = Request {
                    act: decision.act,
                    learner_text: tail_chars(&self.learner_text, REASONER_TEXT_LIMIT),
                    topic: self.config.topic.clone(),
                    valence: decision.state.valence,
                    arousal: decision.state.arousal,
                };
                let seed = self.config.reasoner_seed;
                match &self.config.reasoner {
                    ReasonerChoice::Template => TemplateReasoner::new(seed).plan(&request),
                    ReasonerChoice::Llm(c) => LlmReasoner::new(c.clone(), seed).plan(&request),
                }
            }
        };
        plan.validate().map_err(failed(Stage::Reasoning))?;
        self.partial.plan = Some(plan);
        Ok(())
    }

    /// The plan's speech: the recording where there is one (its words checked against the
    /// plan's), else the TTS's, from the cache when the same voice has said the same words.
    fn run_speech(&mut self) -> Result<(), PipelineError> {
        let stage = Stage::Speech;
        let plan = self.partial.plan.as_ref().ok_or_else(missing(stage))?;
        if let Some(recording) = &self.overrides.recording {
            let utterance = recording.utterance();
            if !utterance.words.is_empty() {
                plan.check_words(&utterance.words).map_err(|e| {
                    failed(stage)(SpeechError::Alignment {
                        file: recording.path.display().to_string(),
                        line: 0,
                        message: format!("the plan's words are not the recording's: {e}"),
                    })
                })?;
            }
            self.partial.utterance = Some(utterance);
            return Ok(());
        }
        let key = (self.config.tts.voice.clone(), plan.speech.clone());
        let utterance = match self.speech_cache.get(&key) {
            Some(u) => {
                self.log.cached.push(stage);
                u.clone()
            }
            None => {
                let u = self
                    .config
                    .tts
                    .synthesize(&plan.speech)
                    .map_err(failed(stage))?;
                bounded_insert(&mut self.speech_cache, key, u.clone());
                u
            }
        };
        self.partial.utterance = Some(utterance);
        Ok(())
    }

    /// The diffusion conditions of the plan and its speech, from the cache when the voice,
    /// the act and the segments are the same.
    fn run_features(&mut self) -> Result<(), PipelineError> {
        let stage = Stage::Features;
        let plan = self.partial.plan.as_ref().ok_or_else(missing(stage))?;
        let utterance = self.partial.utterance.as_ref().ok_or_else(missing(stage))?;
        let voice = match &self.overrides.recording {
            Some(r) => format!("recording {}", r.path.display()),
            None => self.config.tts.voice.clone(),
        };
        let key = format!(
            "{voice}\u{0}{}",
            serde_json::to_string(&(&plan.act, &plan.segments)).unwrap_or_default()
        );
        let conditions = match self.feature_cache.get(&key) {
            Some(c) => {
                self.log.cached.push(stage);
                c.clone()
            }
            None => {
                let c = Conditions::from_plan(
                    plan,
                    utterance,
                    self.text_affect.vectors(),
                    &self.model.meta.representation,
                )
                .map_err(failed(stage))?;
                bounded_insert(&mut self.feature_cache, key, c.clone());
                c
            }
        };
        self.partial.conditions = Some(match self.overrides.conditioning_act {
            Some(act) => conditions.with_act(act),
            None => conditions,
        });
        Ok(())
    }

    /// The generated motion and its clip on the model's skeleton.
    fn run_motion(&mut self) -> Result<(), PipelineError> {
        let stage = Stage::Motion;
        let conditions = self
            .partial
            .conditions
            .as_ref()
            .ok_or_else(missing(stage))?;
        let rows = self
            .model
            .generate(conditions, None, &self.config.sample)
            .map_err(failed(stage))?;
        let clip = self.model.to_clip(&rows).map_err(failed(stage))?;
        self.partial.motion = Some((rows, clip));
        Ok(())
    }

    /// The motion on NAO within its limits.
    fn run_retarget(&mut self) -> Result<(), PipelineError> {
        let (_, clip) = self
            .partial
            .motion
            .as_ref()
            .ok_or_else(missing(Stage::Retarget))?;
        let retargeter =
            retargeter_for(&mut self.retargeter, &self.nao, &self.config.retarget, clip)?;
        let result = retargeter.retarget(clip).map_err(failed(Stage::Retarget))?;
        self.partial.retargeted = Some(result);
        Ok(())
    }
}

/// The error of a `stage` that found the output of the stage before it missing, for
/// `ok_or_else`.
fn missing(stage: Stage) -> impl Fn() -> PipelineError {
    move || failed(stage)(StageError::MissingInput)
}

/// The state of [`Session::run_streaming`] between windows: the models and the safety layer
/// it runs on, and everything the windows so far have produced.
struct WindowStream<'a> {
    model: &'a RapidMotion,
    nao: &'a Nao,
    retargeter: &'a Retargeter,
    enforcer: LimitEnforcer,
    /// The robot's posture before the first window.
    from: [f64; 14],
    frame_time: f64,
    speed_fraction: f64,
    /// When the run started (windows report their readiness from it).
    started: Instant,
    /// BVH channel values of every frame decoded so far.
    values: Vec<f64>,
    /// The last decoded BVH frame (the next piece's Euler branches continue it).
    last_frame: Option<Vec<f64>>,
    /// Raw (before the limits) and safe postures of every frame so far.
    raw_all: Vec<[f64; 14]>,
    safe_all: Vec<[f64; 14]>,
    /// The error that stopped the stream, if one did.
    failure: Option<PipelineError>,
    /// Time spent decoding, retargeting and checking windows.
    retarget_time: Duration,
    /// The next window's index.
    index: usize,
    /// Whether `on_window` stopped the stream.
    stopped: bool,
}

impl WindowStream<'_> {
    /// Handles the final rows of one generated window (frames from `first_frame`): decodes,
    /// retargets and checks them, and hands the safe window to `on_window`. Breaks on a
    /// failure (kept in `failure`) or when `on_window` breaks.
    fn on_rows(
        &mut self,
        first_frame: usize,
        rows: &[f32],
        on_window: &mut dyn FnMut(&StreamedWindow) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let t = Instant::now();
        let (piece, raw, mut window) = match self.safe_window(first_frame, rows) {
            Ok(done) => done,
            Err(e) => {
                self.failure = Some(e);
                return ControlFlow::Break(());
            }
        };
        self.last_frame = piece.frames().last().map(<[f64]>::to_vec);
        self.values.extend_from_slice(piece.values());
        self.raw_all.extend_from_slice(&raw);
        self.safe_all.extend_from_slice(&window.angles);
        self.index += 1;
        self.retarget_time += t.elapsed();
        window.ready_after = self.started.elapsed();
        let flow = on_window(&window);
        self.stopped |= flow.is_break();
        flow
    }

    /// The decoded piece of `rows`, its raw NAO postures and the window of safe postures,
    /// checked from the posture before it.
    fn safe_window(
        &mut self,
        first_frame: usize,
        rows: &[f32],
    ) -> Result<(Clip, Vec<[f64; 14]>, StreamedWindow), PipelineError> {
        let piece = self
            .model
            .to_clip_after(rows, self.last_frame.as_deref())
            .map_err(failed(Stage::Motion))?;
        let raw = self
            .retargeter
            .raw_angles_after(&piece, self.raw_all.last().copied().unwrap_or([0.0; 14]));
        let before = self.enforcer.last().unwrap_or(self.from);
        let window = StreamedWindow {
            index: self.index,
            first_frame,
            frame_time: self.frame_time,
            angles: raw.iter().map(|r| self.enforcer.push(r)).collect(),
            ready_after: Duration::ZERO,
        };
        let trajectory = window.trajectory(self.speed_fraction)?;
        if let Some(v) = check_continuation(self.nao, before, &trajectory, 1.0).first() {
            let what = format!(
                "window {} key {}: {} {}",
                self.index, v.key, v.joint, v.what
            );
            return Err(failed(Stage::Retarget)(StageError::UnsafeMotion(what)));
        }
        Ok((piece, raw, window))
    }
}

/// The session's retargeter, built for the skeleton of `clip` (the model's) on first use.
/// Takes the session's fields rather than the session so that callers keep other fields
/// borrowed beside it.
fn retargeter_for<'a>(
    slot: &'a mut Option<Retargeter>,
    nao: &Nao,
    config: &RetargetConfig,
    clip: &Clip,
) -> Result<&'a Retargeter, PipelineError> {
    if slot.is_none() {
        let roles = detect_family(clip.skeleton()).map_err(failed(Stage::Retarget))?;
        let built = Retargeter::new(nao.clone(), clip.skeleton(), roles, config.clone())
            .map_err(failed(Stage::Retarget))?;
        *slot = Some(built);
    }
    slot.as_ref()
        .ok_or_else(|| failed(Stage::Retarget)(StageError::NoRetargeter))
}

/// The last `limit` characters of a text, starting at a word boundary where one is near.
fn tail_chars(text: &str, limit: usize) -> String {
    let count = text.chars().count();
    if count <= limit {
        return text.to_string();
    }
    let tail: String = text.chars().skip(count - limit).collect();
    match tail.find(char::is_whitespace) {
        Some(i) if i < 40 => tail[i..].trim_start().to_string(),
        _ => tail,
    }
}

fn bounded_insert<K: std::hash::Hash + Eq, V>(map: &mut HashMap<K, V>, key: K, value: V) {
    if map.len() >= CACHE_LIMIT {
        map.clear();
    }
    map.insert(key, value);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_error_reads_as_before_and_keeps_its_cause() {
        use std::error::Error;
        let cause = Policy::validate_sample(&AffectSample::new(3.0, 0.5), 0).unwrap_err();
        let text = cause.to_string();
        let e = failed(Stage::Affect)(cause);
        assert_eq!(e.to_string(), format!("affect stage: {text}"));
        assert!(matches!(
            e.cause,
            StageError::Policy(PolicyError::Input { index: 0, .. })
        ));
        assert!(e.source().is_none(), "the cause's text is not repeated");
        let io = MotionError::Io {
            file: "x.bvh".into(),
            source: std::io::Error::other("gone"),
        };
        let e = failed(Stage::Motion)(io);
        let chain: Vec<String> = std::iter::successors(Some(&e as &dyn Error), |&e| e.source())
            .map(|e| e.to_string())
            .collect();
        assert_eq!(chain, ["motion stage: x.bvh: gone", "gone"]);
    }

    #[test]
    fn the_tail_of_a_long_text_is_cut_at_a_word() {
        let text = "word ".repeat(500);
        let tail = tail_chars(&text, 100);
        assert!(tail.chars().count() <= 100);
        assert!(tail.starts_with("word"));
        assert_eq!(tail_chars("short", 100), "short");
        let accents = "é".repeat(300);
        assert_eq!(tail_chars(&accents, 10).chars().count(), 10);
    }
}
