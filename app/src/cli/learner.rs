//! The learner's side of a session, shared by `rgvlmd demo`, `rgvlmd play` and the studio:
//! the default sentence, reading a learner's text file, and the session the learner flags
//! set up.

use std::path::Path;

use anyhow::{Context, Result, bail};
use engine::acts::TeachingAct;
use engine::pipeline::{ReasonerChoice, Session, SessionConfig, SessionSettings};
use engine::policy::AffectSample;

use super::shared::{LearnerArgs, llm_config, read_plan};

/// Reads a learner's text file, refusing anything that is not UTF-8 with the byte offset.
pub fn read_learner_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    match String::from_utf8(bytes) {
        Ok(text) => Ok(text),
        Err(e) => bail!(
            "{}: not UTF-8 text (invalid byte at offset {}); save the file as UTF-8",
            path.display(),
            e.utf8_error().valid_up_to()
        ),
    }
}

/// Builds the session of the learner arguments.
pub fn learner_session(args: &LearnerArgs) -> Result<Session> {
    let reasoner = match llm_config(&args.server)? {
        Some(c) => ReasonerChoice::Llm(c),
        None => ReasonerChoice::Template,
    };
    let config = SessionConfig {
        topic: args.topic.clone(),
        reasoner,
        reasoner_seed: args.reasoner_seed,
        sample: args.knobs.options(),
        ..SessionConfig::default()
    };
    let mut session = Session::embedded(config)?;
    if let Some(path) = &args.gesture_model {
        let model = super::motion::load_model(Some(path))?;
        session
            .set_model(model, &path.display().to_string())
            .map_err(|e| anyhow::anyhow!("--gesture-model {}: {e}", path.display()))?;
    }
    let settings = learner_settings(args, session.settings())?;
    session.apply(&settings).map_err(|e| match &args.plan {
        Some(path) if e.stage == engine::pipeline::Stage::Reasoning => {
            anyhow::anyhow!("{}: {e}", path.display())
        }
        _ => e.into(),
    })?;
    Ok(session)
}

/// `base` with what the learner arguments set: the sentence, the hand-set affect and act,
/// the recording and the plan.
fn learner_settings(args: &LearnerArgs, base: SessionSettings) -> Result<SessionSettings> {
    let text = match (&args.text, &args.text_file) {
        (_, Some(path)) => read_learner_file(path)?,
        (Some(t), None) => t.clone(),
        (None, None) => engine::pipeline::DEFAULT_LEARNER_TEXT.to_string(),
    };
    let affect = match (args.valence, args.arousal) {
        (Some(v), Some(a)) => {
            let sample = AffectSample::new(v, a);
            engine::policy::Policy::validate_sample(&sample, 0)
                .map_err(|e| anyhow::anyhow!("--valence/--arousal: {e}"))?;
            Some(sample)
        }
        _ => None,
    };
    let act = args
        .act
        .as_deref()
        .map(|name| {
            TeachingAct::parse(name).with_context(|| {
                format!(
                    "--act {name:?}: not a teaching act; expected one of {}",
                    TeachingAct::ALL.map(|a| a.name()).join(", ")
                )
            })
        })
        .transpose()?;
    let plan = args.plan.as_deref().map(read_plan).transpose()?;
    Ok(SessionSettings {
        learner_text: text,
        ..base
    }
    .with_affect(affect)
    .with_act(act)
    .with_recording(args.recording.read()?)
    .with_plan(plan))
}
