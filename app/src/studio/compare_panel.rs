//! The A/B panel: side B's model and scales, the swap, what each side's gesture shows (the act
//! recogniser's verdict, its statistics per act, the safety layer's report), and export of
//! both; and the two sides' names over the viewport.

use std::path::PathBuf;

use super::compare::Side;
use super::state::State;
use super::widgets::released;

/// Draws the A/B panel.
pub fn compare_ui(state: &mut State, ui: &mut egui::Ui) {
    ui.heading("A/B comparison");
    let mut on = state.compare.is_some();
    if ui
        .checkbox(&mut on, "compare A with B (same plan, speech and seed)")
        .changed()
    {
        state.set_comparing(on);
    }
    if state.compare.is_none() {
        return;
    }
    if b_settings_ui(state, ui) {
        state.request_generation();
    }
    ui.horizontal(|ui| {
        if ui.button("Swap A/B (X)").clicked() {
            state.swap_ab();
        }
        let mut human = state.ab_show_human;
        if ui.checkbox(&mut human, "show skeletons").changed() {
            state.ab_show_human = human;
            state.cameras = None;
        }
    });
    let Some(comparison) = state.comparison.clone() else {
        if state.generating() {
            ui.spinner();
        }
        return;
    };
    for side in &comparison.sides {
        side_ui(side, ui);
    }
    ui.horizontal(|ui| {
        if ui.button("Export A and B").clicked() {
            let dir = PathBuf::from(state.export_dir.trim());
            state.export_status = Some(match state.export_comparison(&dir) {
                Ok(files) => format!("exported {} files to {}/A and B", files, dir.display()),
                Err(e) => format!("not exported: {e}"),
            });
        }
    });
}

/// B's model menu and the scales its model has; returns whether one was changed.
fn b_settings_ui(state: &mut State, ui: &mut egui::Ui) -> bool {
    let names: Vec<String> = state.models.iter().map(|m| m.name.clone()).collect();
    let Some(compare) = state.compare.as_mut() else {
        return false;
    };
    let mut changed = false;
    egui::ComboBox::from_label("B model")
        .selected_text(names.get(compare.model).cloned().unwrap_or_default())
        .show_ui(ui, |ui| {
            for (i, name) in names.iter().enumerate() {
                changed |= ui
                    .selectable_value(&mut compare.model, i, name.as_str())
                    .clicked();
            }
        });
    let entry = &state.models[compare.model.min(state.models.len() - 1)];
    let o = &mut compare.sample;
    match entry.scale_labels() {
        Some([clip, frame]) => {
            match entry.distilled_guidance {
                Some(w) => {
                    ui.small(format!("B guidance {w}: distilled into B's model"));
                }
                None => {
                    let slider = egui::Slider::new(&mut o.guidance, 1.0..=8.0).text("B guidance");
                    changed |= released(&ui.add(slider));
                }
            }
            let mut c = o.lambda_c.unwrap_or(1.0);
            let mut f = o.lambda_f.unwrap_or(1.0);
            let rc = ui.add(egui::Slider::new(&mut c, 0.0..=3.0).text(format!("B {clip}")));
            let rf = ui.add(egui::Slider::new(&mut f, 0.0..=3.0).text(format!("B {frame}")));
            if rc.changed() {
                o.lambda_c = Some(c);
            }
            if rf.changed() {
                o.lambda_f = Some(f);
            }
            changed |= released(&rc) | released(&rf);
        }
        None => {
            ui.small("B's model takes no act: no conditioning scales");
        }
    }
    changed |= released(&ui.add(egui::Slider::new(&mut o.steps, 1..=50).text("B DDIM steps")));
    changed
}

/// One side's verdict, statistics and safety report.
fn side_ui(side: &Side, ui: &mut egui::Ui) {
    ui.strong(&side.label);
    ui.small(&side.verdict);
    let s = &side.stats;
    ui.small(format!(
        "amplitude {:.4}, velocity {:.3}, jerk {:.1}, range {:.3}",
        s.amplitude, s.velocity, s.jerk, s.range
    ));
    for (act, s) in &side.per_act {
        ui.small(format!(
            "  {}: velocity {:.3}, jerk {:.1}, range {:.3} ({} frames)",
            act.name(),
            s.velocity,
            s.jerk,
            s.range,
            s.frames
        ));
    }
    ui.small(&side.safety);
}

/// "A: model" and "B: model" over the two halves of the viewport, while the A/B view is on.
pub fn side_labels(state: &State, ui: &egui::Ui) {
    let Some(comparison) = state.shown_comparison() else {
        return;
    };
    let rect = ui.min_rect();
    let painter = ui.painter();
    for (i, side) in comparison.sides.iter().enumerate() {
        let at = egui::pos2(
            rect.left() + rect.width() * 0.5 * i as f32 + 8.0,
            rect.top() + 6.0,
        );
        painter.text(
            at,
            egui::Align2::LEFT_TOP,
            &side.label,
            egui::FontId::proportional(15.0),
            ui.visuals().strong_text_color(),
        );
    }
}
