//! The studio as a research bench: any model (the shipped FiLM model's own scale sliders
//! regenerate its motion), an A/B comparison of two models on the same plan, speech and seed,
//! a valence/arousal trace re-decided by the threshold sliders and saved as the `policy.toml`
//! that `rgvlmd policy run` reads, and bad models and traces refused with the reason.

mod common;

use std::path::{Path, PathBuf};

use app::studio::{State, Studio};
use common::{drag, rgvlmd, rrd_entity_paths, snapshot};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use engine::diffusion::{RapidMotion, SHIPPED_MODELS, default_device};

fn harness() -> Harness<'static, Studio> {
    common::studio_harness([1280.0, 900.0], None)
}

/// Drags the handle of the widest slider whose label contains `label` from 20% to 90% of its
/// rail with the mouse, and lets go.
fn drag_slider(h: &mut Harness<'static, Studio>, label: &str) {
    let rail = h
        .get_all_by_label_contains(label)
        .map(|n| n.rect())
        .max_by(|a, b| a.width().total_cmp(&b.width()))
        .unwrap_or_else(|| panic!("a slider labelled {label:?}"));
    let from = egui::pos2(rail.left() + 0.2 * rail.width(), rail.center().y);
    let to = egui::pos2(rail.left() + 0.9 * rail.width(), rail.center().y);
    drag(h, from, to);
}

/// The shipped FiLM model written to a file of its own, as a user would have it.
fn film_file(dir: &Path) -> PathBuf {
    let (name, bytes) = SHIPPED_MODELS[1];
    assert_eq!(name, "FiLM");
    let path = dir.join("film.safetensors");
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn a_film_model_shows_its_own_scales_regenerates_and_compares_with_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let film = film_file(dir.path());
    let mut h = harness();
    h.state_mut().generation.settings.sample.steps = 4;
    h.state_mut().path_input = film.display().to_string();
    h.run_steps(1);
    h.get_by_label("Open").click();
    h.run_steps(1);
    h.state_mut().wait_for_generation();
    h.run_steps(3);
    assert_eq!(h.state().model_entry().name, "film.safetensors");
    let first = h.state().loaded.as_ref().expect("FiLM motion").clip.clone();
    assert!(
        h.query_by_label_contains("lambda_c (clip act)").is_none(),
        "no additive scales for a FiLM model"
    );
    drag_slider(&mut h, "FiLM scale, clip act");
    assert!(h.state().generating(), "the release asks for new motion");
    h.state_mut().wait_for_generation();
    h.run_steps(3);
    let second = h.state().loaded.as_ref().unwrap().clip.clone();
    assert!(h.state().generation.settings.sample.lambda_c.unwrap() > 2.0);
    assert_ne!(
        first.values(),
        second.values(),
        "the FiLM scale changed the motion"
    );

    // A/B: B is the next model of the menu, the embedded default, on the same turn.
    h.get_by_label_contains("compare A with B").click();
    h.run_steps(1);
    h.state_mut().wait_for_generation();
    h.run_steps(3);
    let comparison = h.state().shown_comparison().expect("two sides").clone();
    let [a, b] = &comparison.sides;
    assert_eq!(a.label, "A: film.safetensors");
    assert_eq!(b.label, "B: default (additive)");
    assert_eq!(
        a.clip.frame_count(),
        b.clip.frame_count(),
        "the same speech"
    );
    assert_ne!(a.stats, b.stats, "two models, two gestures");
    for side in [a, b] {
        assert!(side.verdict.contains("asked for"), "{}", side.verdict);
        assert!(side.safety.contains("least clearance"), "{}", side.safety);
        h.get_by_label_contains(&side.verdict);
    }
    assert_eq!(h.state_mut().views().len(), 2, "the two NAOs side by side");
    // The golden of the A/B view, without what differs between runs: the file box (it shows
    // the temporary folder) and the measured release-to-motion time.
    h.state_mut().path_input.clear();
    h.state_mut().last_regeneration = None;
    h.run_steps(2);
    snapshot(&mut h, "studio_ab");

    // The swap key exchanges the sides and the models they are generated with.
    h.key_press(egui::Key::X);
    h.run_steps(2);
    let swapped = h.state().shown_comparison().unwrap();
    assert_eq!(swapped.sides[0].label, "B: default (additive)");
    assert_eq!(h.state().model_entry().name, "default (additive)");
    let out = dir.path().join("ab");
    let files = h.state().export_comparison(&out).expect("export");
    assert!(files >= 4, "{files}");
    for side in ["A", "B"] {
        assert!(out.join(side).join("gesture.bvh").is_file(), "{side}");
    }

    // The pair and a trace go into one rerun recording.
    let csv = dir.path().join("session.csv");
    write_trace(&csv, 30);
    h.state_mut().open_any(csv);
    let rrd = dir.path().join("session.rrd");
    h.state_mut().record_session(&rrd).expect("recorded");
    let Some(paths) = rrd_entity_paths(&rrd) else {
        return;
    };
    for expected in [
        "/ab/A/summary",
        "/ab/B/summary",
        "/ab/A/nao/HeadYaw",
        "/ab/B/nao/RElbowRoll",
        "/trace/valence",
        "/trace/arousal_smoothed",
        "/trace/act",
    ] {
        assert!(
            paths.lines().any(|l| l.trim() == expected),
            "{expected} not in the recording:\n{paths}"
        );
    }
}

#[test]
fn the_shipped_none_model_generates_without_act_controls() {
    let mut h = harness();
    h.state_mut().generation.settings.sample.steps = 4;
    let index = SHIPPED_MODELS
        .iter()
        .position(|(name, _)| name.starts_with("none"))
        .expect("the none model ships");
    h.state_mut().select_model(index);
    h.run_steps(1);
    h.state_mut().wait_for_generation();
    h.run_steps(3);
    assert!(h.state().model_entry().name.starts_with("none"));
    assert!(h.state().loaded.as_ref().is_some_and(|l| l.generated));
    h.get_by_label_contains("this model takes no act");
    assert!(
        h.query_by_label("guidance").is_none(),
        "no guidance slider for the none model"
    );
    for hidden in ["lambda_c (clip act)", "FiLM scale"] {
        assert!(
            h.query_by_label_contains(hidden).is_none(),
            "no {hidden} slider for the none model"
        );
    }
}

/// A trace CSV of `n` sentences that wanders over the valence/arousal plane.
fn write_trace(path: &Path, n: usize) {
    let mut text = String::from("valence,arousal,confidence\n");
    for i in 0..n {
        let t = i as f64 * 0.21;
        text.push_str(&format!(
            "{:.3},{:.3},{:.2}\n",
            0.8 * t.sin(),
            0.5 + 0.45 * (0.7 * t).cos(),
            0.6 + 0.35 * (1.3 * t).sin()
        ));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_trace_is_re_decided_by_the_thresholds_and_its_saved_policy_decides_the_same_in_policy_run() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("session.csv");
    write_trace(&csv, 200);
    let mut state = State::new();
    state.open_any(csv.clone());
    assert_eq!(state.message, None);
    let before = state
        .trace
        .as_mut()
        .unwrap()
        .shares(&state.generation.settings.thresholds.clone());
    state.generation.settings.thresholds.positive_valence = 0.15;
    state.generation.settings.thresholds.high_arousal = 0.6;
    let thresholds = state.generation.settings.thresholds.clone();
    let trace = state.trace.as_mut().unwrap();
    assert_ne!(
        trace.shares(&thresholds),
        before,
        "the change re-decides the trace"
    );
    let studio_acts: Vec<String> = trace
        .decisions(&thresholds)
        .iter()
        .map(|d| d.act.name().to_string())
        .collect();
    state.policy_path = dir.path().join("policy.toml").display().to_string();
    state.save_policy();
    let status = state.policy_status.clone().unwrap_or_default();
    assert!(status.starts_with("saved"), "{status}");
    let (ok, out, err) = rgvlmd(&[
        "policy",
        "run",
        &csv.display().to_string(),
        "--thresholds",
        &state.policy_path,
    ]);
    assert!(ok, "{err}");
    let cli_acts: Vec<String> = out
        .lines()
        .skip(1)
        .map(|line| line.split_whitespace().nth(5).unwrap_or("").to_string())
        .collect();
    assert_eq!(cli_acts, studio_acts);

    // Thresholds that do not hold together are not saved.
    state.generation.settings.thresholds.low_arousal = 0.9;
    state.save_policy();
    let status = state.policy_status.clone().unwrap_or_default();
    assert!(status.starts_with("not saved"), "{status}");
}

#[test]
fn missing_and_foreign_models_and_bad_traces_are_messages_in_the_studio_and_cli_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.safetensors");
    let foreign = dir.path().join("wav2vec.safetensors");
    let mut model = RapidMotion::default_model(&default_device()).unwrap();
    model.meta.representation.audio[0].0 = "wav2vec".into();
    model.save(&foreign).unwrap();
    let bad_trace = dir.path().join("bad.csv");
    std::fs::write(&bad_trace, "valence,arousal\n0.1,0.5\n0.2,loud\n").unwrap();

    let mut state = State::new();
    let models = state.models.len();
    state.open_any(missing.clone());
    let m = state.message.clone().unwrap_or_default();
    assert!(
        m.contains("model not opened") && m.contains("missing.safetensors"),
        "{m}"
    );
    state.open_any(foreign.clone());
    let m = state.message.clone().unwrap_or_default();
    assert!(m.contains("another corpus representation"), "{m}");
    assert!(m.contains("wav2vec 40"), "{m}");
    assert_eq!(state.models.len(), models, "neither joins the menu");
    state.open_any(bad_trace.clone());
    let m = state.message.clone().unwrap_or_default();
    assert!(m.contains("bad.csv: line 3"), "{m}");
    assert!(state.trace.is_none());

    for (flag, file, expected) in [
        ("--model", &missing, "missing.safetensors"),
        ("--model", &foreign, "another corpus representation"),
        ("--trace", &bad_trace, "bad.csv: line 3"),
    ] {
        let (ok, _, err) = rgvlmd(&["studio", flag, &file.display().to_string()]);
        assert!(!ok, "{flag} {}", file.display());
        assert!(err.contains(expected), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn the_trace_window_plots_the_session_and_names_the_rule_under_the_pointer() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("session.csv");
    write_trace(&csv, 120);
    let mut h = harness();
    h.state_mut().open_any(csv);
    h.run_steps(3);
    h.get_by_label_contains("120 sentences");
    h.get_by_label_contains("explain ");
    // Hover the middle of the plot: the sentence there, its values, act and rule.
    let title = h.get_by_label("Affect trace").rect();
    let legend = h.get_by_label_contains("arousal trend x5").rect();
    let middle = egui::pos2(title.center().x, legend.bottom() + 60.0);
    h.event(egui::Event::PointerMoved(middle));
    h.run_steps(3);
    snapshot(&mut h, "studio_trace");
    h.get_by_label_contains("trends ");
    h.get_by_label_contains("\nact ");
}
