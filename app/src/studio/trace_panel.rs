//! The trace window: valence, arousal, their smoothed values and trends and the decided act
//! over the sentences of a trace, with axes and a legend; pointing at a sentence shows its values
//! and the rule that fired. The policy panel's threshold sliders re-decide it every frame they
//! move; the thresholds can be saved as a `policy.toml`.

use egui::{Color32, Pos2, Rect, Stroke, pos2, vec2};
use engine::acts::TeachingAct;
use engine::policy::Decision;

use super::state::State;

/// A colour per act, in [`TeachingAct::ALL`] order.
pub const ACT_COLOURS: [Color32; 8] = [
    Color32::from_rgb(76, 114, 176),
    Color32::from_rgb(221, 132, 82),
    Color32::from_rgb(85, 168, 104),
    Color32::from_rgb(196, 78, 82),
    Color32::from_rgb(129, 114, 179),
    Color32::from_rgb(147, 120, 96),
    Color32::from_rgb(218, 139, 195),
    Color32::from_rgb(140, 140, 140),
];

/// The lines plotted: name, colour and how to read it from a sample and its decision.
type Series = (&'static str, Color32, fn(&Sample) -> f64);

/// One sentence of the trace as plotted.
struct Sample<'a> {
    valence: f64,
    arousal: f64,
    decision: &'a Decision,
}

const SERIES: [Series; 6] = [
    ("valence", Color32::from_rgb(60, 90, 200), |s| s.valence),
    ("arousal", Color32::from_rgb(230, 120, 20), |s| s.arousal),
    ("valence, smoothed", Color32::from_rgb(150, 180, 255), |s| {
        s.decision.state.valence
    }),
    ("arousal, smoothed", Color32::from_rgb(255, 200, 130), |s| {
        s.decision.state.arousal
    }),
    ("valence trend x5", Color32::from_rgb(40, 150, 60), |s| {
        5.0 * s.decision.state.valence_trend
    }),
    ("arousal trend x5", Color32::from_rgb(190, 40, 40), |s| {
        5.0 * s.decision.state.arousal_trend
    }),
];

/// Draws the trace window while a trace is open.
pub fn trace_ui(state: &mut State, ctx: &egui::Context) {
    let mut open = state.trace.is_some();
    if !open {
        return;
    }
    egui::Window::new("Affect trace")
        .open(&mut open)
        .default_size([720.0, 380.0])
        .show(ctx, |ui| trace_contents(state, ui));
    if !open {
        state.trace = None;
    }
}

fn trace_contents(state: &mut State, ui: &mut egui::Ui) {
    let thresholds = state.generation.settings.thresholds.clone();
    let Some(trace) = state.trace.as_mut() else {
        return;
    };
    let name = trace.path.file_name().map_or_else(
        || trace.path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    ui.label(format!(
        "{name}: {} sentences; the policy panel's thresholds re-decide it",
        trace.samples.len()
    ))
    .on_hover_text(trace.path.display().to_string());
    let shares = trace.shares(&thresholds);
    ui.horizontal_wrapped(|ui| {
        for (k, act) in TeachingAct::ALL.iter().enumerate() {
            ui.colored_label(
                ACT_COLOURS[k],
                format!("{} {:.0}%", act.name(), shares[k] * 100.0),
            );
        }
    });
    let samples: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .map(|s| (s.valence, s.arousal))
        .collect();
    let decisions = trace.decisions(&thresholds).to_vec();
    let rows: Vec<Sample> = samples
        .iter()
        .zip(&decisions)
        .map(|(&(valence, arousal), decision)| Sample {
            valence,
            arousal,
            decision,
        })
        .collect();
    ui.horizontal_wrapped(|ui| {
        for (name, colour, _) in SERIES {
            ui.colored_label(colour, format!("— {name}"));
        }
    });
    let under_pointer = plot(ui, &rows);
    ui.small(
        under_pointer
            .unwrap_or_else(|| "point at a sentence for its values, act and rule".to_string()),
    );
    save_row(state, ui);
}

/// The plot: value axis -1 to 1, one x step per sentence, the act band below; returns what
/// the sentence under the pointer is.
fn plot(ui: &mut egui::Ui, rows: &[Sample]) -> Option<String> {
    let width = ui.available_width().max(200.0);
    let (response, painter) = ui.allocate_painter(vec2(width, 240.0), egui::Sense::hover());
    let outer = response.rect;
    let area = Rect::from_min_max(outer.min + vec2(34.0, 6.0), outer.max - vec2(8.0, 46.0));
    let band = Rect::from_min_max(
        pos2(area.left(), area.bottom() + 4.0),
        pos2(area.right(), area.bottom() + 18.0),
    );
    let n = rows.len().max(2);
    let x = |i: usize| area.left() + area.width() * i as f32 / (n - 1) as f32;
    let y = |v: f64| area.center().y - area.height() / 2.0 * v.clamp(-1.0, 1.0) as f32;
    let axis = ui.visuals().weak_text_color();
    let font = egui::FontId::proportional(10.0);
    for v in [-1.0, -0.5, 0.0, 0.5, 1.0] {
        painter.line_segment(
            [pos2(area.left(), y(v)), pos2(area.right(), y(v))],
            Stroke::new(if v == 0.0 { 1.0 } else { 0.3 }, axis),
        );
        painter.text(
            pos2(area.left() - 4.0, y(v)),
            egui::Align2::RIGHT_CENTER,
            format!("{v:+.1}"),
            font.clone(),
            axis,
        );
    }
    let ticks = (n / 10).max(1);
    for i in (0..rows.len()).step_by(ticks) {
        painter.text(
            pos2(x(i), band.bottom() + 2.0),
            egui::Align2::CENTER_TOP,
            i.to_string(),
            font.clone(),
            axis,
        );
    }
    painter.text(
        pos2(area.center().x, outer.bottom()),
        egui::Align2::CENTER_BOTTOM,
        "sentence (the band: the decided act)",
        font.clone(),
        axis,
    );
    for (_, colour, value) in SERIES {
        let points: Vec<Pos2> = rows
            .iter()
            .enumerate()
            .map(|(i, s)| pos2(x(i), y(value(s))))
            .collect();
        painter.add(egui::Shape::line(points, Stroke::new(1.5, colour)));
    }
    let step = area.width() / (n - 1) as f32;
    for (i, s) in rows.iter().enumerate() {
        let cell = Rect::from_center_size(
            pos2(x(i), band.center().y),
            vec2(step.max(1.0), band.height()),
        )
        .intersect(band);
        painter.rect_filled(cell, 0.0, ACT_COLOURS[s.decision.act.index()]);
    }
    hover(ui, &response, &painter, rows, (area, band), x)
}

/// A marker at the sentence under the pointer, and its values, act and rule.
fn hover(
    ui: &egui::Ui,
    response: &egui::Response,
    painter: &egui::Painter,
    rows: &[Sample],
    (area, band): (Rect, Rect),
    x: impl Fn(usize) -> f32,
) -> Option<String> {
    let pointer = response.hover_pos()?;
    if rows.is_empty() {
        return None;
    }
    let n = rows.len().max(2);
    let t = ((pointer.x - area.left()) / area.width()).clamp(0.0, 1.0);
    let i = ((t * (n - 1) as f32).round() as usize).min(rows.len() - 1);
    painter.line_segment(
        [pos2(x(i), area.top()), pos2(x(i), band.bottom())],
        Stroke::new(1.0, ui.visuals().strong_text_color()),
    );
    let s = &rows[i];
    let d = s.decision;
    Some(format!(
        "sentence {i}: valence {:+.2}, arousal {:.2}; smoothed {:+.2} / {:.2}, trends {:+.3} / {:+.3}, confidence {:.2}\nact {}: {}: {}",
        s.valence,
        s.arousal,
        d.state.valence,
        d.state.arousal,
        d.state.valence_trend,
        d.state.arousal_trend,
        d.state.confidence,
        d.act.name(),
        d.rule,
        d.reason
    ))
}

/// The path and the button that save the thresholds as a `policy.toml`.
fn save_row(state: &mut State, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        let label = ui.label("save thresholds to");
        ui.add(egui::TextEdit::singleline(&mut state.policy_path).desired_width(200.0))
            .labelled_by(label.id);
        if ui.button("Save policy.toml").clicked() {
            state.save_policy();
        }
    });
    if let Some(status) = &state.policy_status {
        ui.small(status);
    }
}
