//! The whole chain of the paper (section 3.1): a learner's sentence to affect, teaching act,
//! plan, speech, speech features, motion, BVH clip and NAO trajectory, in one [`Session`] that
//! recomputes only what a change touches. The studio and `rgvlmd demo` are thin shells over it.
//!
//! Every stage can be overridden: valence and arousal from sliders replace the estimate, an
//! act chosen by hand replaces the policy's, an edited plan (another act on a segment, other
//! words) replaces the reasoner's. Speech and speech features are cached by their text, so
//! editing a segment's act re-uses the synthesised voice, and a new lambda only resamples the
//! motion.

pub mod text_affect;

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::diffusion::{Conditions, RapidMotion, SampleOptions};
use crate::motion::{Clip, detect_family};
use crate::policy::{AffectSample, Decision, Policy, TeachingAct, Thresholds};
use crate::reasoning::{LlmConfig, LlmReasoner, Plan, Reasoner, Request, TemplateReasoner};
use crate::robot::{
    LimitEnforcer, Nao, NaoTrajectory, RetargetConfig, Retargeted, Retargeter, check_continuation,
};
use crate::speech::{Tts, Utterance};

pub use text_affect::{TextAffect, TextEstimate, WordAffect};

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

/// A stage that failed, with what went wrong.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{} stage: {message}", stage.name())]
pub struct PipelineError {
    /// The stage.
    pub stage: Stage,
    /// What went wrong.
    pub message: String,
}

fn failed(stage: Stage) -> impl Fn(String) -> PipelineError {
    move |message| PipelineError { stage, message }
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
    /// Valence, arousal (and confidence) instead of the text estimate.
    pub affect: Option<AffectSample>,
    /// The teaching act instead of the policy's.
    pub act: Option<TeachingAct>,
    /// A plan instead of the reasoner's (an edited schedule is an edited plan).
    pub plan: Option<Plan>,
}

/// Everything one run produced, stage by stage.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The text estimate (also present when the affect was overridden, for the report).
    pub text_affect: TextEstimate,
    /// The affect the policy saw.
    pub affect: AffectSample,
    /// Whether `affect` came from an override.
    pub affect_overridden: bool,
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
    /// Safe postures, one per frame, in [`crate::robot::UPPER_BODY`] order.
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
            .map_err(|e| failed(Stage::Retarget)(e.to_string()))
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

/// A tutoring session: the models, the learner's current sentence, overrides and caches.
pub struct Session {
    config: SessionConfig,
    text_affect: TextAffect,
    model: RapidMotion,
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

/// Cache entries kept per kind before the oldest are dropped.
const CACHE_LIMIT: usize = 64;

impl Session {
    /// A session on the embedded defaults: the text affect model, the default RAPID-Motion
    /// model and the embedded NAO.
    pub fn embedded(config: SessionConfig) -> Result<Session, PipelineError> {
        let device = crate::diffusion::default_device();
        let model = RapidMotion::default_model(&device)
            .map_err(|e| failed(Stage::Motion)(e.to_string()))?;
        let nao = Nao::embedded().map_err(|e| failed(Stage::Retarget)(e.to_string()))?;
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
        Session {
            config,
            text_affect,
            model,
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

    /// Replaces (or releases) the plan; it must pass validation.
    pub fn set_plan(&mut self, plan: Option<Plan>) -> Result<(), PipelineError> {
        if let Some(p) = &plan {
            p.validate()
                .map_err(|e| failed(Stage::Reasoning)(e.to_string()))?;
        }
        if plan != self.overrides.plan {
            self.overrides.plan = plan;
            self.invalidate(Stage::Reasoning);
        }
        Ok(())
    }

    /// Sets the policy thresholds (policy and everything after it).
    pub fn set_thresholds(&mut self, thresholds: Thresholds) -> Result<(), PipelineError> {
        thresholds
            .validate("the thresholds")
            .map_err(|e| failed(Stage::Policy)(e.to_string()))?;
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
        config
            .validate()
            .map_err(|e| failed(Stage::Retarget)(e.to_string()))?;
        if config != self.config.retarget {
            self.config.retarget = config;
            self.retargeter = None;
            self.invalidate(Stage::Retarget);
        }
        Ok(())
    }

    /// Retargets to another robot from now on (retargeting only).
    pub fn set_nao(&mut self, nao: Nao) {
        self.nao = nao;
        self.retargeter = None;
        self.invalidate(Stage::Retarget);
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
            decision: p.decision.clone()?,
            plan: p.plan.clone()?,
            utterance: p.utterance.clone()?,
            conditions: p.conditions.clone()?,
            motion: p.motion.as_ref()?.0.clone(),
            clip: p.motion.as_ref()?.1.clone(),
            retargeted: p.retargeted.clone()?,
        })
    }

    /// Runs every out-of-date stage and returns the results.
    pub fn run(&mut self) -> Result<Outcome, PipelineError> {
        self.log.ran.clear();
        self.log.cached.clear();
        let Some(from) = self.dirty else {
            return self
                .outcome()
                .ok_or_else(|| failed(Stage::Affect)("no results".into()));
        };
        self.run_stages(from, Stage::Retarget)?;
        self.dirty = None;
        self.outcome()
            .ok_or_else(|| failed(Stage::Retarget)("a stage left no result".into()))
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
        let missing = || failed(Stage::Features)("an earlier stage left no result".into());
        let plan = self.partial.plan.clone().ok_or_else(missing)?;
        let utterance = self.partial.utterance.clone().ok_or_else(missing)?;
        Ok((plan, utterance))
    }

    /// The posture a streamed delivery starts from: the model's seed pose (the corpus mean
    /// pose every utterance's motion starts from) on NAO, within its limits. The robot is
    /// brought there before the first window, while the motion is being generated.
    pub fn start_posture(&mut self) -> Result<[f64; 14], PipelineError> {
        let err = |e: String| failed(Stage::Retarget)(e);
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
        .map_err(|e| err(e.to_string()))?;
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
            .ok_or_else(|| failed(Stage::Features)("an earlier stage left no result".into()))?;
        let motion_err = |e: crate::diffusion::DiffusionError| failed(Stage::Motion)(e.to_string());
        let robot_err = |e: crate::robot::RobotError| failed(Stage::Retarget)(e.to_string());
        let probe = self.seed_clip()?;
        let frame_time = probe.frame_time();
        let speed_fraction = self.config.retarget.speed_fraction;
        let mut enforcer = LimitEnforcer::new(&self.nao, frame_time, speed_fraction, Some(from))
            .map_err(robot_err)?;
        let (model, nao, options) = (&self.model, &self.nao, &self.config.sample);
        let retargeter = retargeter_for(&mut self.retargeter, nao, &self.config.retarget, &probe)?;
        let mut values: Vec<f64> = Vec::new();
        let mut last_frame: Option<Vec<f64>> = None;
        let mut raw_all: Vec<[f64; 14]> = Vec::new();
        let mut safe_all: Vec<[f64; 14]> = Vec::new();
        let mut failure: Option<PipelineError> = None;
        let mut retarget_time = Duration::ZERO;
        let mut index = 0usize;
        let mut stopped = false;
        let mut on_rows = |first_frame: usize, rows: &[f32]| -> ControlFlow<()> {
            let t = Instant::now();
            let piece = match model.to_clip_after(rows, last_frame.as_deref()) {
                Ok(c) => c,
                Err(e) => {
                    failure = Some(motion_err(e));
                    return ControlFlow::Break(());
                }
            };
            let raw =
                retargeter.raw_angles_after(&piece, raw_all.last().copied().unwrap_or([0.0; 14]));
            let before = enforcer.last().unwrap_or(from);
            let mut window = StreamedWindow {
                index,
                first_frame,
                frame_time,
                angles: raw.iter().map(|r| enforcer.push(r)).collect(),
                ready_after: Duration::ZERO,
            };
            let unsafe_key = window.trajectory(speed_fraction).map(|trajectory| {
                check_continuation(nao, before, &trajectory, 1.0)
                    .first()
                    .map(|v| format!("window {index} key {}: {} {}", v.key, v.joint, v.what))
            });
            match unsafe_key {
                Ok(None) => {}
                Ok(Some(what)) => {
                    failure = Some(failed(Stage::Retarget)(format!("unsafe motion: {what}")));
                    return ControlFlow::Break(());
                }
                Err(e) => {
                    failure = Some(e);
                    return ControlFlow::Break(());
                }
            }
            last_frame = piece.frames().last().map(<[f64]>::to_vec);
            values.extend_from_slice(piece.values());
            raw_all.extend_from_slice(&raw);
            safe_all.extend_from_slice(&window.angles);
            index += 1;
            retarget_time += t.elapsed();
            window.ready_after = started.elapsed();
            let flow = on_window(&window);
            stopped |= flow.is_break();
            flow
        };
        let rows = model
            .generate_streaming(&conditions, None, options, &mut on_rows)
            .map_err(motion_err)?;
        if let Some(e) = failure {
            return Err(e);
        }
        if stopped {
            return Ok(None);
        }
        let clip = Clip::new(probe.skeleton().clone(), frame_time, values)
            .map_err(|e| failed(Stage::Motion)(e.to_string()))?;
        let times = (0..safe_all.len()).map(|f| enforcer.time_of(f)).collect();
        let trajectory = NaoTrajectory::new(times, safe_all, speed_fraction).map_err(robot_err)?;
        let report = enforcer.into_report();
        let motion_time = motion_started.elapsed().saturating_sub(retarget_time);
        self.partial.motion = Some((rows, clip));
        self.partial.retargeted = Some(Retargeted {
            trajectory,
            report,
            raw: raw_all,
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
            .map_err(|e| failed(Stage::Motion)(e.to_string()))
    }

    fn run_stage(&mut self, stage: Stage) -> Result<(), PipelineError> {
        let missing = |s: Stage| failed(s)("an earlier stage left no result".into());
        match stage {
            Stage::Affect => {
                let estimate = self.text_affect.estimate(&self.learner_text);
                let affect = match self.overrides.affect {
                    Some(a) => {
                        Policy::validate_sample(&a, 0)
                            .map_err(|e| failed(Stage::Affect)(e.to_string()))?;
                        (a, true)
                    }
                    None => (estimate.sample, false),
                };
                self.partial.text_affect = Some(estimate);
                self.partial.affect = Some(affect);
            }
            Stage::Policy => {
                let (sample, _) = self.partial.affect.ok_or_else(|| missing(stage))?;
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
            }
            Stage::Reasoning => {
                let plan = match &self.overrides.plan {
                    Some(p) => p.clone(),
                    None => {
                        let decision = self
                            .partial
                            .decision
                            .as_ref()
                            .ok_or_else(|| missing(stage))?;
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
                            ReasonerChoice::Llm(c) => {
                                LlmReasoner::new(c.clone(), seed).plan(&request)
                            }
                        }
                    }
                };
                plan.validate()
                    .map_err(|e| failed(Stage::Reasoning)(e.to_string()))?;
                self.partial.plan = Some(plan);
            }
            Stage::Speech => {
                let plan = self.partial.plan.as_ref().ok_or_else(|| missing(stage))?;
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
                            .map_err(|e| failed(Stage::Speech)(e.to_string()))?;
                        bounded_insert(&mut self.speech_cache, key, u.clone());
                        u
                    }
                };
                self.partial.utterance = Some(utterance);
            }
            Stage::Features => {
                let plan = self.partial.plan.as_ref().ok_or_else(|| missing(stage))?;
                let utterance = self
                    .partial
                    .utterance
                    .as_ref()
                    .ok_or_else(|| missing(stage))?;
                let key = format!(
                    "{}\u{0}{}",
                    self.config.tts.voice,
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
                            self.model.meta.representation.fps,
                        )
                        .map_err(|e| failed(Stage::Features)(e.to_string()))?;
                        bounded_insert(&mut self.feature_cache, key, c.clone());
                        c
                    }
                };
                self.partial.conditions = Some(conditions);
            }
            Stage::Motion => {
                let conditions = self
                    .partial
                    .conditions
                    .as_ref()
                    .ok_or_else(|| missing(stage))?;
                let err =
                    |e: crate::diffusion::DiffusionError| failed(Stage::Motion)(e.to_string());
                let rows = self
                    .model
                    .generate(conditions, None, &self.config.sample)
                    .map_err(err)?;
                let clip = self.model.to_clip(&rows).map_err(err)?;
                self.partial.motion = Some((rows, clip));
            }
            Stage::Retarget => {
                let (_, clip) = self.partial.motion.as_ref().ok_or_else(|| missing(stage))?;
                let retargeter =
                    retargeter_for(&mut self.retargeter, &self.nao, &self.config.retarget, clip)?;
                let result = retargeter
                    .retarget(clip)
                    .map_err(|e| failed(Stage::Retarget)(e.to_string()))?;
                self.partial.retargeted = Some(result);
            }
        }
        Ok(())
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
    let err = |e: String| failed(Stage::Retarget)(e);
    if slot.is_none() {
        let roles = detect_family(clip.skeleton()).map_err(|e| err(e.to_string()))?;
        let built = Retargeter::new(nao.clone(), clip.skeleton(), roles, config.clone())
            .map_err(|e| err(e.to_string()))?;
        *slot = Some(built);
    }
    slot.as_ref()
        .ok_or_else(|| err("no retargeter for the model's skeleton".into()))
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
