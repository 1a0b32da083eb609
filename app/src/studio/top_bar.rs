//! The top bar: the BVH path, Open and Browse, the running file job, what is on screen, and
//! the last error.

use std::path::PathBuf;

use egui::Color32;

use super::state::State;

/// Draws the top bar; returns true when the file dialog is asked for.
pub fn top_bar_ui(state: &mut State, ui: &mut egui::Ui) -> bool {
    let mut browse = false;
    ui.horizontal(|ui| {
        let label = ui.label("file (BVH, model, trace, lesson)");
        let edit = ui
            .add(egui::TextEdit::singleline(&mut state.path_input).desired_width(360.0))
            .labelled_by(label.id);
        let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if ui.button("Open").clicked() || enter {
            let path = PathBuf::from(state.path_input.trim());
            state.open_any(path);
        }
        browse = ui.button("Browse...").clicked();
        if let Some((what, elapsed)) = state.file_job() {
            ui.spinner();
            ui.label(format!("{what} ({:.1} s)", elapsed.as_secs_f64()));
        }
        if let Some(l) = &state.loaded {
            ui.separator();
            ui.label(format!(
                "{} | {} | {} joints | {} frames at {:.1} fps | {:.2} s",
                l.path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                l.family,
                l.clip.skeleton().len(),
                l.clip.frame_count(),
                l.clip.fps(),
                l.clip.duration()
            ));
        }
    });
    if let Some(message) = state.message.clone() {
        ui.horizontal(|ui| {
            ui.colored_label(Color32::from_rgb(190, 20, 20), format!("Error: {message}"));
            if ui.small_button("dismiss").clicked() {
                state.message = None;
            }
        });
    }
    browse
}
