//! The teaching-act policy on hand-set valence and arousal: the act and the rule that fired
//! update as the sliders and thresholds move.

use super::state::State;
use super::widgets::released;

/// Draws the policy panel; a released slider regenerates when it drives the generation.
pub fn policy_ui(state: &mut State, ui: &mut egui::Ui) {
    ui.heading("Teaching-act policy");
    let slider = |ui: &mut egui::Ui, value: &mut f64, range, text| {
        released(&ui.add(egui::Slider::new(value, range).text(text)))
    };
    let mut affect_released = slider(ui, &mut state.affect.0, -1.0..=1.0, "valence");
    affect_released |= slider(ui, &mut state.affect.1, 0.0..=1.0, "arousal");
    let t = &mut state.thresholds;
    let mut thresholds_released =
        slider(ui, &mut t.positive_valence, 0.0..=1.0, "positive valence");
    thresholds_released |= slider(ui, &mut t.negative_valence, -1.0..=0.0, "negative valence");
    thresholds_released |= slider(ui, &mut t.high_arousal, 0.0..=1.0, "high arousal");
    thresholds_released |= slider(ui, &mut t.low_arousal, 0.0..=1.0, "low arousal");
    ui.checkbox(
        &mut state.generation.use_sliders,
        "the sliders drive the generation",
    );
    if (affect_released && state.generation.use_sliders)
        || (thresholds_released && state.generated.is_some())
    {
        state.generation.plan = None;
        state.request_generation();
    }
    let decision = state.policy_decision();
    ui.label(format!("act: {}", decision.act));
    ui.small(format!("{}: {}", decision.rule, decision.reason));
}
