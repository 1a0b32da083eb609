//! A/B comparison: a second generation (another model, or the same model with other settings)
//! on the plan, speech and noise seed of the one on screen. Each side is judged by the act
//! recogniser, measured per act of its schedule and checked by the safety layer, so a
//! conditioning change is seen and measured, not guessed from two exports.

use std::sync::{Arc, OnceLock};

use engine::acts::TeachingAct;
use engine::corpus::Representation;
use engine::diffusion::SampleOptions;
use engine::metrics::recogniser_file::SavedRecogniser;
use engine::metrics::{ActStatistics, MotionStats, gesture_trajectories, motion_stats};
use engine::motion::{Clip, detect_family};
use engine::reasoning::Plan;
use engine::robot::{Nao, Retargeted};
use engine::speech::Word;

use crate::render::View;
use crate::render::frames::frame_views;
use crate::render::nao_look::NaoLook;

/// What side B is generated with.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareSettings {
    /// Index of B's model in the studio's model menu.
    pub model: usize,
    /// B's sampling knobs; the noise seed is A's whatever this says.
    pub sample: SampleOptions,
}

/// One generation of a comparison, measured.
#[derive(Debug, Clone)]
pub struct Side {
    /// "A: model" or "B: model".
    pub label: String,
    /// The motion on the model's skeleton.
    pub clip: Arc<Clip>,
    /// The motion on NAO within its limits.
    pub result: Arc<Retargeted>,
    /// The act the recogniser sees, against the act asked for.
    pub verdict: String,
    /// Statistics of the whole gesture.
    pub stats: MotionStats,
    /// Statistics of each act of the schedule (stretches of at least 8 frames).
    pub per_act: Vec<(TeachingAct, MotionStats)>,
    /// What the safety layer changed and the least self-collision clearance.
    pub safety: String,
}

/// Two sides on the same plan, speech and noise seed.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// A (the studio's own generation) and B, in the order shown.
    pub sides: [Side; 2],
}

impl Comparison {
    /// Exchanges the two sides (the swap key).
    pub fn swap(&mut self) {
        self.sides.swap(0, 1);
    }

    /// The two sides' NAOs (or human skeletons) side by side at `frame`, A on the left.
    pub fn views(&self, nao: &Nao, frame: usize, human: bool, look: &NaoLook) -> Vec<View> {
        self.sides
            .iter()
            .enumerate()
            .map(|(i, side)| {
                let frame = frame.min(side.clip.frame_count().saturating_sub(1));
                let mut views = frame_views(&side.clip, nao, &side.result, frame, look);
                let mut view = views.swap_remove(if human { 0 } else { 1 });
                view.rect = [0.5 * i as f32, 0.0, 0.5, 1.0];
                view
            })
            .collect()
    }
}

/// What a side is measured with: the plan and words it was generated for and the robot.
pub struct SideInputs<'a> {
    /// The plan (its act is the one asked for).
    pub plan: &'a Plan,
    /// The words of its speech, for the act schedule.
    pub words: &'a [Word],
    /// The robot, for the clearance.
    pub nao: &'a Nao,
}

impl SideInputs<'_> {
    /// Measures one generation: its normalised rows (of `representation`, the model's), clip
    /// and retargeting.
    pub fn side(
        &self,
        label: String,
        (rows, representation): (&[f32], &Representation),
        clip: Clip,
        result: Retargeted,
    ) -> Side {
        let verdict = verdict(rows, representation, self.plan.act);
        let (stats, per_act) = match detect_family(clip.skeleton()) {
            Ok(roles) => {
                let whole = motion_stats(&gesture_trajectories(&clip, &roles), clip.fps());
                let schedule = self
                    .plan
                    .schedule(self.words, clip.frame_count(), clip.fps())
                    .unwrap_or_default();
                let mut acts = ActStatistics::default();
                acts.add(&clip, &roles, &schedule, 8);
                let per_act = TeachingAct::ALL
                    .iter()
                    .zip(acts.per_act())
                    .filter_map(|(act, s)| s.map(|s| (*act, s)))
                    .collect();
                (whole, per_act)
            }
            Err(_) => (MotionStats::default(), Vec::new()),
        };
        let safety = safety_summary(self.nao, &result);
        Side {
            label,
            clip: Arc::new(clip),
            result: Arc::new(result),
            verdict,
            stats,
            per_act,
            safety,
        }
    }
}

/// The embedded recogniser, read once.
fn recogniser() -> Option<&'static SavedRecogniser> {
    static SAVED: OnceLock<Option<SavedRecogniser>> = OnceLock::new();
    SAVED
        .get_or_init(|| SavedRecogniser::embedded().ok())
        .as_ref()
}

/// "recognised as X (n of m windows, p 0.81); asked for Y", or why it cannot say.
fn verdict(rows: &[f32], representation: &Representation, asked: TeachingAct) -> String {
    let Some(saved) = recogniser() else {
        return "no act recogniser".into();
    };
    if let Some(difference) = saved.difference(representation) {
        return format!("no act verdict: {difference}");
    }
    let v = saved.verdict(rows, representation.gesture_dim());
    let act = TeachingAct::ALL[v.act];
    format!(
        "recognised as {} ({} of {} windows, p {:.2}); asked for {}",
        act.name(),
        v.votes,
        v.windows,
        v.probabilities[v.act],
        asked.name()
    )
}

/// Changes by the safety layer per joint, and the least clearance.
fn safety_summary(nao: &Nao, result: &Retargeted) -> String {
    let least = result
        .trajectory
        .angles()
        .iter()
        .map(|q| nao.contact(q).distance)
        .fold(f64::INFINITY, f64::min);
    let changes = result.report.summary();
    let changed = if changes.is_empty() {
        "safety layer changed nothing".to_string()
    } else {
        let joints: Vec<String> = changes
            .iter()
            .map(|(name, frames, _)| format!("{name} {frames}"))
            .collect();
        format!("safety layer changed frames: {}", joints.join(", "))
    };
    format!("{changed}; least clearance {:.1} mm", least * 1000.0)
}
