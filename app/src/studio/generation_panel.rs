//! The generation controls: the learner's sentence, the act, the sampling knobs, the plan's
//! segment acts, and what the last generation decided. A released control asks for new motion.

use engine::acts::TeachingAct;

use super::jobs::Generated;
use super::state::State;
use super::widgets::released;

/// Draws the generation controls.
pub fn generation_ui(state: &mut State, ui: &mut egui::Ui) {
    super::authoring_panel::lesson_ui(state, ui);
    ui.separator();
    ui.heading("Gesture generation");
    let before = state.generation.clone();
    model_ui(state, ui);
    if let Some(recording) = &state.generation.settings.overrides.recording {
        ui.small(match &recording.words {
            Some(words) => format!(
                "voice: the recording {} ({} aligned words; the plan is its words)",
                recording.path.display(),
                words.len()
            ),
            None => format!(
                "voice: the recording {} (no alignment: the gesture follows the audio alone)",
                recording.path.display()
            ),
        });
    }
    let mut changed = sentence_and_act_ui(state, ui);
    changed |= sampling_ui(state, ui);
    if let Some(generated) = state.generated.clone() {
        changed |= decided_ui(state, &generated, ui);
    }
    if let Some(t) = state.last_regeneration {
        ui.small(format!(
            "release to new motion: {:.0} ms",
            t.as_secs_f64() * 1000.0
        ));
    }
    ui.horizontal(|ui| {
        if ui.button("Generate").clicked() {
            changed = true;
        }
        if state.generating() {
            ui.spinner();
        }
    });
    if changed {
        let new_sentence = state
            .shown_settings()
            .is_some_and(|s| s.settings.learner_text != state.generation.settings.learner_text);
        let o = &mut state.generation.settings.overrides;
        if o.plan
            .as_ref()
            .is_some_and(|p| o.act.is_some_and(|a| a != p.act) || new_sentence)
        {
            // A new act or sentence asks for a new plan.
            o.plan = None;
        }
        if state.generation != before {
            state.history.record(before);
        }
        state.request_generation();
    }
}

/// The learner's sentence (a change counts when the box loses focus) and the act; returns
/// whether either changed.
fn sentence_and_act_ui(state: &mut State, ui: &mut egui::Ui) -> bool {
    let mut changed = false;
    let label = ui.label("learner says");
    let edit = ui
        .add(egui::TextEdit::multiline(&mut state.generation.settings.learner_text).desired_rows(2))
        .labelled_by(label.id);
    if edit.lost_focus() {
        changed |= state
            .shown_settings()
            .is_none_or(|s| s.settings.learner_text != state.generation.settings.learner_text);
    }
    let g = &mut state.generation.settings.overrides;
    let act_name = g.act.map_or("policy decides", |a| a.name());
    egui::ComboBox::from_label("teaching act")
        .selected_text(act_name)
        .show_ui(ui, |ui| {
            changed |= ui
                .selectable_value(&mut g.act, None, "policy decides")
                .clicked();
            for act in TeachingAct::ALL {
                changed |= ui
                    .selectable_value(&mut g.act, Some(act), act.name())
                    .clicked();
            }
        });
    changed
}

/// The model menu (the shipped models and files opened) and what the chosen one is.
fn model_ui(state: &mut State, ui: &mut egui::Ui) {
    let mut chosen = state.model;
    egui::ComboBox::from_label("model")
        .selected_text(state.model_entry().name.clone())
        .show_ui(ui, |ui| {
            for (i, entry) in state.models.iter().enumerate() {
                ui.selectable_value(&mut chosen, i, entry.name.as_str());
            }
        });
    state.select_model(chosen);
    ui.small("open a .safetensors model with the file box above or by dropping it here");
    egui::CollapsingHeader::new("about this model")
        .default_open(false)
        .show(ui, |ui| {
            for line in &state.model_entry().description {
                ui.small(line);
            }
        });
}

/// The sampling knobs, with the act scales the chosen model has; returns whether one was
/// released.
fn sampling_ui(state: &mut State, ui: &mut egui::Ui) -> bool {
    let labels = state.model_entry().scale_labels();
    let distilled = state.model_entry().distilled_guidance;
    let o = &mut state.generation.settings.sample;
    let mut knob_released = false;
    let mut watch = |r: egui::Response| {
        knob_released |= released(&r);
    };
    watch(ui.add(egui::Slider::new(&mut o.steps, 1..=50).text("DDIM steps")));
    watch(
        ui.add(egui::Slider::new(&mut o.spacing, 1.0..=4.0).text("step spacing"))
            .on_hover_text("1 spreads the steps evenly; above 1 more of them near the clean end"),
    );
    match labels {
        Some([clip, frame]) => {
            match distilled {
                Some(w) => {
                    ui.small(format!(
                        "guidance {w}: distilled into this model (one call per step)"
                    ));
                }
                None => {
                    watch(ui.add(egui::Slider::new(&mut o.guidance, 1.0..=8.0).text("guidance")))
                }
            }
            let mut lambda_c = o.lambda_c.unwrap_or(1.0);
            let mut lambda_f = o.lambda_f.unwrap_or(1.0);
            let rc = ui.add(egui::Slider::new(&mut lambda_c, 0.0..=3.0).text(clip));
            let rf = ui.add(egui::Slider::new(&mut lambda_f, 0.0..=3.0).text(frame));
            if rc.changed() {
                o.lambda_c = Some(lambda_c);
            }
            if rf.changed() {
                o.lambda_f = Some(lambda_f);
            }
            watch(rc);
            watch(rf);
        }
        None => {
            ui.small("this model takes no act: no guidance or conditioning scales");
        }
    }
    watch(ui.add(egui::Slider::new(&mut o.seed, 0..=99).text("noise seed")));
    knob_released
}

/// What the last generation decided: the act, the plan's segments (editable: an edited
/// plan), the stages that ran; returns whether the plan was edited.
fn decided_ui(state: &mut State, generated: &Generated, ui: &mut egui::Ui) -> bool {
    ui.label(format!(
        "act: {} ({})",
        generated.decision.act.name(),
        generated.decision.rule
    ));
    if let Some(notice) = generated.plan.source.fallback_notice() {
        ui.colored_label(egui::Color32::from_rgb(200, 120, 0), notice);
    }
    let plan = state
        .generation
        .settings
        .overrides
        .plan
        .clone()
        .unwrap_or(generated.plan.clone());
    let edited = super::authoring_panel::segments_ui(state, &plan, ui);
    let changed = edited.is_some();
    if let Some(plan) = edited {
        // A hand-chosen act follows the edit (else the edit would be dropped for a plan of
        // the chosen act).
        let o = &mut state.generation.settings.overrides;
        if o.act.is_some() {
            o.act = Some(plan.act);
        }
        o.plan = Some(plan);
    }
    let stages: Vec<String> = generated
        .stages
        .iter()
        .map(|(n, t)| format!("{n} {:.0} ms", t.as_secs_f64() * 1000.0))
        .collect();
    if stages.is_empty() {
        ui.small("ran: no stage (nothing had changed)");
    } else {
        ui.small(format!("ran: {}", stages.join(", ")));
    }
    changed
}
