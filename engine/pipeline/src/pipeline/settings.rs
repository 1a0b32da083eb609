//! What a person sets on a session between runs, as one value: the studio edits it whole and
//! hands it to the session it lends the worker, the CLI builds it from flags. [`Session::apply`]
//! brings a session to it, so each stage goes out of date only when a setting that feeds it
//! changed, and the policy preview reads the same value, so no caller keeps a copy of a
//! setting or runs a stage beside the session. The robot and its retargeting settings are not
//! among them: they belong to the session itself ([`Session::set_nao`],
//! [`Session::set_retarget_config`]), which retargets the studio's file clips with them too.

use std::sync::Arc;

use engine_core::acts::TeachingAct;
use engine_core::speech::Recording;
use engine_model::diffusion::SampleOptions;
use engine_perception::policy::{AffectSample, Decision, Policy, Thresholds};
use engine_perception::reasoning::Plan;

use super::{Overrides, PipelineError, Session, Stage, failed};

/// The settings of a session that a person changes between runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSettings {
    /// The learner's sentence.
    pub learner_text: String,
    /// Hand-set values that replace stage outputs.
    pub overrides: Overrides,
    /// Policy thresholds.
    pub thresholds: Thresholds,
    /// Sampling knobs.
    pub sample: SampleOptions,
}

impl Default for SessionSettings {
    fn default() -> Self {
        SessionSettings {
            learner_text: super::DEFAULT_LEARNER_TEXT.to_string(),
            overrides: Overrides::default(),
            thresholds: Thresholds::default(),
            sample: SampleOptions::default(),
        }
    }
}

impl SessionSettings {
    /// The act the policy picks for `affect` under these thresholds, as a steady state (no
    /// smoothing history, no trend): the preview the policy sliders show before a run.
    pub fn policy_preview(&self, affect: AffectSample) -> Decision {
        Policy::new(self.thresholds.clone()).step(affect)
    }

    /// With `affect` replacing the estimate (or, with `None`, the estimate again).
    pub fn with_affect(mut self, affect: Option<AffectSample>) -> SessionSettings {
        self.overrides.affect = affect;
        self
    }

    /// With `act` chosen by hand (or, with `None`, the policy's again).
    pub fn with_act(mut self, act: Option<TeachingAct>) -> SessionSettings {
        self.overrides.act = act;
        self
    }

    /// With `plan` replacing the reasoner's (or, with `None`, the reasoner's again).
    pub fn with_plan(mut self, plan: Option<Plan>) -> SessionSettings {
        self.overrides.plan = plan;
        self
    }

    /// With `recording` speaking instead of the TTS (or, with `None`, the TTS again).
    pub fn with_recording(mut self, recording: Option<Arc<Recording>>) -> SessionSettings {
        self.overrides.recording = recording;
        self
    }
}

impl Session {
    /// The settings the session runs on now.
    pub fn settings(&self) -> SessionSettings {
        SessionSettings {
            learner_text: self.learner_text.clone(),
            overrides: self.overrides.clone(),
            thresholds: self.config.thresholds.clone(),
            sample: self.config.sample.clone(),
        }
    }

    /// Runs on `settings` from now on: the stages a changed setting feeds, and those after
    /// them, go out of date. A value that fails validation (the thresholds, a plan) is
    /// refused with its stage before anything changes.
    pub fn apply(&mut self, settings: &SessionSettings) -> Result<(), PipelineError> {
        settings
            .thresholds
            .validate("the thresholds")
            .map_err(failed(Stage::Policy))?;
        if let Some(plan) = &settings.overrides.plan {
            plan.validate().map_err(failed(Stage::Reasoning))?;
        }
        let o = &settings.overrides;
        self.set_learner_text(&settings.learner_text);
        self.set_affect(o.affect);
        self.set_act(o.act);
        self.set_conditioning_act(o.conditioning_act);
        self.set_plan(o.plan.clone())?;
        self.set_recording(o.recording.clone());
        self.set_thresholds(settings.thresholds.clone())?;
        self.set_sample_options(settings.sample.clone());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::SessionConfig;

    fn session() -> Session {
        Session::embedded(SessionConfig::default()).unwrap()
    }

    #[test]
    fn a_session_reports_the_settings_it_was_given() {
        let mut s = session();
        let settings = SessionSettings {
            learner_text: "two quarters make a half!".into(),
            ..SessionSettings::default()
        }
        .with_act(Some(TeachingAct::Praise))
        .with_affect(Some(AffectSample::new(0.6, 0.7)));
        s.apply(&settings).unwrap();
        assert_eq!(s.settings(), settings);
    }

    #[test]
    fn applying_the_same_settings_again_leaves_every_stage_up_to_date() {
        let mut s = session();
        let settings = SessionSettings::default().with_act(Some(TeachingAct::Hint));
        s.apply(&settings).unwrap();
        s.prepare().unwrap();
        assert_eq!(
            s.dirty,
            Some(Stage::Motion),
            "prepare stops before the motion"
        );
        s.apply(&settings).unwrap();
        assert_eq!(
            s.dirty,
            Some(Stage::Motion),
            "nothing before the motion went stale"
        );
        let mut sample = settings.sample.clone();
        sample.guidance += 0.5;
        s.apply(&SessionSettings {
            sample,
            ..settings.clone()
        })
        .unwrap();
        assert_eq!(
            s.dirty,
            Some(Stage::Motion),
            "a sampling knob feeds the motion only"
        );
        s.apply(&settings.clone().with_act(Some(TeachingAct::Challenge)))
            .unwrap();
        assert_eq!(
            s.dirty,
            Some(Stage::Policy),
            "another act reruns from the policy"
        );
    }

    #[test]
    fn a_refused_setting_changes_nothing() {
        let mut s = session();
        let before = s.settings();
        let thresholds = Thresholds {
            high_arousal: 0.1,
            low_arousal: 0.9,
            ..Thresholds::default()
        };
        let bad = SessionSettings {
            learner_text: "a new sentence".into(),
            thresholds,
            ..SessionSettings::default()
        };
        let err = s.apply(&bad).unwrap_err();
        assert_eq!(err.stage, Stage::Policy, "{err}");
        assert_eq!(
            s.settings(),
            before,
            "the sentence before the bad thresholds stays"
        );
    }

    #[test]
    fn the_policy_preview_follows_the_thresholds() {
        let affect = AffectSample::new(0.5, 0.5);
        let mut settings = SessionSettings::default();
        settings.thresholds.positive_valence = 0.4;
        let praised = settings.policy_preview(affect).act;
        settings.thresholds.positive_valence = 0.9;
        let other = settings.policy_preview(affect).act;
        assert_ne!(
            praised, other,
            "valence 0.5 is positive at 0.4 and not at 0.9"
        );
    }
}
