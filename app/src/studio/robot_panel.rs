//! The robot row: the clip on screen delivered to NAO through the engine's delivery library.
//! A dry run lists the calls the robot would get (nothing connects); "Play on robot" sends
//! them through the qi runner (`robot`).

use engine::delivery::{Finish, Message, Recorder, Sink as _, trajectory_messages};

use super::state::State;

/// The messages that play the clip on screen on the robot at `address`, after the safety check.
fn messages(state: &State, address: &str) -> Result<Vec<Message>, String> {
    let loaded = state
        .loaded
        .as_ref()
        .ok_or("nothing to deliver: open or generate a clip first")?;
    trajectory_messages(
        address,
        state.nao(),
        &loaded.result.trajectory,
        Finish::Previous,
    )
    .map_err(|e| e.to_string())
}

/// A dry run of the clip on screen: every call the robot would get, one line each; nothing
/// connects.
pub fn dry_run(state: &State, address: &str) -> Result<Vec<String>, String> {
    let mut recorder = Recorder::default();
    for m in messages(state, address)? {
        recorder.send(&m).map_err(|e| e.to_string())?;
    }
    Ok(recorder.messages.iter().map(Message::describe).collect())
}

/// Sends the clip on screen to the robot through the qi runner, on its own thread.
fn play(state: &mut State) {
    let address = state.robot.address.trim().to_string();
    match messages(state, &address) {
        Ok(m) => state.robot.start(address, m),
        Err(e) => state.robot.report = vec![format!("not delivered: {e}")],
    }
}

/// Draws the robot row: the address, the dry run, the delivery, and what they reported.
pub fn robot_ui(state: &mut State, ui: &mut egui::Ui) {
    state.robot.pump();
    ui.heading("Robot");
    ui.horizontal(|ui| {
        let label = ui.label("address");
        ui.add(egui::TextEdit::singleline(&mut state.robot.address).desired_width(150.0))
            .labelled_by(label.id);
    });
    ui.horizontal(|ui| {
        if ui
            .button("Dry run")
            .on_hover_text("list the calls the robot would get; nothing connects")
            .clicked()
        {
            let address = state.robot.address.trim().to_string();
            state.robot.report = dry_run(state, &address).unwrap_or_else(|e| vec![e]);
        }
        let idle = !state.robot.busy();
        if ui
            .add_enabled(idle, egui::Button::new("Play on robot"))
            .on_hover_text("send the clip on screen to NAO through the qi runner")
            .clicked()
        {
            play(state);
        }
    });
    for line in &state.robot.report {
        ui.small(line);
    }
}
