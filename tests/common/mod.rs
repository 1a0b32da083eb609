//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared reference folder when `RGVLMD_SHARED` points at it; `None` otherwise.
/// When the variable is set, a missing file is a test failure, not a skip.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(std::env::var_os("RGVLMD_SHARED")?);
    assert!(
        dir.is_dir(),
        "RGVLMD_SHARED={} is not a directory",
        dir.display()
    );
    Some(dir)
}

/// A file under the shared folder, which must exist.
pub fn shared_file(relative: &str) -> Option<PathBuf> {
    let path = shared_dir()?.join(relative);
    assert!(path.is_file(), "missing shared file {}", path.display());
    Some(path)
}

/// An external program a test needs: the path in `env_var` if set, else `default` when it runs.
/// Under CI (`CI` set) a missing program fails the test, so interop is never skipped silently.
pub fn external_tool(env_var: &str, default: &str, probe: &[&str]) -> Option<PathBuf> {
    let program = std::env::var_os(env_var)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(default));
    let works = std::process::Command::new(&program)
        .args(probe)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if works {
        return Some(program);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{} ({env_var}) is needed for this test under CI and does not run",
        program.display()
    );
    eprintln!(
        "{} not available: interop check skipped outside CI",
        program.display()
    );
    None
}

/// A BEAT-named clip with varied rotations on every joint, for interop checks.
pub fn moving_beat_clip(frames: usize) -> engine::motion::Clip {
    let skeleton = engine::motion::beat_skeleton(engine::motion::Proportions::default());
    let mut values = Vec::new();
    for f in 0..frames {
        for (j, joint) in skeleton.joints().iter().enumerate() {
            for (k, c) in joint.channels.iter().enumerate() {
                let phase = f as f64 * 0.3 + j as f64 * 0.7 + k as f64;
                values.push(if c.is_rotation() {
                    (phase.sin() * 40.0 * 1e4).round() / 1e4
                } else if j == 0 {
                    joint.offset[c.axis()] + phase.cos() * 5.0
                } else {
                    joint.offset[c.axis()]
                });
            }
        }
    }
    engine::motion::Clip::new(skeleton, 1.0 / 30.0, values).unwrap()
}
