//! The studio driven headless (egui_kittest with wgpu on Mesa's CPU Vulkan driver): it opens the
//! bundled capture, shows it side by side with NAO, plays, steps, regenerates in the background
//! and reports bad input in the window. The window snapshot is a golden in `screenshots/`
//! (`UPDATE_SNAPSHOTS=1` rewrites it).

use std::path::{Path, PathBuf};

use app::studio::Studio;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

mod common;
use common::{drag, snapshot};

fn sample() -> PathBuf {
    common::sample_bvh()
}

fn harness(file: Option<PathBuf>) -> Harness<'static, Studio> {
    common::studio_harness([1280.0, 760.0], file)
}

#[test]
fn studio_window_matches_its_golden() {
    let mut h = harness(Some(sample()));
    assert!(
        h.state().loaded.is_some(),
        "the clip must be loaded: {:?}",
        h.state().message
    );
    h.get_by_label_contains("mocapbank | 19 joints | 455 frames");
    h.get_by_label_contains("HeadPitch:");
    snapshot(&mut h, "studio");
}

#[test]
fn play_pause_and_frame_steps_move_the_timeline() {
    let mut h = harness(Some(sample()));
    h.get_by_label("frame >").click();
    h.run_steps(2);
    assert_eq!(h.state().frame(), 1);
    h.get_by_label("Play").click();
    h.run_steps(1);
    assert!(h.state().playing);
    std::thread::sleep(std::time::Duration::from_millis(120));
    h.run_steps(2);
    assert!(h.state().frame() > 1, "playback must advance the frame");
    h.get_by_label("Pause").click();
    h.run_steps(1);
    assert!(!h.state().playing);
}

#[test]
fn regeneration_runs_in_the_background_and_keeps_the_old_result() {
    let mut h = harness(Some(sample()));
    let before = h.state().loaded.as_ref().unwrap().result.clone();
    let mut config = h.state().retarget_config().clone();
    config.speed_fraction = 0.2;
    h.state_mut().set_retarget_config(config);
    h.state_mut().regenerate();
    assert!(h.state().busy());
    assert!(
        h.state().loaded.is_some(),
        "the previous result stays on screen"
    );
    h.state_mut().wait_for_job();
    h.run_steps(1);
    let after = h.state().loaded.as_ref().unwrap().result.clone();
    assert!(
        after.report.events.len() > before.report.events.len(),
        "a lower velocity budget binds more often"
    );
    assert_eq!(after.trajectory.speed_fraction(), 0.2);
}

#[test]
fn bad_input_is_shown_in_the_window() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.bvh");
    std::fs::write(&broken, "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0\n}\n").unwrap();
    let mut h = harness(Some(broken));
    assert!(h.state().loaded.is_none());
    h.get_by_label_contains("broken.bvh: line 5");

    let unknown = dir.path().join("unknown.bvh");
    std::fs::write(&unknown, "HIERARCHY\nROOT root\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n").unwrap();
    h.state_mut().open(unknown);
    h.state_mut().wait_for_job();
    h.run_steps(2);
    h.get_by_label_contains("matches no known family");

    h.state_mut().load_urdf(Path::new("/no/such/robot.urdf"));
    h.run_steps(2);
    h.get_by_label_contains("robot not changed: /no/such/robot.urdf");

    h.state_mut().open(PathBuf::from("/no/such/file.bvh"));
    h.state_mut().wait_for_job();
    h.run_steps(2);
    h.get_by_label_contains("/no/such/file.bvh");
}

#[test]
fn the_file_dialog_browses_folders_and_opens_a_bvh() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("takes")).unwrap();
    std::fs::copy(sample(), dir.path().join("takes/wave.bvh")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not motion").unwrap();
    let mut h = harness(None);
    h.get_by_label("Browse...").click();
    h.run_steps(2);
    // The dialog starts in the working directory; type the temporary folder instead.
    h.state_mut().open_dialog_at(dir.path());
    h.run_steps(2);
    assert!(
        h.query_by_label_contains("notes.txt").is_none(),
        "only folders and .bvh files are listed"
    );
    h.get_by_label("[folder] takes").click();
    h.run_steps(2);
    h.get_by_label("wave.bvh").click();
    h.run_steps(2);
    h.state_mut().wait_for_job();
    h.run_steps(2);
    let loaded = h
        .state()
        .loaded
        .as_ref()
        .expect("the chosen file is opened");
    assert!(loaded.path.ends_with("takes/wave.bvh"));
}

#[test]
fn the_policy_panel_follows_the_affect_and_the_thresholds() {
    let mut h = harness(None);
    // Neutral valence with moderate arousal (0.3): explain.
    h.get_by_label_contains("act: explain");
    h.state_mut().generation.set_sliders((-0.6, 0.8));
    h.run_steps(2);
    h.get_by_label_contains("act: slow_down");
    h.state_mut().generation.set_sliders((0.3, 0.3));
    h.run_steps(2);
    h.get_by_label_contains("act: praise");
    // Raising the praise threshold above the learner's valence changes the decision.
    h.state_mut()
        .generation
        .settings
        .thresholds
        .positive_valence = 0.5;
    h.run_steps(2);
    h.get_by_label_contains("act: explain");
}

#[test]
fn releasing_the_valence_slider_regenerates_a_new_act_and_motion() {
    let mut h = harness(None);
    {
        let studio = h.state_mut();
        studio.generation.settings.sample.steps = 4;
        studio.generation.use_sliders(true);
        studio.generation.set_sliders((-0.6, 0.8));
        studio.request_generation();
        studio.wait_for_generation();
    }
    h.run_steps(2);
    let first = h.state().generated.clone().expect("a first gesture");
    assert_eq!(first.decision.act, engine::acts::TeachingAct::SlowDown);
    assert_eq!(
        h.state().retargetings(),
        1,
        "the first gesture, retargeted once"
    );
    let first_clip = h.state().loaded.as_ref().unwrap().clip.clone();
    h.get_by_label_contains("act: slow_down (regulation");

    // Drag the valence slider's handle to the far right with the mouse and let go: the act
    // and the motion change, and the old motion stays on screen until the new one is ready.
    // The slider's rail is the widest of the nodes labelled "valence" (the number box beside
    // it carries the label too).
    let rail = h
        .get_all_by_label("valence")
        .map(|n| n.rect())
        .max_by(|a, b| a.width().total_cmp(&b.width()))
        .expect("the valence slider");
    let from = egui::pos2(rail.left() + 0.2 * rail.width(), rail.center().y);
    let to = egui::pos2(rail.right() + 40.0, rail.center().y);
    drag(&mut h, from, to);
    let affect = h.state().generation.settings.overrides.affect;
    assert!(
        affect.is_some_and(|a| a.valence > 0.9),
        "the dragged slider drives the affect: {affect:?}"
    );
    assert!(h.state().generating(), "the release asks for new motion");
    assert!(h.state().loaded.is_some());
    h.state_mut().wait_for_generation();
    h.run_steps(2);
    let second = h.state().generated.clone().expect("a second gesture");
    assert_ne!(second.decision.act, first.decision.act);
    let second_clip = h.state().loaded.as_ref().unwrap().clip.clone();
    assert_ne!(
        second_clip.values(),
        first_clip.values(),
        "the motion changed"
    );
    h.get_by_label_contains(&format!(
        "act: {} ({}",
        second.decision.act.name(),
        second.decision.rule
    ));
    assert!(h.state().last_regeneration.is_some());
    assert_eq!(
        h.state().retargetings(),
        2,
        "the release retargeted the new gesture once (by the session, not again by the studio)"
    );

    // A retargeting change on the generated gesture reruns the session's retarget stage, once.
    let mut config = h.state().retarget_config().clone();
    config.speed_fraction = 0.3;
    h.state_mut().set_retarget_config(config);
    h.state_mut().regenerate();
    h.state_mut().wait_for_generation();
    h.run_steps(2);
    assert_eq!(h.state().retargetings(), 3);
    let loaded = h.state().loaded.as_ref().unwrap();
    assert!(loaded.generated);
    assert_eq!(
        loaded.clip.values(),
        second_clip.values(),
        "the same motion"
    );
    assert_eq!(loaded.result.trajectory.speed_fraction(), 0.3);
    let loaded_duration = loaded.clip.duration();
    h.get_by_label_contains("ran: retarget ");

    // Export writes the plan, the speech, the BVH, the NAO files, a screenshot and the preview
    // video with the speech in it.
    let dir = tempfile::tempdir().unwrap();
    let files = h.state_mut().export(dir.path()).expect("export");
    for name in [
        "plan.json",
        "speech.wav",
        "gesture.bvh",
        "nao.json",
        "nao_bezier.json",
        "nao.py",
        "screenshot.png",
        "choregraphe/gesture.pml",
        "choregraphe/behavior_1/behavior.xar",
        "choregraphe/behavior_1/speech.wav",
    ] {
        assert!(
            files.iter().any(|f| f.ends_with(name)) && dir.path().join(name).is_file(),
            "{name} missing from {files:?}"
        );
    }
    let plan = std::fs::read_to_string(dir.path().join("plan.json")).unwrap();
    engine::reasoning::Plan::from_json(&plan, "plan.json").expect("the exported plan reads back");
    let speech = engine::speech::read_wav(&dir.path().join("speech.wav")).unwrap();
    assert!(
        (speech.duration() - loaded_duration).abs() < 0.1,
        "the speech lasts as long as the gesture"
    );
    if let Some(streams) = common::probe_streams(&dir.path().join("preview.mp4")) {
        let kinds: Vec<&str> = streams.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(kinds, ["video", "audio"], "{streams:?}");
    }
}

#[test]
fn the_robot_rows_dry_run_lists_the_calls_that_play_the_clip_on_screen() {
    let mut empty = harness(None);
    let refused = empty.state_mut().dry_run_on_robot().unwrap_err();
    assert!(refused.contains("nothing to deliver"), "{refused}");

    let mut h = harness(Some(sample()));
    let keys = h
        .state()
        .loaded
        .as_ref()
        .unwrap()
        .result
        .trajectory
        .times()
        .len();
    let calls = h
        .state_mut()
        .dry_run_on_robot()
        .expect("the sample is safe for NAO");
    assert_eq!(calls.len(), 3, "{calls:?}");
    assert!(
        calls[0].starts_with("begin: 14 joints stiff, eased to the start posture"),
        "{calls:?}"
    );
    assert!(
        calls[1].contains(&format!("ALMotion.angleInterpolation({keys} keys over")),
        "{calls:?}"
    );
    assert!(calls[2].starts_with("end"), "{calls:?}");
    // The button shows the same lines in the window.
    h.get_by_label("Dry run").click();
    h.run_steps(2);
    h.get_by_label_contains(&format!("({keys} keys over"));
}
