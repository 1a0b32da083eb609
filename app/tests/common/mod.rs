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
