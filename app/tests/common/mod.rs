//! Helpers shared by the app's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// Runs the `rgvlmd` binary: (success, stdout, stderr).
pub fn rgvlmd(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(args)
        // The template reasoner answers unless a test names a server.
        .env_remove("OPENAI_BASE_URL")
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Whether espeak-ng runs here; under CI its absence fails the test instead.
pub fn espeak_available(what: &str) -> bool {
    if Command::new("espeak-ng").arg("--version").output().is_ok() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "espeak-ng is missing under CI"
    );
    eprintln!("espeak-ng not installed: {what} not tested");
    false
}

/// The Python that reads rerun recordings (`RGVLMD_PYTHON`, else `python3`), when it has
/// rerun-sdk; under CI its absence fails the test instead.
pub fn rerun_python() -> Option<std::path::PathBuf> {
    let python = std::env::var_os("RGVLMD_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from("python3"));
    let works = std::process::Command::new(&python)
        .args(["-c", "import rerun"])
        .output()
        .is_ok_and(|o| o.status.success());
    if works {
        return Some(python);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{} cannot import rerun under CI (scripts/setup.sh installs rerun-sdk)",
        python.display()
    );
    eprintln!("rerun-sdk not installed: the recording is not read back");
    None
}

/// The entity paths of a rerun recording, one per line, read back with rerun-sdk; None when no
/// Python with rerun-sdk is at hand outside CI.
pub fn rrd_entity_paths(rrd: &std::path::Path) -> Option<String> {
    let python = rerun_python()?;
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/rrd_entities.py");
    let listed = Command::new(python).arg(&script).arg(rrd).output().unwrap();
    assert!(
        listed.status.success(),
        "{}",
        String::from_utf8_lossy(&listed.stderr)
    );
    Some(String::from_utf8_lossy(&listed.stdout).into_owned())
}

/// The bundled capture, relative to the package folder (the tests' working directory), so a
/// path shown in a window, and so a snapshot, does not depend on where the repository is
/// checked out.
pub fn sample_bvh() -> PathBuf {
    let path = PathBuf::from("../assets/motion/mocapbank_sample.bvh");
    assert!(path.is_file(), "tests run from app/");
    path
}

/// The studio, headless (egui_kittest with wgpu on Mesa's CPU Vulkan driver), in a window of
/// `size`, with `file` open (its job waited for) or nothing on screen.
pub fn studio_harness(
    size: [f32; 2],
    file: Option<PathBuf>,
) -> egui_kittest::Harness<'static, app::studio::Studio> {
    let opened = file.is_some();
    let mut h = egui_kittest::Harness::builder()
        .with_size(size)
        .wgpu()
        .build_eframe(move |cc| app::studio::Studio::from_creation_context(cc, file));
    if opened {
        h.state_mut().wait_for_job();
    }
    h.run_steps(3);
    h
}

/// Drags the mouse from `from` to `to` with the primary button held, in four moves, and lets
/// go (a slider's handle, in the studio tests).
pub fn drag(
    h: &mut egui_kittest::Harness<'_, app::studio::Studio>,
    from: egui::Pos2,
    to: egui::Pos2,
) {
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    h.event(egui::Event::PointerMoved(from));
    h.run_steps(1);
    h.event(button(from, true));
    h.run_steps(1);
    for k in 1..=4 {
        h.event(egui::Event::PointerMoved(from.lerp(to, k as f32 / 4.0)));
        h.run_steps(1);
    }
    h.event(button(to, false));
    h.run_steps(1);
}

/// Compares the window with its golden in `screenshots/`. The 3D views are rasterised by
/// lavapipe, whose anti-aliased edges differ by a shade between CPUs (AVX2 and AVX-512 builds
/// of llvmpipe): on the floor grid's and the skeletons' edges a few pixels differ by up to 2 of
/// the comparison's units; a changed widget, label or digit changes far more pixels by far more.
pub fn snapshot(h: &mut egui_kittest::Harness<'_, app::studio::Studio>, name: &str) {
    let options = egui_kittest::SnapshotOptions::new()
        .threshold(1.5)
        .max_failed_pixels(24)
        .output_path(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../screenshots"));
    h.snapshot_options(name, &options);
}

/// The streams of a media file as ffprobe reports them: (codec type, duration in seconds).
/// None when ffprobe is missing outside CI; under CI its absence fails the test instead.
pub fn probe_streams(path: &std::path::Path) -> Option<Vec<(String, f64)>> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-show_entries",
            "stream=codec_type,duration",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output();
    let Ok(out) = out else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI installs ffmpeg (ffprobe)"
        );
        eprintln!("ffprobe not installed: {} not probed", path.display());
        return None;
    };
    assert!(
        out.status.success(),
        "ffprobe {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    Some(
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let (kind, duration) = l.split_once(',').unwrap_or((l, ""));
                let seconds = duration.trim().parse::<f64>().unwrap_or_else(|_| {
                    panic!("ffprobe gave no duration for a {kind} stream: {l:?}")
                });
                (kind.trim().to_string(), seconds)
            })
            .collect(),
    )
}

/// A Python that can import qi (`RGVLMD_QI_PYTHON`, else `RGVLMD_PYTHON`); none outside CI
/// skips the test, and CI without one fails.
pub fn python_with_qi() -> Option<PathBuf> {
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

/// The loopback qi stand-in of NAO (`tests/interop/nao_standin.py`): its address and the
/// file its calls are logged in; killed when dropped.
pub struct StandIn {
    /// The stand-in's process (a test may kill it: a lost robot).
    pub child: Child,
    /// The address a robot sink connects to.
    pub url: String,
    /// The calls log, one JSON object a line.
    pub log: PathBuf,
}

impl Drop for StandIn {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts the stand-in, its log in `dir`, and waits for its address.
pub fn start_standin(python: &Path, dir: &Path) -> StandIn {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/interop/nao_standin.py");
    let log = dir.join("calls.jsonl");
    let child = Command::new(python)
        .arg(script)
        .arg(&log)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let url_file = dir.join("calls.jsonl.url");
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

/// The stand-in's calls so far, in order (complete lines only).
pub fn calls_of(standin: &StandIn) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(&standin.log).unwrap_or_default();
    text.lines()
        .filter_map(|line| serde_json::from_str(line).ok())
        .collect()
}
