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
        let mut time = state.time;
        if ui
            .add(
                egui::Slider::new(&mut time, 0.0..=duration.max(1e-6))
                    .suffix(" s")
                    .text("time"),
            )
            .changed()
        {
            state.seek(time);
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
        ui.label(
            "angle over time; grey: before the safety layer, blue: delivered, red: joint limits",
        );
    });
    curve_ui(state, ui);
}

/// Room left of the joint curve for its limit labels.
const CURVE_LEFT_MARGIN: f32 = 58.0;
/// Room below the joint curve for its time axis.
const CURVE_BOTTOM_MARGIN: f32 = 16.0;

/// The selected joint's angle over the clip, raw and delivered, with its limits labelled in
/// degrees, a time axis in seconds and the playhead; clicking sets the time.
fn curve_ui(state: &mut State, ui: &mut egui::Ui) {
    let Some(l) = &state.loaded else { return };
    let (response, painter) = ui.allocate_painter(
        Vec2::new(ui.available_width(), 126.0),
        Sense::click_and_drag(),
    );
    let outer = response.rect;
    let rect = egui::Rect::from_min_max(
        outer.min + Vec2::new(CURVE_LEFT_MARGIN, 0.0),
        outer.max - Vec2::new(0.0, CURVE_BOTTOM_MARGIN),
    );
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
    let text_color = ui.visuals().text_color();
    let small = egui::FontId::proportional(11.0);
    for (bound, name) in [(limits.lower, "min"), (limits.upper, "max")] {
        painter.line_segment(
            [to_screen(0, bound), to_screen(frames - 1, bound)],
            Stroke::new(1.0, Color32::from_rgb(220, 60, 50)),
        );
        painter.text(
            Pos2::new(outer.left(), to_screen(0, bound).y),
            egui::Align2::LEFT_CENTER,
            format!("{name} {:.0}°", bound.to_degrees()),
            small.clone(),
            Color32::from_rgb(200, 50, 40),
        );
    }
    let duration = (frames - 1) as f64 * l.clip.frame_time();
    let tick = if duration > 12.0 { 2.0 } else { 1.0 };
    let mut t = 0.0;
    while t <= duration + 1e-9 {
        let x = rect.left() + rect.width() * (t / duration.max(1e-9)) as f32;
        painter.line_segment(
            [
                Pos2::new(x, rect.bottom()),
                Pos2::new(x, rect.bottom() + 3.0),
            ],
            Stroke::new(1.0, text_color),
        );
        painter.text(
            Pos2::new(x, rect.bottom() + 3.0),
            egui::Align2::CENTER_TOP,
            format!("{t:.0} s"),
            small.clone(),
            text_color,
        );
        t += tick;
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
