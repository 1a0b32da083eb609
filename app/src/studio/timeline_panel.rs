//! The timeline: the frame counter and time slider, the NAO joint chooser, and the chosen
//! joint's curve (before and after the safety layer, with its limits and the playhead).

use egui::{Color32, Pos2, Sense, Stroke, Vec2};
use engine::robot::UPPER_BODY;

use super::state::State;

/// Draws the timeline.
pub fn timeline_ui(state: &mut State, ui: &mut egui::Ui) {
    let Some(l) = &state.loaded else { return };
    let duration = l.clip.duration();
    let frames = l.clip.frame_count();
    ui.horizontal(|ui| {
        ui.label(format!("frame {} / {}", state.frame(), frames - 1));
        ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
        if ui
            .add(
                egui::Slider::new(&mut state.time, 0.0..=duration.max(1e-6))
                    .suffix(" s")
                    .text("time"),
            )
            .dragged()
        {
            state.playing = false;
        }
    });
    ui.horizontal(|ui| {
        egui::ComboBox::from_label("NAO joint")
            .selected_text(UPPER_BODY[state.curve_joint])
            .show_ui(ui, |ui| {
                for (k, name) in UPPER_BODY.iter().enumerate() {
                    ui.selectable_value(&mut state.curve_joint, k, *name);
                }
            });
        ui.label("grey: before the safety layer, blue: delivered, red lines: joint limits");
    });
    curve_ui(state, ui);
}

/// The selected joint's angle over the clip, raw and delivered, with its limits and the
/// playhead; clicking sets the time.
fn curve_ui(state: &mut State, ui: &mut egui::Ui) {
    let Some(l) = &state.loaded else { return };
    let (response, painter) = ui.allocate_painter(
        Vec2::new(ui.available_width(), 110.0),
        Sense::click_and_drag(),
    );
    let rect = response.rect;
    painter.rect_filled(rect, 2.0, Color32::from_gray(250));
    let k = state.curve_joint;
    let limits = state.nao().limits[k];
    let (lo, hi) = (limits.lower - 0.1, limits.upper + 0.1);
    let frames = l.clip.frame_count().max(2);
    let to_screen = |f: usize, v: f64| -> Pos2 {
        let x = rect.left() + rect.width() * f as f32 / (frames - 1) as f32;
        let y = rect.bottom() - rect.height() * ((v.clamp(lo, hi) - lo) / (hi - lo)) as f32;
        Pos2::new(x, y)
    };
    for bound in [limits.lower, limits.upper] {
        painter.line_segment(
            [to_screen(0, bound), to_screen(frames - 1, bound)],
            Stroke::new(1.0, Color32::from_rgb(220, 60, 50)),
        );
    }
    let curve = |angles: &[[f64; 14]]| -> Vec<Pos2> {
        angles
            .iter()
            .enumerate()
            .map(|(f, a)| to_screen(f, a[k]))
            .collect()
    };
    painter.add(egui::Shape::line(
        curve(&l.result.raw),
        Stroke::new(1.0, Color32::from_gray(150)),
    ));
    painter.add(egui::Shape::line(
        curve(l.result.trajectory.angles()),
        Stroke::new(1.5, Color32::from_rgb(40, 100, 200)),
    ));
    let x = to_screen(state.frame(), 0.0).x;
    painter.line_segment(
        [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
        Stroke::new(1.0, Color32::BLACK),
    );
    if let Some(p) = response.interact_pointer_pos() {
        let f = ((p.x - rect.left()) / rect.width()).clamp(0.0, 1.0) as f64 * (frames - 1) as f64;
        let time = f.round() * l.clip.frame_time();
        state.seek(time);
    }
}
