//! `rgvlmd reason plan | bench` and `rgvlmd speak` from the command line.

mod common;

use common::rgvlmd;

#[test]
fn plan_prints_a_valid_json_plan_with_the_act() {
    let (ok, out, err) = rgvlmd(&[
        "reason",
        "plan",
        "--act",
        "slow_down",
        "--text",
        "too hard!",
    ]);
    assert!(ok, "{err}");
    let plan: engine::reasoning::Plan = serde_json::from_str(&out).unwrap();
    assert!(plan.validate().is_ok());
    assert_eq!(plan.act, engine::acts::TeachingAct::SlowDown);
    let (ok, _, err) = rgvlmd(&["reason", "plan", "--act", "cheer"]);
    assert!(
        !ok && err.contains("unknown teaching act \"cheer\""),
        "{err}"
    );
}

#[test]
fn bench_reports_validity_and_latency() {
    let (ok, out, err) = rgvlmd(&["reason", "bench", "--n", "400"]);
    assert!(ok, "{err}");
    assert!(out.contains("plans: 400"), "{out}");
    assert!(out.contains("valid: 400 (100.0%)"), "{out}");
    let multi: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("multi-act: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert!(multi > 80.0 && multi < 250.0, "{out}");
    assert!(
        out.contains("latency p50:") && out.contains("p95:"),
        "{out}"
    );
    let (ok, _, err) = rgvlmd(&["reason", "bench", "--n", "0"]);
    assert!(!ok && err.contains("at least 1"), "{err}");
}

#[test]
fn bench_against_a_dead_server_counts_fallbacks() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}/v1");
    let (ok, out, err) = rgvlmd(&[
        "reason",
        "bench",
        "--n",
        "3",
        "--llm",
        &url,
        "--timeout-ms",
        "200",
    ]);
    assert!(ok, "{err}");
    let headline = out
        .lines()
        .skip_while(|l| !l.starts_with("plans:"))
        .nth(1)
        .unwrap_or_default();
    assert_eq!(headline, "valid from the server: 0 (0.0%)", "{out}");
    assert!(
        out.contains("fallbacks (template plans in the server's place): 3 (100.0%)"),
        "{out}"
    );
    assert!(
        out.contains("valid in all, template fallbacks included: 3 (100.0%)"),
        "{out}"
    );
    assert!(!out.lines().any(|l| l.starts_with("valid: ")), "{out}");
    let (ok, _, err) = rgvlmd(&["reason", "bench", "--llm", &url, "--constrain", "xml"]);
    assert!(!ok && err.contains("unknown --constrain \"xml\""), "{err}");
}

#[test]
fn speak_writes_a_wav_and_its_timings() {
    if !common::espeak_available("speak") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("hello.wav");
    let (ok, out, err) = rgvlmd(&[
        "speak",
        "Let us take it one step at a time.",
        "--out",
        wav.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("9 words"), "{out}");
    let audio = engine::speech::read_wav(&wav).unwrap();
    let tsv = std::fs::read_to_string(dir.path().join("hello.tsv")).unwrap();
    let words = engine::speech::read_tsv(&tsv, "hello.tsv").unwrap();
    assert_eq!(words.len(), 9);
    assert_eq!(words[0].text, "Let");
    assert!(words[8].end <= audio.duration() + 1e-3);
    let (ok, _, err) = rgvlmd(&["speak", " !? ", "--out", wav.to_str().unwrap()]);
    assert!(!ok && err.contains("nothing to say"), "{err}");
}

#[test]
fn bench_names_a_server_crash_apart_from_the_models_answers() {
    // A server that takes the first request, then dies without answering it.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        use std::io::BufRead;
        let (stream, _) = listener.accept().unwrap();
        let mut reader = std::io::BufReader::new(stream);
        let mut line = String::new();
        while reader.read_line(&mut line).unwrap() > 2 {
            line.clear();
        }
        drop(listener);
    });
    let (ok, out, err) = rgvlmd(&[
        "reason",
        "bench",
        "--n",
        "2",
        "--llm",
        &url,
        "--timeout-ms",
        "2000",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("server failures: server crash 1, no server (connection refused) 5"),
        "{out}"
    );
    let crash = out
        .lines()
        .find(|l| l.starts_with("server crashed: first at plan 1, attempt 1 (JsonSchema)"))
        .unwrap_or_else(|| panic!("no crash line in {out}"));
    assert!(crash.contains("closed the connection"), "{crash}");
    assert!(
        out.contains("model's bad answers: 0 of 6 attempts"),
        "{out}"
    );
    assert!(
        out.contains("fallbacks (template plans in the server's place): 2 (100.0%)"),
        "{out}"
    );
}

#[test]
fn the_old_model_flag_is_refused_with_its_new_names() {
    for command in [
        &["reason", "plan", "--act", "praise", "--model", "qwen2.5"][..],
        &[
            "demo",
            "--model",
            "my.safetensors",
            "--out",
            "/nonexistent/out",
        ][..],
    ] {
        let (ok, _, err) = rgvlmd(command);
        assert!(!ok, "{command:?} ran");
        assert!(
            err.contains("--llm-model") && err.contains("--gesture-model"),
            "{command:?}: {err}"
        );
    }
}

#[test]
fn demo_and_play_read_a_gesture_model_file() {
    let model = "/nonexistent/gesture.safetensors";
    for command in [
        &[
            "demo",
            "--gesture-model",
            model,
            "--out",
            "/nonexistent/out",
        ][..],
        &["play", "--gesture-model", model, "--dry-run"][..],
    ] {
        let (ok, _, err) = rgvlmd(command);
        assert!(!ok, "{command:?} ran");
        assert!(err.contains(model), "{command:?}: {err}");
    }
}

#[test]
fn the_demo_report_names_the_gesture_model_that_ran() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let model = root.join("assets/models/v2/velocity.safetensors");
    let dir = tempfile::tempdir().unwrap();
    let (ok, out, err) = rgvlmd(&[
        "demo",
        "--gesture-model",
        model.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let motion = out
        .lines()
        .find(|l| l.starts_with("| motion |"))
        .unwrap_or_else(|| panic!("no motion row in {out}"));
    assert!(motion.contains("velocity.safetensors"), "{motion}");
    let (ok, out, err) = rgvlmd(&["demo", "--out", dir.path().to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("by the embedded default;"), "{out}");
}
