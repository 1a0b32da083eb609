//! Helpers shared by the app's integration tests.
#![allow(dead_code)]

use std::process::Command;

/// Runs the `rgvlmd` binary: (success, stdout, stderr).
pub fn rgvlmd(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rgvlmd"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
