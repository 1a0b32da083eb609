//! `rgvlmd play` against a loopback qi stand-in of NAO whose ALMotion records its calls: the
//! exact names, angles and times of the export arrive. CI provides Python with `qi`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

fn python_with_qi() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("RGVLMD_QI_PYTHON"),
        std::env::var_os("RGVLMD_PYTHON"),
    ];
    for python in candidates.into_iter().flatten() {
        let ok = Command::new(&python)
            .args(["-c", "import qi"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(PathBuf::from(python));
        }
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must provide a Python with qi (RGVLMD_PYTHON)"
    );
    eprintln!("no Python with qi: play test skipped outside CI");
    None
}

struct StandIn {
    child: Child,
    url: String,
    log: PathBuf,
}

impl Drop for StandIn {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_standin(python: &Path, dir: &Path) -> StandIn {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/interop/nao_standin.py");
    let log = dir.join("calls.json");
    let child = Command::new(python)
        .arg(script)
        .arg(&log)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let url_file = dir.join("calls.json.url");
    let mut standin = StandIn {
        child,
        url: String::new(),
        log,
    };
    for _ in 0..200 {
        if let Ok(url) = std::fs::read_to_string(&url_file) {
            standin.url = url.trim().to_string();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(
        standin.url.starts_with("tcp://127.0.0.1:"),
        "stand-in gave no address: {:?}",
        standin.url
    );
    standin
}

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/motion/mocapbank_sample.bvh")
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
        let out = rgvlmd(
            &["play", export.to_str().unwrap(), "--robot", &standin.url],
            &python,
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains(&format!("\"call\": \"{method}\"")),
            "{stdout}"
        );

        let sent: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&export).unwrap()).unwrap();
        let calls: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&standin.log).unwrap()).unwrap();
        let calls = calls.as_array().unwrap();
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
    let calls: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&standin.log).unwrap()).unwrap();
    let sent: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let call = calls
        .as_array()
        .unwrap()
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
