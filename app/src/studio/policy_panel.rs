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
    let mut sliders = state.generation.sliders;
    let mut affect_released = slider(ui, &mut sliders.0, -1.0..=1.0, "valence");
    affect_released |= slider(ui, &mut sliders.1, 0.0..=1.0, "arousal");
    if sliders != state.generation.sliders {
        state.generation.set_sliders(sliders);
    }
    let t = &mut state.generation.settings.thresholds;
    let mut thresholds_released =
        slider(ui, &mut t.positive_valence, 0.0..=1.0, "positive valence");
    thresholds_released |= slider(ui, &mut t.negative_valence, -1.0..=0.0, "negative valence");
    thresholds_released |= slider(ui, &mut t.high_arousal, 0.0..=1.0, "high arousal");
    thresholds_released |= slider(ui, &mut t.low_arousal, 0.0..=1.0, "low arousal");
    egui::CollapsingHeader::new("smoothing and confidence")
        .default_open(false)
        .show(ui, |ui| {
            thresholds_released |= slider(ui, &mut t.alpha, 0.0..=1.0, "smoothing alpha");
            thresholds_released |= slider(ui, &mut t.trend, 0.0..=0.5, "trend");
            thresholds_released |= slider(ui, &mut t.min_confidence, 0.0..=1.0, "least confidence");
            thresholds_released |=
                slider(ui, &mut t.max_disagreement, 0.0..=2.0, "most disagreement");
            let mut checkin = t.checkin_sentences as f64;
            thresholds_released |= slider(ui, &mut checkin, 1.0..=10.0, "check-in sentences");
            t.checkin_sentences = checkin.round() as usize;
        });
    if let Err(e) = t.validate("the sliders") {
        ui.colored_label(egui::Color32::from_rgb(200, 120, 0), e.to_string());
    }
    if state.trace.is_none() {
        ui.small("open a valence/arousal trace (.csv) to tune the thresholds on a whole session");
    }
    let mut use_sliders = state.generation.uses_sliders();
    if ui
        .checkbox(&mut use_sliders, "the sliders drive the generation")
        .changed()
    {
        state.generation.use_sliders(use_sliders);
    }
    if (affect_released && state.generation.uses_sliders())
        || (thresholds_released && state.generated.is_some())
    {
        state.generation.settings.overrides.plan = None;
        state.request_generation();
    }
    let decision = state.generation.policy_preview();
    ui.label(format!("act: {}", decision.act));
    ui.small(format!("{}: {}", decision.rule, decision.reason));
}
