//! A teacher's authoring loop in the studio, driven headless: a lesson of three turns opened
//! and stepped through, a segment's words edited (speech and motion regenerate; undo and
//! redo), playback with the speech's clock (the frame follows the audio position), the
//! lesson saved with the edit, and the turn exported as the whole bundle.

use app::studio::Studio;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;

const LESSON: &str = r#"format = "rgvlmd-lesson"
version = 1
title = "Halves"

[[turn]]
learner = "um, I don't really get what a fraction is"

[[turn]]
script = [
  { act = "explain", text = "A fraction names equal parts of one whole." },
  { act = "checkin", text = "Does that make sense?" },
]

[[turn]]
learner = "two quarters make a half!"
"#;

fn harness() -> Harness<'static, Studio> {
    common::studio_harness([1280.0, 900.0], None)
}

fn settle(h: &mut Harness<'static, Studio>) {
    h.run_steps(1);
    h.state_mut().wait_for_generation();
    h.run_steps(3);
}

#[test]
fn a_lesson_is_stepped_through_edited_heard_saved_and_exported() {
    if !common::espeak_available("the studio's lesson") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let lesson = dir.path().join("halves.toml");
    std::fs::write(&lesson, LESSON).unwrap();
    let mut h = harness();
    h.state_mut().open_sound();
    let status = h.state().speech.status().to_string();
    assert!(
        h.state().speech.has_device() || status.contains("no audio device"),
        "{status}"
    );
    h.state_mut().open_any(lesson.clone());
    settle(&mut h);
    h.get_by_label_contains("turn 1 of 3");
    h.get_by_label_contains(&status);
    h.get_by_label("turn >").click();
    settle(&mut h);
    h.get_by_label_contains("turn 2 of 3");
    let plan = h.state().generated.as_ref().unwrap().plan.clone();
    assert_eq!(
        plan.speech,
        "A fraction names equal parts of one whole. Does that make sense?"
    );
    let before = h.state().loaded.clone().unwrap();

    // The second segment's words, typed into its box; released when the box lets go.
    let words_box = |n: &egui_kittest::kittest::AccessKitNode<'_>| {
        n.role() == egui::accesskit::Role::MultilineTextInput
            && n.value().as_deref() == Some("Does that make sense?")
    };
    h.get_by(words_box).focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_by(words_box)
        .type_text("Can you show me two quarters?");
    h.run_steps(1);
    h.key_press(egui::Key::Escape);
    settle(&mut h);
    let edited = h.state().generated.as_ref().unwrap().plan.clone();
    assert_eq!(
        edited.speech,
        "A fraction names equal parts of one whole. Can you show me two quarters?"
    );
    assert_eq!(edited.segments[1].act.name(), "checkin");
    let after = h.state().loaded.clone().unwrap();
    let (a, b) = (
        before.speech.as_ref().unwrap(),
        after.speech.as_ref().unwrap(),
    );
    assert_ne!(
        a.samples.len(),
        b.samples.len(),
        "the speech was synthesised anew"
    );
    assert!(
        !std::sync::Arc::ptr_eq(&before.clip, &after.clip),
        "new motion"
    );
    assert_eq!(
        after.clip.frame_count(),
        (b.duration() * after.clip.fps()).round() as usize,
        "the motion is as long as the new speech"
    );

    // Undo brings the words back, redo the edit.
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert_eq!(
        h.state().generated.as_ref().unwrap().plan.speech,
        plan.speech
    );
    h.get_by_label("Redo").click();
    settle(&mut h);
    assert_eq!(
        h.state().generated.as_ref().unwrap().plan.speech,
        edited.speech
    );

    // Play and pause: the frame shown is the speech clock's.
    // (The studio advances at most 0.1 s a frame, so the wall time is spread over frames.)
    h.get_by_label("Play").click();
    h.run_steps(1);
    for _ in 0..6 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.run_steps(1);
    }
    h.get_by_label("Pause").click();
    h.run_steps(1);
    let position = h.state().speech.position();
    let fps = h.state().loaded.as_ref().unwrap().clip.fps();
    assert!(position > 0.2, "playback ran: {position} s");
    let frame = h.state().frame() as f64;
    assert!(
        (position * fps - frame).abs() <= 1.0,
        "audio at {position:.3} s is frame {:.1}, the view shows frame {frame}",
        position * fps
    );
    h.run_steps(3);
    assert_eq!(
        h.state().speech.position(),
        position,
        "paused: the clock stands"
    );

    // The lesson saved keeps the edit as the turn's script.
    h.get_by_label("Save lesson").click();
    h.run_steps(1);
    let saved = engine::pipeline::lesson::read_lesson(&lesson).unwrap();
    assert_eq!(saved.turns.len(), 3);
    assert_eq!(saved.turns[1].plan.as_ref().unwrap().speech, edited.speech);
    assert_eq!(
        saved.turns[0].learner,
        "um, I don't really get what a fraction is"
    );

    // The export holds the whole bundle of the turn on screen.
    let out = dir.path().join("export");
    let written = h.state_mut().export(&out).unwrap();
    for file in [
        "plan.json",
        "speech.wav",
        "gesture.bvh",
        "nao.json",
        "choregraphe/behavior_1/behavior.xar",
        "choregraphe/behavior_1/speech.wav",
        "screenshot.png",
    ] {
        assert!(out.join(file).is_file(), "no {file}: {written:?}");
    }
    let exported: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(exported["speech"], edited.speech.as_str());
    let speech = engine::speech::read_wav(&out.join("speech.wav")).unwrap();
    assert_eq!(speech.samples.len(), b.samples.len());
    if app::render::video::ffmpeg_available() || std::env::var_os("CI").is_some() {
        let streams = common::probe_streams(&out.join("preview.mp4")).unwrap();
        assert_eq!(streams.len(), 2, "{streams:?}");
    }
}

#[test]
fn the_studio_plays_a_lesson_turn_on_the_robot_through_the_delivery_library() {
    if !common::espeak_available("the studio's robot row") {
        return;
    }
    let Some(python) = common::python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = common::start_standin(&python, dir.path());
    let lesson = dir.path().join("halves.toml");
    std::fs::write(&lesson, LESSON).unwrap();
    let mut h = harness();
    h.state_mut().open_any(lesson);
    settle(&mut h);
    h.get_by_label("turn >").click();
    settle(&mut h);
    h.get_by_label_contains("turn 2 of 3");
    let speech = h.state().generated.as_ref().unwrap().plan.speech.clone();
    h.state_mut().robot.address = standin.url.clone();
    h.state_mut().play_on_robot();
    assert!(
        !h.state().robot_settings_editable(),
        "the session is lent to the delivery"
    );
    let report = h.state_mut().wait_for_robot();
    assert!(
        report.iter().any(|l| l.starts_with("play: delivered")),
        "{report:?}"
    );
    assert!(
        report.iter().any(|l| l.contains("first window")),
        "{report:?}"
    );
    let calls = common::calls_of(&standin);
    let said: Vec<&serde_json::Value> = calls
        .iter()
        .filter(|c| c["service"] == "ALTextToSpeech" && c["method"] == "say")
        .collect();
    assert_eq!(said.len(), 1, "{calls:?}");
    assert_eq!(said[0]["args"][0], speech.as_str(), "the turn's own words");
    let windows = calls
        .iter()
        .filter(|c| c["method"] == "angleInterpolation" && c["args"][2][0].is_array())
        .count();
    assert!(
        windows >= 1,
        "the motion went out window by window: {calls:?}"
    );
    // The session is back: the next turn generates.
    assert!(h.state().robot_settings_editable());
    h.get_by_label("turn >").click();
    settle(&mut h);
    h.get_by_label_contains("turn 3 of 3");
}
