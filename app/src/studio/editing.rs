//! The studio's authoring actions: opening a lesson and stepping through its turns, saving
//! it with the edits, and undo and redo of the generation settings.

use std::path::Path;

use engine::pipeline::lesson::read_lesson;

use super::authoring::{History, LessonState};
use super::jobs::Generation;
use super::state::State;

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
        self.generation = lesson.generation_of(i, &self.generation);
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
        state.generation.settings.learner_text = "second".into();
        state.commit_edit(first.clone());
        let second = state.generation.clone();
        state.generation.settings.learner_text = "third".into();
        state.commit_edit(second.clone());
        state.undo();
        assert_eq!(state.generation, second);
        state.undo();
        assert_eq!(state.generation, first);
        assert!(!state.history.can_undo());
        state.redo();
        assert_eq!(state.generation, second);
        state.generation.settings.learner_text = "another".into();
        state.commit_edit(second);
        assert!(!state.history.can_redo());
    }
}
