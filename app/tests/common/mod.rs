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
