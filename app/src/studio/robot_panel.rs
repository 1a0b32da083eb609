//! The robot row: what is on screen delivered to NAO through the engine's delivery library.
//! A dry run lists the calls that play the clip on screen (nothing connects); "Play on robot"
//! delivers a generated turn, speech and motion, or a file's clip, through the qi runner
//! (`robot`).

use engine::delivery::{
    Finish, Message, Recorder, Sink as _, TurnDelivery, Voice, trajectory_messages,
};

use super::state::{SessionPlace, State};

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

/// Sends what is on screen to the robot, on its own thread: the turn the session generated
/// (its speech and its motion, streamed as `rgvlmd play` streams it; the session is lent to
/// the delivery and regenerations wait for it), or a file's clip as it is.
pub fn play(state: &mut State) {
    let address = state.robot.address.trim().to_string();
    let generated = state.loaded.as_ref().is_some_and(|l| l.generated);
    if !generated {
        match messages(state, &address) {
            Ok(m) => state.robot.start(address, m),
            Err(e) => state.robot.report = vec![format!("not delivered: {e}")],
        }
        return;
    }
    let lent = SessionPlace::Lent(Box::new(state.robot_settings()));
    let session = match std::mem::replace(&mut state.session, lent) {
        SessionPlace::Home(session) => session,
        away => {
            state.session = away;
            state.robot.report = vec!["not delivered: wait for the generation to finish".into()];
            return;
        }
    };
    // The turn is spoken as it was generated: by its recording when it had one.
    let shown = state.shown_settings.as_ref().unwrap_or(&state.generation);
    let recorded = shown
        .settings
        .overrides
        .recording
        .as_ref()
        .map(|r| r.path.clone());
    let turn = TurnDelivery {
        voice: if recorded.is_some() {
            Voice::Recorded
        } else {
            Voice::Robot
        },
        recorded,
        save: None,
    };
    state.robot.start_turn(address, session, turn);
}

/// Draws the robot row: the address, the dry run, the delivery, and what they reported.
pub fn robot_ui(state: &mut State, ui: &mut egui::Ui) {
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
            .on_hover_text(
                "send what is on screen to NAO through the qi runner: a generated turn speaks and moves; a file's clip moves",
            )
            .clicked()
        {
            play(state);
        }
    });
    for line in &state.robot.report {
        ui.small(line);
    }
}
