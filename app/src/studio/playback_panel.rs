//! Playback controls: play and pause, frame steps, looping, the following camera, speed.

use super::state::State;

/// Draws the playback controls.
pub fn playback_ui(state: &mut State, ui: &mut egui::Ui) {
    ui.heading("Playback");
    ui.horizontal(|ui| {
        if ui
            .button(if state.playing { "Pause" } else { "Play" })
            .clicked()
        {
            state.set_playing(!state.playing);
        }
        if ui
            .button("< frame")
            .on_hover_text("previous frame")
            .clicked()
        {
            state.step_frame(-1);
        }
        if ui.button("frame >").on_hover_text("next frame").clicked() {
            state.step_frame(1);
        }
    });
    ui.checkbox(&mut state.looping, "Loop");
    ui.checkbox(&mut state.follow, "Camera follows the character");
    let mut speed = state.speed;
    if ui
        .add(
            egui::Slider::new(&mut speed, 0.1..=4.0)
                .logarithmic(true)
                .text("speed"),
        )
        .changed()
    {
        state.set_speed(speed);
    }
    ui.small(state.speech.status());
}
