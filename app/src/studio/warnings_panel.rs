//! Joint-limit warnings of the clip on screen: the least self-collision clearance, a summary
//! per joint, then every event, each a button that jumps to its frame.

use egui::Color32;
use engine::robot::{LimitKind, UPPER_BODY};

use super::state::State;

/// Draws the warnings.
pub fn warnings_ui(state: &mut State, ui: &mut egui::Ui) {
    ui.heading("Joint-limit warnings");
    let Some(l) = &state.loaded else { return };
    let fps = l.clip.fps();
    // The closest two body parts come in the delivered motion; a click jumps there.
    let nao = state.nao();
    let closest = l
        .result
        .trajectory
        .angles()
        .iter()
        .map(|q| nao.contact(q))
        .enumerate()
        .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance));
    let mut jump = None;
    if let Some((frame, c)) = closest {
        let text = format!(
            "least clearance {:.1} mm ({} to {}) at {:.2}s; kept: {:.0} mm",
            c.distance * 1000.0,
            c.part.name(),
            c.other.name(),
            frame as f64 / fps,
            nao.collision.clearance * 1000.0
        );
        if ui.small_button(text).clicked() {
            jump = Some(frame);
        }
    }
    let report = &l.result.report;
    if report.is_clean() {
        ui.label("The safety layer changed nothing.");
        if let Some(frame) = jump {
            state.seek(frame as f64 / fps);
        }
        return;
    }
    for (name, frames, worst) in report.summary() {
        ui.colored_label(
            Color32::from_rgb(200, 30, 20),
            format!("{name}: {frames} frames, up to {:.1}°", worst.to_degrees()),
        );
    }
    egui::ScrollArea::vertical()
        .max_height(180.0)
        .show(ui, |ui| {
            let mut last = None;
            for e in &report.events {
                if last == Some((e.frame, e.joint)) {
                    continue;
                }
                last = Some((e.frame, e.joint));
                let kind = match e.kind {
                    LimitKind::Position => "range",
                    LimitKind::Velocity => "speed",
                    LimitKind::HeadCoupling => "coupling",
                    LimitKind::SelfCollision => "collision",
                };
                let text = format!(
                    "{:>7.2}s {} {kind}",
                    e.frame as f64 / fps,
                    UPPER_BODY[e.joint]
                );
                if ui.small_button(text).clicked() {
                    jump = Some(e.frame);
                }
            }
        });
    if let Some(frame) = jump {
        state.seek(frame as f64 / fps);
    }
}
