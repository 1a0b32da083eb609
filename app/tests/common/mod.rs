//! Helpers shared by the app's integration tests.
#![allow(dead_code)]

use std::process::Command;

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
