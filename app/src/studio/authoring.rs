//! What authoring keeps, without the window: the undo and redo of the generation settings (a
//! plan's edits among them), the lesson open in the studio with the edits of each turn kept
//! for the save, and the words being typed into the plan's segment boxes. The state's
//! actions on them are in `editing`.

use engine::pipeline::lesson::{Lesson, ScriptSegment, check_turn};
use engine::reasoning::Plan;

use super::jobs::Generation;

/// Settings kept for undo.
const HISTORY_LIMIT: usize = 200;

/// Undo and redo of the generation settings.
#[derive(Debug, Default)]
pub struct History {
    pub(super) undo: Vec<Generation>,
    pub(super) redo: Vec<Generation>,
}

impl History {
    /// Keeps `before`, the settings an edit replaces; a new edit drops what was undone.
    pub fn record(&mut self, before: Generation) {
        if self.undo.last() == Some(&before) {
            return;
        }
        self.undo.push(before);
        if self.undo.len() > HISTORY_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Whether there is an edit to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is an undone edit to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

/// A lesson open in the studio.
#[derive(Debug, Clone)]
pub struct LessonState {
    /// The lesson, with the edits made to its turns.
    pub lesson: Lesson,
    /// The turn shown (0-based).
    pub turn: usize,
    /// What the last save did.
    pub status: Option<String>,
}

impl LessonState {
    /// The settings that generate turn `i`: its learner line, act, script, recording and
    /// hand-set affect (the sliders moved to it), with `base`'s thresholds and sampling knobs.
    pub(super) fn generation_of(&self, i: usize, base: &Generation) -> Generation {
        let turn = &self.lesson.turns[i];
        Generation {
            settings: turn.settings(base.settings.clone()),
            sliders: turn.affect.map_or(base.sliders, |a| (a.valence, a.arousal)),
        }
    }

    /// Keeps the settings on screen as turn `turn`'s: its learner line, its act and, when the
    /// plan was edited, the plan as the turn's script.
    pub(super) fn keep(&mut self, generation: &Generation) -> Result<(), String> {
        let base = self.lesson.folder().to_path_buf();
        let turn = &mut self.lesson.turns[self.turn];
        let mut file = turn.file.clone();
        let settings = &generation.settings;
        file.learner = Some(settings.learner_text.clone()).filter(|t| !t.trim().is_empty());
        match &settings.overrides.plan {
            Some(plan) => {
                file.script = Some(
                    plan.segments
                        .iter()
                        .map(|s| ScriptSegment {
                            act: s.act.name().into(),
                            text: s.text.clone(),
                        })
                        .collect(),
                );
                file.act = Some(plan.act.name().into());
            }
            None => {
                file.script = None;
                file.act = settings.overrides.act.map(|a| a.name().to_string());
            }
        }
        if file != turn.file {
            *turn = check_turn(file, turn.line, &base).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// The words being typed into each segment's box, for the plan they were taken from.
#[derive(Debug, Default)]
pub struct Drafts {
    /// The plan the boxes were filled from.
    pub(super) plan: Option<Plan>,
    /// Each segment's box.
    pub(super) words: Vec<String>,
}
