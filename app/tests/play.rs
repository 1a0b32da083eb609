//! `rgvlmd play` against a loopback qi stand-in of NAO whose ALMotion, ALTextToSpeech and
//! ALAudioPlayer record their calls with timestamps: an export arrives exactly; an utterance
//! arrives as speech and motion started together, window by window, with the angles the demo
//! shows; an interrupt stops the robot and brings it back; a lost robot is reported. CI
//! provides Python with `qi`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

mod common;
use common::{StandIn, calls_of, python_with_qi, start_standin};

fn sample() -> PathBuf {
    common::sample_bvh()
}

/// A streamed window's call: angleInterpolation with a list of key times per joint (the start
/// and finish moves have one time per joint).
fn is_window(call: &serde_json::Value) -> bool {
    call["method"] == "angleInterpolation" && call["args"][2][0].is_array()
}

/// When the stand-in received a call.
fn time(call: &serde_json::Value) -> f64 {
    call["time"].as_f64().unwrap()
}

fn is_move(call: &serde_json::Value) -> bool {
    call["method"] == "angleInterpolation" && call["args"][2][0].is_number()
}

fn rgvlmd(args: &[&str], python: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(args)
        .env("RGVLMD_QI_PYTHON", python)
        .output()
        .unwrap()
}

#[test]
fn play_delivers_the_exact_export_to_almotion() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    for (format, method) in [
        ("naoqi", "angleInterpolation"),
        ("bezier", "angleInterpolationBezier"),
    ] {
        let export = dir.path().join(format!("{format}.json"));
        let out = rgvlmd(
            &[
                "retarget",
                sample().to_str().unwrap(),
                "--out",
                export.to_str().unwrap(),
                "--format",
                format,
            ],
            &python,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // The Bezier file also asks to be brought back to the posture it started from.
        let mut play = vec!["play", export.to_str().unwrap(), "--robot", &standin.url];
        if format == "bezier" {
            play.extend(["--finish", "previous"]);
        }
        let out = rgvlmd(&play, &python);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("play: delivered 1 window(s)"), "{stdout}");

        let sent: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&export).unwrap()).unwrap();
        let calls = calls_of(&standin);
        let delivered = calls
            .iter()
            .rev()
            .find(|c| c["method"] == method)
            .unwrap_or_else(|| panic!("no {method} call"));
        let args = &delivered["args"];
        assert_eq!(args[0], sent["names"]);
        if format == "naoqi" {
            assert_eq!(args[1], sent["angleLists"], "angles differ");
            assert_eq!(args[2], sent["timeLists"], "times differ");
            assert_eq!(args[3], serde_json::Value::Bool(true));
        } else {
            assert_eq!(args[1], sent["times"], "times differ");
            assert_eq!(args[2], sent["keys"], "keys differ");
        }
        let stiffness = calls
            .iter()
            .any(|c| c["method"] == "setStiffnesses" && c["args"][1] == 1.0);
        assert!(stiffness, "stiffness must be switched on before moving");
        if format == "bezier" {
            let last = calls.last().unwrap();
            assert_eq!(last["method"], "setStiffnesses", "{last}");
            assert!(calls.iter().rev().skip(1).any(is_move), "no move back");
        }
    }
}

#[test]
fn exported_python_script_runs_against_the_standin() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let script = dir.path().join("nao.py");
    let json = dir.path().join("nao.json");
    for (path, format) in [(&script, "python"), (&json, "naoqi")] {
        let out = rgvlmd(
            &[
                "retarget",
                sample().to_str().unwrap(),
                "--out",
                path.to_str().unwrap(),
                "--format",
                format,
            ],
            &python,
        );
        assert!(out.status.success());
    }
    let out = Command::new(&python)
        .arg(&script)
        .args(["--url", &standin.url])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let calls = calls_of(&standin);
    let sent: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let call = calls
        .iter()
        .find(|c| c["method"] == "angleInterpolation")
        .unwrap();
    assert_eq!(call["args"][1], sent["angleLists"]);
    assert_eq!(call["args"][2], sent["timeLists"]);
}

#[test]
fn play_refuses_unsafe_and_malformed_files_before_connecting() {
    let dir = tempfile::tempdir().unwrap();
    let unsafe_file = dir.path().join("fast.json");
    let names: Vec<&str> = engine::robot::UPPER_BODY.to_vec();
    let call = serde_json::json!({
        "names": names,
        "angleLists": vec![vec![0.0, 2.0]; 14],
        "timeLists": vec![vec![1.0, 1.01]; 14],
        "isAbsolute": true,
    });
    std::fs::write(&unsafe_file, call.to_string()).unwrap();
    let python = PathBuf::from("/nonexistent/python");
    let out = rgvlmd(
        &[
            "play",
            unsafe_file.to_str().unwrap(),
            "--robot",
            "tcp://127.0.0.1:1",
        ],
        &python,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("refused unsafe trajectory"),
        "{stderr}"
    );

    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, "{\"names\": 3}").unwrap();
    let out = rgvlmd(
        &[
            "play",
            garbage.to_str().unwrap(),
            "--robot",
            "tcp://127.0.0.1:1",
        ],
        &python,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && stderr.contains("garbage.json")
            && stderr.contains("angleInterpolation"),
        "{stderr}"
    );
}

#[test]
fn an_utterance_arrives_as_speech_and_motion_started_together() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let demo = dir.path().join("demo");
    let out = rgvlmd(&["demo", "--out", demo.to_str().unwrap()], &python);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let save = dir.path().join("played");
    let offset = 0.3;
    let out = rgvlmd(
        &[
            "play",
            "--robot",
            &standin.url,
            "--speech-offset",
            &offset.to_string(),
            "--save",
            save.to_str().unwrap(),
        ],
        &python,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("play: delivered"), "{stdout}");
    let calls = calls_of(&standin);
    let method = |c: &serde_json::Value| c["method"].as_str().unwrap_or("").to_string();
    let position = |name: &str| calls.iter().position(|c| method(c) == name);

    // The exact text of the plan, the same as the demo's.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(demo.join("plan.json")).unwrap()).unwrap();
    let say = position("say").expect("no say call");
    assert_eq!(calls[say]["args"][0], plan["speech"]);

    // The exact angles of the demo's export, window by window, times from the call.
    let windows: Vec<&serde_json::Value> = calls.iter().filter(|c| is_window(c)).collect();
    assert!(!windows.is_empty());
    let demo_call: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(demo.join("nao.json")).unwrap()).unwrap();
    for j in 0..14 {
        let streamed: Vec<f64> = windows
            .iter()
            .flat_map(|w| w["args"][1][j].as_array().unwrap().iter())
            .map(|v| v.as_f64().unwrap())
            .collect();
        let shown: Vec<f64> = demo_call["angleLists"][j]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(streamed, shown, "joint {j} differs from the demo's export");
    }
    assert!((windows[0]["args"][2][0][0].as_f64().unwrap() - 1.0 / 30.0).abs() < 1e-12);

    // Speech and the first window start together, the motion `offset` later.
    let first_motion = windows[0]["time"].as_f64().unwrap();
    let lag = first_motion - calls[say]["time"].as_f64().unwrap() - offset;
    assert!(
        lag.abs() <= 0.05,
        "motion started {lag:+.3} s off the offset"
    );

    // Safe start: stiffness on and the start posture reached before anything is said.
    let stiff = calls
        .iter()
        .position(|c| method(c) == "setStiffnesses" && c["args"][1] == 1.0)
        .expect("stiffness must be switched on");
    let start_move = calls.iter().position(is_move).expect("no start move");
    assert!(position("getAngles").unwrap() < stiff && stiff < start_move && start_move < say);
    assert_brought_back(&calls, start_move);
    assert!(!calls.iter().any(|c| method(c) == "killTasksUsingResources"));

    // The saved delivery is the demo's bundle (the same files, the same plan and motion),
    // with the calls as sent.
    for file in [
        "plan.json",
        "speech.wav",
        "gesture.bvh",
        "nao.json",
        "nao_bezier.json",
        "nao.py",
        "choregraphe/behavior_1/behavior.xar",
        "windows.json",
    ] {
        assert!(save.join(file).is_file(), "--save wrote no {file}");
    }
    for same in ["plan.json", "gesture.bvh", "nao.json"] {
        assert!(
            std::fs::read(save.join(same)).unwrap() == std::fs::read(demo.join(same)).unwrap(),
            "{same} differs from the demo's"
        );
    }
}

/// The safe finish after call `after`: a move back to the angles read at the start (the
/// stand-in's zeros) with stiffness still on, then the stiffness read at the start (0) as the
/// very last call.
fn assert_brought_back(calls: &[serde_json::Value], after: usize) {
    let zeros = |v: &serde_json::Value| v.as_array().unwrap().iter().all(|x| x == 0.0);
    let back = calls.iter().rposition(is_move).expect("no move back");
    assert!(
        back > after,
        "the move back comes at {back}, before {after}"
    );
    assert!(zeros(&calls[back]["args"][1]), "{}", calls[back]);
    let last = calls.last().unwrap();
    assert_eq!(last["method"], "setStiffnesses", "{last}");
    assert!(zeros(&last["args"][1]), "{last}");
}

/// A teacher's 22-second explanation: the authored plan shipped as an example.
fn long_plan() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/plans/fractions_explanation.json")
}

fn wait_for(
    standin: &StandIn,
    what: impl Fn(&[serde_json::Value]) -> bool,
) -> Vec<serde_json::Value> {
    for _ in 0..600 {
        let calls = calls_of(standin);
        if what(&calls) {
            return calls;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!(
        "the stand-in never saw the expected calls: {:?}",
        calls_of(standin)
    );
}

#[test]
fn interrupting_a_long_utterance_stops_the_robot_and_brings_it_back() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let plan = long_plan();
    let save = dir.path().join("played");
    let requested = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let child = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args([
            "play",
            "--plan",
            plan.to_str().unwrap(),
            "--voice",
            "project",
        ])
        .args(["--robot", &standin.url, "--save", save.to_str().unwrap()])
        .env("RGVLMD_QI_PYTHON", &python)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let calls = wait_for(&standin, |calls| calls.iter().any(is_window));
    let first = calls.iter().find(|c| is_window(c)).unwrap();
    eprintln!(
        "first motion window reached the stand-in {:.0} ms after the request",
        (first["time"].as_f64().unwrap() - requested) * 1000.0
    );
    // The project's voice: the saved WAV, loaded before and played at the start.
    let load = calls.iter().find(|c| c["method"] == "loadFile").unwrap();
    let wav = Path::new(load["args"][0].as_str().unwrap());
    assert_eq!(wav.file_name().unwrap(), "speech.wav");
    let audio = engine::speech::read_wav(wav).unwrap();
    assert!(audio.duration() > 18.0, "{} s of speech", audio.duration());
    // The WAV and the first window start together (no offset asked).
    let play = calls
        .iter()
        .find(|c| c["method"] == "play")
        .expect("no play call");
    let lag = first["time"].as_f64().unwrap() - play["time"].as_f64().unwrap();
    assert!(
        lag.abs() <= 0.05,
        "motion started {lag:+.3} s after the WAV"
    );

    std::thread::sleep(std::time::Duration::from_millis(500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(130),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("interrupted; stopped the robot after 1 window(s)"),
        "{stderr}"
    );

    let calls = calls_of(&standin);
    let method = |c: &serde_json::Value| c["method"].as_str().unwrap_or("").to_string();
    let kill = calls
        .iter()
        .position(|c| method(c) == "killTasksUsingResources")
        .expect("the motion must be stopped");
    let stop_move = calls.iter().position(|c| method(c) == "stopMove").unwrap();
    let audio_stop = calls.iter().position(|c| method(c) == "stopAll").unwrap();
    let last_window = calls.iter().rposition(is_window).unwrap();
    assert!(last_window < kill && kill < stop_move && stop_move < audio_stop);
    // Well short of the utterance: 20 s of motion is at least five windows.
    let sent = calls.iter().filter(|c| is_window(c)).count();
    assert!(
        sent < 5,
        "{sent} windows reached the robot before the interrupt"
    );
    assert_brought_back(&calls, audio_stop);
}

#[test]
fn a_lost_robot_is_reported_with_what_was_delivered() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut standin = start_standin(&python, dir.path());
    let plan = long_plan();
    let child = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args([
            "play",
            "--plan",
            plan.to_str().unwrap(),
            "--robot",
            &standin.url,
        ])
        .env("RGVLMD_QI_PYTHON", &python)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&standin, |calls| calls.iter().any(is_window));
    standin.child.kill().unwrap();
    standin.child.wait().unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("delivery failed") && stderr.contains("\"windows\":1"),
        "{stderr}"
    );
}

#[test]
fn a_dry_run_prints_the_calls_and_their_times() {
    let python = PathBuf::from("/nonexistent/python");
    let out = rgvlmd(
        &[
            "play",
            "--dry-run",
            "--speech-offset",
            "0.25",
            "--text",
            "I think I finally get it, but that last fraction question was really hard.",
        ],
        &python,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let say = stdout
        .lines()
        .find(|l| l.contains("ALTextToSpeech.say("))
        .expect("no say");
    assert!(say.trim_start().starts_with("0.000 s"), "{say}");
    let first = stdout
        .lines()
        .find(|l| l.contains("window 0"))
        .expect("no window 0");
    assert!(
        first
            .trim_start()
            .starts_with("0.250 s ALMotion.angleInterpolation"),
        "{first}"
    );
    assert!(stdout.contains("start posture"), "{stdout}");
    assert!(
        stdout.contains("back to the angles read before"),
        "{stdout}"
    );
}

#[test]
fn a_refused_call_stops_and_restores_the_robot_before_the_error() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let out = rgvlmd(
        &[
            "play",
            "--robot",
            &standin.url,
            "--voice",
            "project",
            "--robot-wav",
            "/nonexistent/speech.wav",
        ],
        &python,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("loadFile failed") && stderr.contains("brought back first"),
        "{stderr}"
    );
    let calls = calls_of(&standin);
    let load = calls
        .iter()
        .position(|c| c["method"] == "loadFile")
        .expect("no loadFile call");
    assert!(
        !calls.iter().any(is_window),
        "no motion may follow a refused call"
    );
    assert_brought_back(&calls, load);
}

#[test]
fn play_on_a_python_without_qi_wheels_names_the_versions_that_work() {
    // A `python3` that is 3.13, as on a newer distribution: qi has no wheel for it.
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let shim = bin.join("python3");
    std::fs::write(&shim, "#!/bin/sh\necho 3.13\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&shim, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(["play", "--text", "hello", "--robot", "tcp://127.0.0.1:9"])
        .env("PATH", path)
        .env("RGVLMD_CACHE", dir.path().join("cache"))
        .env_remove("RGVLMD_QI_PYTHON")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("CPython 3.8 to 3.12") && stderr.contains("Python 3.13"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("cache/venv").exists(),
        "nothing is installed for an unsupported Python"
    );
}

/// A teacher's explanation of about ten seconds, as a plan file.
fn ten_second_plan(dir: &Path) -> PathBuf {
    let plan = dir.join("ten_seconds.json");
    let text = "A fraction names equal parts of one whole. The number on the bottom says how \
                many parts there are, and the number on top says how many of them we take.";
    std::fs::write(
        &plan,
        serde_json::json!({
            "act": "explain",
            "speech": text,
            "segments": [{"act": "explain", "text": text}],
            "source": {"kind": "authored"}
        })
        .to_string(),
    )
    .unwrap();
    plan
}

fn wall() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// `rgvlmd play` of `plan` with events on its standard input, saved into `save` (with a
/// rerun recording `save.rrd` beside it).
fn play_listening(python: &Path, standin: &StandIn, plan: &Path, save: &Path) -> Child {
    let rrd = save.with_extension("rrd");
    Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args([
            "play",
            "--plan",
            plan.to_str().unwrap(),
            "--listen",
            "stdin",
        ])
        .args(["--robot", &standin.url, "--save", save.to_str().unwrap()])
        .args(["--rerun", rrd.to_str().unwrap()])
        .env("RGVLMD_QI_PYTHON", python)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn send_line(child: &mut Child, line: &str) -> f64 {
    use std::io::Write;
    let stdin = child.stdin.as_mut().unwrap();
    writeln!(stdin, "{line}").unwrap();
    stdin.flush().unwrap();
    wall()
}

/// The keys of a window call: (stand-in time of each key, posture).
fn call_keys(call: &serde_json::Value) -> Vec<(f64, [f64; 14])> {
    let start = time(call);
    let times = call["args"][2][0].as_array().unwrap();
    (0..times.len())
        .map(|k| {
            let mut p = [0.0; 14];
            for (j, v) in p.iter_mut().enumerate() {
                *v = call["args"][1][j][k].as_f64().unwrap();
            }
            (start + times[k].as_f64().unwrap(), p)
        })
        .collect()
}

/// Checks the seam at `cut` (stand-in time): the posture commanded then (by the windows
/// before) and the first window after it, against NAO's limits as a continuation.
fn assert_safe_seam(calls: &[serde_json::Value], cut: f64) {
    let nao = engine::robot::Nao::embedded().unwrap();
    let windows: Vec<&serde_json::Value> = calls.iter().filter(|c| is_window(c)).collect();
    let before: Vec<(f64, [f64; 14])> = windows
        .iter()
        .filter(|c| time(c) < cut)
        .flat_map(|c| call_keys(c))
        .collect();
    let first_posture = before.first().unwrap().1;
    let at_cut = engine::executive::posture_at(first_posture, &before, cut);
    let after = windows
        .iter()
        .find(|c| time(c) >= cut)
        .expect("a window after the cut");
    let keys = call_keys(after);
    let start = after["time"].as_f64().unwrap();
    let trajectory = engine::robot::NaoTrajectory::new(
        keys.iter().map(|k| k.0 - start).collect(),
        keys.iter().map(|k| k.1).collect(),
        engine::robot::RetargetConfig::default().speed_fraction,
    )
    .unwrap();
    let violations = engine::robot::check_continuation(&nao, at_cut, &trajectory, 1.0);
    assert!(
        violations.is_empty(),
        "the seam breaks a limit: {violations:?}"
    );
}

/// What a delivery did about one event: when it was sent, the program's output, the
/// stand-in's calls, and the times of the kill and of the first window after it.
struct Switched {
    sent: f64,
    stdout: String,
    calls: Vec<serde_json::Value>,
    kill: f64,
    next_window: f64,
}

/// Plays the ten-second plan listening, sends `line` `seconds` into the speech, and waits for
/// the delivery to end; the motion must have been killed and a window sent after.
fn event_during_turn(dir: &Path, seconds: f64, line: &str) -> Option<(Switched, PathBuf)> {
    let python = python_with_qi()?;
    let standin = start_standin(&python, dir);
    let plan = ten_second_plan(dir);
    let save = dir.join("played");
    let mut child = play_listening(&python, &standin, &plan, &save);
    let calls = wait_for(&standin, |calls| calls.iter().any(|c| c["method"] == "say"));
    let said = calls.iter().find(|c| c["method"] == "say").unwrap()["time"]
        .as_f64()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs_f64(
        (said + seconds - wall()).max(0.0),
    ));
    let sent = send_line(&mut child, line);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let calls = calls_of(&standin);
    let kill = calls
        .iter()
        .find(|c| c["method"] == "killTasksUsingResources")
        .map(time)
        .expect("the planned motion task is killed");
    let next_window = calls
        .iter()
        .filter(|c| is_window(c))
        .map(time)
        .find(|t| *t >= kill)
        .expect("a window after the kill");
    Some((
        Switched {
            sent,
            stdout,
            calls,
            kill,
            next_window,
        },
        save,
    ))
}

#[test]
fn wait_halfway_cuts_the_speech_at_a_word_and_reacts_within_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let Some((switched, save)) =
        event_during_turn(dir.path(), 4.8, r#"{"kind": "learner", "text": "wait"}"#)
    else {
        return;
    };
    let Switched {
        sent,
        stdout,
        calls,
        kill,
        next_window,
    } = switched;
    assert!(stdout.contains("react (pause_and_look)"), "{stdout}");
    let method = |c: &serde_json::Value| c["method"].as_str().unwrap_or("").to_string();
    let said = calls.iter().find(|c| method(c) == "say").map(time).unwrap();
    let latency = next_window - sent;
    eprintln!(
        "wait: motion killed {:.0} ms and the reactive gesture's first key sent {:.0} ms after the event",
        (kill - sent) * 1000.0,
        latency * 1000.0
    );
    assert!(
        latency <= 0.150,
        "the reactive gesture came {latency:.3} s after the event"
    );
    // The speech stops at the end of the word being said: espeak-ng's timings of the text.
    let stop = calls
        .iter()
        .find(|c| method(c) == "stopAll")
        .expect("the speech is stopped");
    let text = calls.iter().find(|c| method(c) == "say").unwrap()["args"][0]
        .as_str()
        .unwrap()
        .to_string();
    let words = engine::speech::Tts::default()
        .synthesize(&text)
        .unwrap()
        .words;
    let into_speech = time(stop) - said;
    let nearest = words
        .iter()
        .map(|w| (w.end - into_speech).abs())
        .fold(f64::INFINITY, f64::min);
    assert!(
        nearest <= 0.05 && time(stop) >= sent,
        "the speech stopped {into_speech:.3} s in, {nearest:.3} s from a word's end"
    );
    assert!(time(stop) - sent < 1.0, "the word ended within a second");
    assert_safe_seam(&calls, kill);
    // The log holds the event, the decision, its reason and its timing.
    let log = std::fs::read_to_string(save.join("executive.jsonl")).unwrap();
    let entry: serde_json::Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    assert_eq!(entry["action"], "react (pause_and_look)");
    assert!(entry["reason"].as_str().unwrap().contains("interjection"));
    assert!(entry["first_call_ms"].as_f64().unwrap() < 150.0, "{entry}");
    assert!((entry["at"].as_f64().unwrap() - 4.8).abs() < 0.5, "{entry}");
    // So does the rerun recording, beside the turn's run.
    if let Some(paths) = common::rrd_entity_paths(&save.with_extension("rrd")) {
        for entity in [
            "/executive/events",
            "/executive/first_call_ms",
            "/policy/act",
        ] {
            assert!(
                paths.lines().any(|l| l == entity),
                "{entity} missing: {paths}"
            );
        }
    }
}

#[test]
fn a_negative_aroused_sample_replans_to_slow_down_within_half_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let Some((switched, save)) = event_during_turn(
        dir.path(),
        3.0,
        r#"{"kind": "affect", "valence": -0.7, "arousal": 0.85}"#,
    ) else {
        return;
    };
    let Switched {
        sent,
        stdout,
        calls,
        kill,
        next_window,
    } = switched;
    assert!(stdout.contains("replanned to slow_down"), "{stdout}");
    let method = |c: &serde_json::Value| c["method"].as_str().unwrap_or("").to_string();
    let latency = next_window - sent;
    eprintln!(
        "replan: the new turn's first window reached the stand-in {:.0} ms after the sample",
        latency * 1000.0
    );
    assert!(
        latency <= 0.5,
        "the replanned turn moved {latency:.3} s after the sample"
    );
    let says: Vec<&serde_json::Value> = calls.iter().filter(|c| method(c) == "say").collect();
    assert_eq!(says.len(), 2, "the new plan is spoken");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(save.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["act"], "slow_down");
    assert_eq!(says[1]["args"][0], plan["speech"]);
    assert!(time(says[1]) >= kill, "the new speech follows the cut");
    assert_safe_seam(&calls, kill);
}

#[test]
fn a_flood_of_events_leaves_the_delivery_on_time_and_the_log_complete() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let plan = ten_second_plan(dir.path());
    let save = dir.path().join("played");
    let mut child = play_listening(&python, &standin, &plan, &save);
    wait_for(&standin, |calls| calls.iter().any(is_window));
    // 1,000 lines in one second: calm samples, with a malformed line and an unknown kind.
    let started = wall();
    for i in 0..1000 {
        let line = match i {
            100 => "not json".to_string(),
            200 => r#"{"kind": "gesture"}"#.to_string(),
            _ => format!(
                r#"{{"kind": "affect", "valence": {:.3}, "arousal": 0.4}}"#,
                0.2 + 0.0001 * i as f64
            ),
        };
        send_line(&mut child, &line);
        let due = started + (i + 1) as f64 / 1000.0;
        std::thread::sleep(std::time::Duration::from_secs_f64((due - wall()).max(0.0)));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("line 101: not an event"), "{stderr}");
    assert!(
        stderr.contains("unknown event kind \"gesture\""),
        "{stderr}"
    );
    // Every window started when it was due (the runner reports none late by 100 ms).
    let calls = calls_of(&standin);
    let windows: Vec<&serde_json::Value> = calls.iter().filter(|c| is_window(c)).collect();
    let sent: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(save.join("windows.json")).unwrap()).unwrap();
    assert_eq!(windows.len(), sent.len(), "every window was delivered");
    let t0 = windows[0]["time"].as_f64().unwrap() - sent[0]["at"].as_f64().unwrap();
    for (call, message) in windows.iter().zip(&sent) {
        let late = time(call) - (t0 + message["at"].as_f64().unwrap());
        assert!(
            late.abs() < 0.1,
            "window {} {late:+.3} s off",
            message["index"]
        );
    }
    assert!(
        !calls
            .iter()
            .any(|c| c["method"] == "killTasksUsingResources")
    );
    let log = std::fs::read_to_string(save.join("executive.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 1000, "every event is in the log");
    let decided = log
        .lines()
        .filter(|l| l.contains("\"action\":\"continue\""))
        .count();
    assert_eq!(decided, 998);
}

/// Waits until the stand-in has seen no window start for a second and the last window's keys
/// are past: the turn is over and the robot idle.
fn wait_until_idle(standin: &StandIn) {
    for _ in 0..600 {
        let calls = calls_of(standin);
        let end = calls
            .iter()
            .filter(|c| is_window(c))
            .map(|c| call_keys(c).last().map_or(time(c), |k| k.0))
            .fold(0.0, f64::max);
        let last_start = calls
            .iter()
            .filter(|c| is_window(c))
            .map(time)
            .fold(0.0, f64::max);
        if wall() > end + 0.5 && wall() > last_start + 1.0 {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!("the turn never ended: {:?}", calls_of(standin));
}

#[test]
fn a_tutoring_session_answers_each_line_from_the_posture_the_robot_is_in() {
    let Some(python) = python_with_qi() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let standin = start_standin(&python, dir.path());
    let save = dir.path().join("session");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(["play", "--tutor", "--listen", "stdin", "--voice", "project"])
        .args(["--robot", &standin.url, "--save", save.to_str().unwrap()])
        .env("RGVLMD_QI_PYTHON", &python)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The robot is readied and waits: nothing is generated before the learner speaks.
    wait_for(&standin, |calls| calls.iter().any(is_move));
    std::thread::sleep(std::time::Duration::from_millis(2500));
    assert!(
        !calls_of(&standin).iter().any(is_window),
        "the robot moved before the learner spoke"
    );
    let lines = [
        "Why does the denominator stay the same when we add the fractions?",
        "This is so confusing, I have tried three times and it never works.",
    ];
    let mut turns = Vec::new();
    for line in lines {
        let said = send_line(
            &mut child,
            &serde_json::json!({"kind": "learner", "text": line}).to_string(),
        );
        let calls = wait_for(&standin, |calls| {
            calls.iter().any(|c| is_window(c) && time(c) > said)
        });
        let first = calls
            .iter()
            .find(|c| is_window(c) && time(c) > said)
            .cloned()
            .unwrap();
        turns.push((said, first));
        wait_until_idle(&standin);
    }
    drop(child.stdin.take());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("the input ended; the session is over"),
        "{stdout}"
    );
    let calls = calls_of(&standin);
    for (said, first) in &turns {
        // Each answer's speech starts with its first gesture window.
        let play = calls
            .iter()
            .find(|c| c["method"] == "play" && time(c) > *said)
            .expect("every answer is spoken");
        assert!(
            (time(play) - time(first)).abs() < 0.05,
            "speech at {:.3} s, gesture at {:.3} s after the line",
            time(play) - said,
            time(first) - said
        );
    }
    // Between turns the robot stays where the last answer left it, and the next answer
    // starts from there within NAO's limits.
    let last_first = time(&turns[1].1);
    assert!(
        !calls
            .iter()
            .any(|c| is_move(c) && time(c) > time(&turns[0].1) && time(c) < last_first),
        "no start or finish move between turns"
    );
    assert_safe_seam(&calls, turns[1].0);
    let log = std::fs::read_to_string(save.join("executive.jsonl")).unwrap();
    let actions: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["action"].clone())
        .collect();
    assert_eq!(actions, vec!["replan", "replan"], "{log}");
    let sent: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(save.join("windows.json")).unwrap()).unwrap();
    assert_eq!(
        sent.len(),
        calls.iter().filter(|c| is_window(c)).count(),
        "windows.json holds every window of the session"
    );
}
