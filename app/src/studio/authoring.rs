//! Authoring without the window: undo and redo of the generation settings (a plan's edits
//! among them), and the lesson open in the studio, turn by turn, with the edits of each turn
//! kept for the save. The panels drive it; nothing here knows egui.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use engine::pipeline::lesson::{Lesson, ScriptSegment, check_turn, read_lesson};
use engine::policy::AffectSample;

use super::jobs::Generation;
use super::state::State;

/// Settings kept for undo.
const HISTORY_LIMIT: usize = 200;

/// Undo and redo of the generation settings.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<Generation>,
    redo: Vec<Generation>,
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
    /// The settings that generate turn `i`: its learner line, act, script and recording,
    /// with `base`'s sampling knobs and model; and its hand-set affect.
    fn generation_of(&self, i: usize, base: &Generation) -> (Generation, Option<AffectSample>) {
        let turn = &self.lesson.turns[i];
        let generation = Generation {
            text: turn.learner.clone(),
            use_sliders: turn.affect.is_some(),
            act: turn.act.filter(|_| turn.plan.is_none()),
            plan: turn.plan.clone(),
            recording: turn.recording.clone().map(Arc::new),
            ..base.clone()
        };
        (generation, turn.affect)
    }

    /// Keeps the settings on screen as turn `turn`'s: its learner line, its act and, when the
    /// plan was edited, the plan as the turn's script.
    fn keep(&mut self, generation: &Generation) -> Result<(), String> {
        let base = self.base_dir();
        let turn = &mut self.lesson.turns[self.turn];
        let mut file = turn.file.clone();
        file.learner = Some(generation.text.clone()).filter(|t| !t.trim().is_empty());
        match &generation.plan {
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
                file.act = generation.act.map(|a| a.name().to_string());
            }
        }
        if file != turn.file {
            *turn = check_turn(file, turn.line, &base)?;
        }
        Ok(())
    }

    fn base_dir(&self) -> PathBuf {
        self.lesson
            .source
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf()
    }
}

impl State {
    /// Opens a lesson file and shows its first turn; a bad file leaves the open lesson and
    /// says why.
    pub fn open_lesson(&mut self, path: &Path) {
        match read_lesson(path) {
            Ok(lesson) => {
                self.lesson = Some(LessonState {
                    lesson,
                    turn: 0,
                    status: None,
                });
                self.history = History::default();
                self.show_turn(0);
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Shows turn `i` of the open lesson (the edits of the turn shown before are kept) and
    /// generates it.
    pub fn show_turn(&mut self, i: usize) {
        let Some(lesson) = &mut self.lesson else {
            return;
        };
        if i >= lesson.lesson.turns.len() {
            return;
        }
        if i != lesson.turn
            && let Err(e) = lesson.keep(&self.generation)
        {
            self.message = Some(format!("turn {}: {e}", lesson.turn + 1));
            return;
        }
        lesson.turn = i;
        let (generation, affect) = lesson.generation_of(i, &self.generation);
        if let Some(a) = affect {
            self.affect = (a.valence, a.arousal);
        }
        self.generation = generation;
        self.request_generation();
    }

    /// Saves the open lesson, the edits of the turn shown included, to `path` (its own file
    /// when `None`), atomically.
    pub fn save_lesson(&mut self, path: Option<&Path>) {
        let Some(lesson) = &mut self.lesson else {
            return;
        };
        let result = lesson.keep(&self.generation).and_then(|_| {
            let target = path.map_or(lesson.lesson.source.clone(), Path::to_path_buf);
            engine::io::write_atomic(&target, lesson.lesson.to_toml().as_bytes())
                .map(|_| target)
                .map_err(|e| e.to_string())
        });
        lesson.status = Some(match result {
            Ok(target) => format!("saved {}", target.display()),
            Err(e) => format!("not saved: {e}"),
        });
    }

    /// Makes an edit to the generation settings undoable and generates anew.
    pub fn commit_edit(&mut self, before: Generation) {
        if before != self.generation {
            self.history.record(before);
            self.request_generation();
        }
    }

    /// Goes back to the settings before the last edit and generates them.
    pub fn undo(&mut self) {
        if let Some(before) = self.history.undo.pop() {
            let now = std::mem::replace(&mut self.generation, before);
            self.history.redo.push(now);
            self.request_generation();
        }
    }

    /// Makes the last undone edit again.
    pub fn redo(&mut self) {
        if let Some(after) = self.history.redo.pop() {
            let now = std::mem::replace(&mut self.generation, after);
            self.history.undo.push(now);
            self.request_generation();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_and_redo_walk_the_edits_and_a_new_edit_drops_the_redo() {
        let mut state = State::new();
        let first = state.generation.clone();
        state.generation.text = "second".into();
        state.commit_edit(first.clone());
        let second = state.generation.clone();
        state.generation.text = "third".into();
        state.commit_edit(second.clone());
        state.undo();
        assert_eq!(state.generation, second);
        state.undo();
        assert_eq!(state.generation, first);
        assert!(!state.history.can_undo());
        state.redo();
        assert_eq!(state.generation, second);
        state.generation.text = "another".into();
        state.commit_edit(second);
        assert!(!state.history.can_redo());
    }
}
