//! The `rgvlmd bvh` commands on the bundled capture and on bad input.

use std::path::Path;
use std::process::Command;

fn rgvlmd(args: &[&str]) -> (bool, String, String) {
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

fn sample() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/motion/mocapbank_sample.bvh")
        .display()
        .to_string()
}

#[test]
fn info_reports_shape_and_family() {
    let (ok, out, _) = rgvlmd(&["bvh", "info", &sample()]);
    assert!(ok);
    assert!(out.contains("joints:    19"), "{out}");
    assert!(out.contains("frames:    455"), "{out}");
    assert!(out.contains("family:    mocapbank"), "{out}");
    assert!(out.contains("left_upper_arm   LeftShoulder"), "{out}");
    assert!(out.contains("duration:  15.133 s"), "{out}");
}

#[test]
fn resample_and_positions_write_files() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = dir.path().join("half.bvh");
    let (ok, _, err) = rgvlmd(&[
        "bvh",
        "resample",
        &sample(),
        "--fps",
        "15",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // 454 intervals of 0.033333 s last 15.1332 s: 227 frames at 15 fps fit in it, not 228.
    let (ok, out, _) = rgvlmd(&["bvh", "info", bvh.to_str().unwrap()]);
    assert!(
        ok && out.contains("frames:    227") && out.contains("fps:       15.000"),
        "{out}"
    );

    let csv = dir.path().join("p.csv");
    let (ok, _, err) = rgvlmd(&[
        "bvh",
        "positions",
        &sample(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("frame,time,Hips_x,Hips_y,Hips_z,Chest_x"));
    assert_eq!(header.split(',').count(), 2 + 19 * 3);
    assert_eq!(lines.count(), 455);
}

#[test]
fn bad_input_gives_an_error_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.bvh");
    let text = std::fs::read_to_string(sample())
        .unwrap()
        .replacen("Zrotation", "Wrotation", 1);
    std::fs::write(&broken, text).unwrap();
    let (ok, _, err) = rgvlmd(&["bvh", "info", broken.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("broken.bvh: line 5: unknown channel `Wrotation`"),
        "{err}"
    );
    assert!(!err.contains("panicked"));

    let out = dir.path().join("never.bvh");
    let (ok, _, err) = rgvlmd(&[
        "bvh",
        "resample",
        broken.to_str().unwrap(),
        "--fps",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("line 5"));
    assert!(!out.exists(), "no output is written for bad input");

    let (ok, _, err) = rgvlmd(&["bvh", "info", "/no/such/file.bvh"]);
    assert!(!ok && err.contains("/no/such/file.bvh"), "{err}");
}
