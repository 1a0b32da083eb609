//! The engine's retargeting controls. They edit the session's settings (the one copy); while
//! a generation has the session they show its settings, disabled, until it is back.

use egui::{Checkbox, Slider};

use super::state::State;
use super::widgets::released;

/// Draws the retargeting controls; a released control retargets the clip on screen.
pub fn retargeting_ui(state: &mut State, ui: &mut egui::Ui) {
    ui.heading("Retargeting");
    let enabled = state.robot_settings_editable();
    let mut config = state.retarget_config().clone();
    let mut changed = false;
    let r = ui.add_enabled(
        enabled,
        Slider::new(&mut config.speed_fraction, 0.1..=2.0 / 3.0).text("velocity fraction"),
    );
    changed |= released(&r);
    let r = ui.add_enabled(
        enabled,
        Slider::new(&mut config.default_hand_open, 0.0..=1.0).text("hand open (no fingers)"),
    );
    changed |= released(&r);
    changed |= ui
        .add_enabled(
            enabled,
            Checkbox::new(&mut config.refine, "refine where limits bind"),
        )
        .changed();
    if enabled && config != *state.retarget_config() {
        state.set_retarget_config(config);
    }
    if changed {
        state.regenerate();
    }
}
