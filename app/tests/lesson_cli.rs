//! `rgvlmd lesson` and `rgvlmd play --lesson`: the shipped five-turn lesson rendered into one
//! bundle per turn and listed call by call; a turn in a recorded voice; bad lessons refused
//! with the file, line or turn named, before anything is written.

mod common;

use common::{espeak_available, rgvlmd};

use std::path::{Path, PathBuf};

fn shipped_lesson() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/lessons/fractions.toml")
}

fn plan(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap()
}

#[test]
fn a_lesson_renders_every_turn_into_its_own_bundle() {
    if !espeak_available("lesson render") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lesson");
    let lesson = shipped_lesson();
    let (ok, stdout, err) = rgvlmd(&[
        "lesson",
        "render",
        lesson.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for turn in 1..=5 {
        let turn_dir = out.join(format!("turn_{turn:02}"));
        for file in [
            "plan.json",
            "speech.wav",
            "gesture.bvh",
            "nao.json",
            "nao.py",
            "choregraphe/behavior_1/behavior.xar",
            "side_by_side.png",
        ] {
            assert!(turn_dir.join(file).is_file(), "turn {turn}: no {file}");
        }
    }
    // The script is spoken as written, segment by segment.
    let script = plan(&out.join("turn_02"));
    assert_eq!(script["act"], "explain");
    let segments = script["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2);
    assert_eq!(segments[1]["act"], "checkin");
    assert_eq!(segments[1]["text"], "How many quarters make one half?");
    // The forced act holds; the hand-set affect reaches the policy.
    assert_eq!(plan(&out.join("turn_05"))["act"], "challenge");
    assert_eq!(plan(&out.join("turn_04"))["act"], "slow_down");
    let summary = std::fs::read_to_string(out.join("lesson.md")).unwrap();
    let rows = summary.lines().filter(|l| l.starts_with("| ")).count();
    assert_eq!(rows, 1 + 5, "{summary}");
    assert!(stdout.contains("wrote 5 turn folders"), "{stdout}");
}

#[test]
fn play_lesson_dry_run_lists_every_turn_in_order() {
    if !espeak_available("play --lesson") {
        return;
    }
    let lesson = shipped_lesson();
    let (ok, out, err) = rgvlmd(&["play", "--lesson", lesson.to_str().unwrap(), "--dry-run"]);
    assert!(ok, "{err}");
    let says: Vec<&str> = out
        .lines()
        .filter(|l| l.contains("ALTextToSpeech.say("))
        .collect();
    assert_eq!(says.len(), 5, "{out}");
    assert!(
        says[1].contains("Yes: a fraction names equal parts of one whole pizza."),
        "{}",
        says[1]
    );
    for turn in 1..=5 {
        let at = out
            .find(&format!("play: turn {turn} of 5"))
            .unwrap_or_else(|| panic!("turn {turn} missing: {out}"));
        // Each turn gets its own motion calls, timed from its own start.
        let rest = &out[at..];
        let next = rest[1..].find("play: turn ").map_or(rest.len(), |i| i + 1);
        assert!(
            rest[..next].contains("0.000 s ALMotion.angleInterpolation("),
            "turn {turn}: {}",
            &rest[..next]
        );
    }
    assert!(out.contains("delivered all 5 turns"), "{out}");
}

#[test]
fn a_turn_in_a_recorded_voice_is_spoken_by_the_recording() {
    if !espeak_available("a recorded turn") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The "recording": espeak-ng's WAV and its word timings, as a teacher's files.
    let (ok, _, err) = rgvlmd(&[
        "speak",
        "Well done, that is exactly right!",
        "--out",
        dir.path().join("well_done.wav").to_str().unwrap(),
        "--timings",
        dir.path().join("well_done.tsv").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let lesson = dir.path().join("praise.toml");
    std::fs::write(
        &lesson,
        "format = \"rgvlmd-lesson\"\nversion = 1\n\n[[turn]]\nlearner = \"is it three quarters?\"\n\n[[turn]]\nlearner = \"I got it right!\"\nspeech = \"well_done.wav\"\nwords = \"well_done.tsv\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let (ok, _, err) = rgvlmd(&[
        "lesson",
        "render",
        lesson.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let recorded = plan(&out.join("turn_02"));
    assert_eq!(recorded["speech"], "Well done, that is exactly right!");
    let original = engine::speech::read_wav(&dir.path().join("well_done.wav")).unwrap();
    let bundled = engine::speech::read_wav(&out.join("turn_02/speech.wav")).unwrap();
    assert_eq!(bundled.samples.len(), original.samples.len());
    let (ok, calls, err) = rgvlmd(&["play", "--lesson", lesson.to_str().unwrap(), "--dry-run"]);
    assert!(ok, "{err}");
    assert_eq!(calls.matches("ALTextToSpeech.say(").count(), 1, "{calls}");
    assert_eq!(calls.matches("ALAudioPlayer.play(").count(), 1, "{calls}");
    assert!(calls.contains("recorded voice"), "{calls}");
}

#[test]
fn bad_lessons_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        (
            "format = \"rgvlmd-lesson\"\nversion = 1\n\n[[turn]]\nlearner = \"hi\"\nvoice = \"x.wav\"\n",
            "line 6",
            "unknown field `voice`",
        ),
        (
            "format = \"rgvlmd-lesson\"\nversion = 1\n\n[[turn]]\nlearner = \"hi\"\n\n[[turn]]\nact = \"praise\"\n",
            "turn 2 (line 7)",
            "a turn needs a learner line",
        ),
        (
            "format = \"rgvlmd-lesson\"\nversion = 1\n\n[[turn]]\nlearner = \"hi\"\nspeech = \"nowhere.wav\"\n",
            "turn 1 (line 4)",
            "nowhere.wav",
        ),
        (
            "format = \"rgvlmd-lesson\"\nversion = 1\n\n[[turn]]\nscript = [{ act = \"explain\", text = \"<b>bold</b> words here\" }]\n",
            "turn 1",
            "TTS would misread",
        ),
    ];
    for (text, place, what) in cases {
        let lesson = dir.path().join("bad.toml");
        std::fs::write(&lesson, text).unwrap();
        let (ok, _, err) = rgvlmd(&[
            "lesson",
            "render",
            lesson.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok);
        assert!(
            err.contains("bad.toml") && err.contains(place) && err.contains(what),
            "expected {place} and {what:?}: {err}"
        );
        assert!(!out.exists(), "a refused lesson wrote {}", out.display());
    }
}
