//! The writer's BVH reads back in common tools: the Python `bvh` package and Blender's importer.
//! CI installs both; outside CI a missing tool skips with a message.

mod common;

use std::path::Path;
use std::process::Command;

use engine::motion::{Clip, clip_positions, read_bvh_file, write_bvh_file};

fn json_of(output: std::process::Output, marker: &str) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "tool failed: {}\n{stdout}",
        String::from_utf8_lossy(&output.stderr)
    );
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix(marker))
        .unwrap_or_else(|| panic!("no {marker:?} line in:\n{stdout}"));
    serde_json::from_str(line).unwrap()
}

/// A gesture of the default RAPID-Motion model on its skeleton, as `rgvlmd demo` writes it.
fn generated_gesture() -> Clip {
    use engine::diffusion::{RapidMotion, SampleOptions, sample::synthetic_conditions};
    let model = RapidMotion::default_model(&Default::default()).unwrap();
    let conditions = synthetic_conditions(&model, 45, engine::acts::TeachingAct::Explain);
    let options = SampleOptions {
        steps: 4,
        ..SampleOptions::default()
    };
    let rows = model.generate(&conditions, None, &options).unwrap();
    model.to_clip(&rows).unwrap()
}

fn clips_to_check() -> Vec<(String, Clip)> {
    let mut clips = vec![
        ("beat".to_string(), common::moving_beat_clip(12)),
        ("rapid_motion".to_string(), generated_gesture()),
    ];
    if let Some(path) = common::shared_file("data/bvh/test_mocapbank.bvh") {
        clips.push(("mocapbank".into(), read_bvh_file(&path).unwrap()));
    }
    if let Some(path) = common::shared_file("data/bvh/test_freebvh.bvh") {
        clips.push(("mixamo".into(), read_bvh_file(&path).unwrap()));
    }
    clips
}

#[test]
fn python_bvh_package_reads_what_we_write() {
    let Some(python) = common::external_tool("RGVLMD_PYTHON", "python3", &["-c", "import bvh"])
    else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/read_bvh_python.py");
    let dir = tempfile::tempdir().unwrap();
    for (name, clip) in clips_to_check() {
        let file = dir.path().join(format!("{name}.bvh"));
        write_bvh_file(&clip, &file).unwrap();
        let out = Command::new(&python)
            .arg(&script)
            .arg(&file)
            .output()
            .unwrap();
        let got = json_of(out, "");
        let skeleton = clip.skeleton();
        let names: Vec<&str> = skeleton.joints().iter().map(|j| j.name.as_str()).collect();
        let got_names: Vec<&str> = got["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(got_names, names, "{name}");
        for (joint, channels) in skeleton
            .joints()
            .iter()
            .zip(got["channels"].as_array().unwrap())
        {
            let expected: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
            let found: Vec<&str> = channels
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            assert_eq!(found, expected, "{name}: {}", joint.name);
        }
        for (joint, offset) in skeleton
            .joints()
            .iter()
            .zip(got["offsets"].as_array().unwrap())
        {
            for axis in 0..3 {
                assert!((offset[axis].as_f64().unwrap() - joint.offset[axis]).abs() < 1e-9);
            }
        }
        assert_eq!(
            got["frames"].as_u64().unwrap() as usize,
            clip.frame_count(),
            "{name}"
        );
        assert!((got["frame_time"].as_f64().unwrap() - clip.frame_time()).abs() < 1e-12);
        let last = clip.frame(clip.frame_count() - 1).unwrap();
        for (key, frame) in [("first", clip.frame(0).unwrap()), ("last", last)] {
            let values = got[key].as_array().unwrap();
            assert_eq!(values.len(), frame.len());
            for (a, b) in values.iter().zip(frame) {
                assert!((a.as_f64().unwrap() - b).abs() < 1e-9, "{name} {key}");
            }
        }
    }
}

#[test]
fn blender_importer_reads_what_we_write_with_the_same_pose() {
    let Some(blender) = common::external_tool("RGVLMD_BLENDER", "blender", &["--version"]) else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/import_bvh_blender.py");
    let dir = tempfile::tempdir().unwrap();
    for (name, clip) in clips_to_check() {
        let file = dir.path().join(format!("{name}.bvh"));
        write_bvh_file(&clip, &file).unwrap();
        let frame = clip.frame_count() / 2;
        let out = Command::new(&blender)
            .args(["-b", "--factory-startup", "--python"])
            .arg(&script)
            .arg("--")
            .arg(&file)
            .arg((frame + 1).to_string())
            .output()
            .unwrap();
        let got = json_of(out, "RGVLMD_JSON");
        assert_eq!(got["result"][0], "FINISHED", "{name}");
        let skeleton = clip.skeleton();
        assert_eq!(
            got["bones"].as_array().unwrap().len(),
            skeleton.len(),
            "{name}"
        );
        let keyed = got["frame_end"].as_f64().unwrap() - got["frame_start"].as_f64().unwrap() + 1.0;
        assert_eq!(keyed as usize, clip.frame_count(), "{name}: keyed frames");
        // Blender converts BVH's Y-up frame to its Z-up frame: (x, y, z) -> (x, -z, y).
        let positions = clip_positions(&clip);
        let pose = &positions[frame * skeleton.len()..(frame + 1) * skeleton.len()];
        let mut worst: f64 = 0.0;
        for (joint, p) in skeleton.joints().iter().zip(pose) {
            let head = &got["heads"][&joint.name];
            let blender_xyz = [p.x, -p.z, p.y];
            for axis in 0..3 {
                worst = worst.max((head[axis].as_f64().unwrap() - blender_xyz[axis]).abs());
            }
        }
        assert!(
            worst < 1e-2,
            "{name}: Blender's pose differs from ours by {worst} file units"
        );
    }
}
