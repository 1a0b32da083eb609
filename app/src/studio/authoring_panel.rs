//! The authoring controls: the open lesson's turns (step through, save), and the plan's
//! segments, each with its act and words, split, removed or added, with undo and redo. An
//! edit regenerates speech and motion when it is released, as the other controls do.

use engine::acts::TeachingAct;
use engine::reasoning::{Plan, PlanEdit};

use super::authoring::Drafts;
use super::state::State;

/// The open lesson: its turns (click one to show it), the turn before and after, and the
/// save.
pub fn lesson_ui(state: &mut State, ui: &mut egui::Ui) {
    let Some(lesson) = &state.lesson else {
        ui.small("open a lesson (.toml) with the file box above to step through its turns");
        return;
    };
    let (count, current) = (lesson.lesson.turns.len(), lesson.turn);
    ui.heading(format!("Lesson: {}", lesson.lesson.title));
    let summaries: Vec<String> = lesson.lesson.turns.iter().map(|t| t.summary()).collect();
    let status = lesson.status.clone();
    let mut chosen = None;
    for (i, summary) in summaries.iter().enumerate() {
        if ui
            .selectable_label(i == current, format!("turn {}: {summary}", i + 1))
            .clicked()
        {
            chosen = Some(i);
        }
    }
    ui.horizontal(|ui| {
        if ui
            .add_enabled(current > 0, egui::Button::new("< turn"))
            .clicked()
        {
            chosen = Some(current - 1);
        }
        ui.label(format!("turn {} of {count}", current + 1));
        if ui
            .add_enabled(current + 1 < count, egui::Button::new("turn >"))
            .clicked()
        {
            chosen = Some(current + 1);
        }
        if ui.button("Save lesson").clicked() {
            state.save_lesson(None);
        }
    });
    if let Some(status) = status {
        ui.small(status);
    }
    if let Some(i) = chosen
        && i != current
    {
        state.show_turn(i);
    }
}

/// The plan's segments, editable; returns the edited plan when an edit was released.
pub fn segments_ui(state: &mut State, plan: &Plan, ui: &mut egui::Ui) -> Option<Plan> {
    if state.drafts.plan.as_ref() != Some(plan) {
        state.drafts = Drafts {
            plan: Some(plan.clone()),
            words: plan.segments.iter().map(|s| s.text.clone()).collect(),
        };
    }
    ui.small("plan segments (an act, its words; edits regenerate on release):");
    let mut edit = None;
    for (i, segment) in plan.segments.iter().enumerate() {
        ui.horizontal(|ui| {
            let mut act = segment.act;
            egui::ComboBox::from_id_salt(("segment act", i))
                .selected_text(act.name())
                .width(90.0)
                .show_ui(ui, |ui| {
                    for a in TeachingAct::ALL {
                        if ui.selectable_value(&mut act, a, a.name()).clicked() {
                            edit = Some(PlanEdit::Act { segment: i, act });
                        }
                    }
                });
            if ui
                .small_button("split")
                .on_hover_text("cut this segment in two before its middle word")
                .clicked()
            {
                let words = segment.text.split_whitespace().count();
                edit = Some(PlanEdit::Split {
                    segment: i,
                    word: words / 2,
                });
            }
            if ui.small_button("remove").clicked() {
                edit = Some(PlanEdit::Remove { segment: i });
            }
        });
        let words = &mut state.drafts.words[i];
        let response = ui.add(
            egui::TextEdit::multiline(words)
                .desired_rows(1)
                .id_salt(("segment words", i))
                .hint_text("the segment's words"),
        );
        if response.lost_focus() && *words != segment.text {
            edit = Some(PlanEdit::Words {
                segment: i,
                text: words.clone(),
            });
        }
    }
    ui.horizontal(|ui| {
        if ui.button("add segment").clicked() {
            edit = Some(PlanEdit::Insert {
                after: plan.segments.len().checked_sub(1),
                act: plan.act,
                text: "Let us look at it together.".into(),
            });
        }
        if ui
            .add_enabled(state.history.can_undo(), egui::Button::new("Undo"))
            .clicked()
        {
            state.undo();
        }
        if ui
            .add_enabled(state.history.can_redo(), egui::Button::new("Redo"))
            .clicked()
        {
            state.redo();
        }
    });
    let edit = edit?;
    match plan.edited(&edit) {
        Ok(edited) => Some(edited),
        Err(e) => {
            state.message = Some(format!("the plan was not changed: {e}"));
            // The box shows the plan's words again.
            state.drafts.plan = None;
            None
        }
    }
}
