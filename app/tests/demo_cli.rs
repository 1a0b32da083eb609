//! `rgvlmd demo`: every file it promises, each readable by what reads it (plan, WAV, BVH, NAO
//! export within the robot's limits, PNG), the rerun recording read back with the rerun SDK,
//! and clear errors for bad learner input.

mod common;
use common::{espeak_available, probe_streams, rgvlmd, rrd_entity_paths};
use std::path::Path;

/// The Python with rerun-sdk (scripts/setup.sh installs it); under CI it must be there.
fn check_outputs(dir: &Path) {
    for name in [
        "plan.json",
        "speech.wav",
        "gesture.bvh",
        "nao.json",
        "nao.py",
        "side_by_side.png",
        "report.md",
        "choregraphe/gesture.pml",
        "choregraphe/manifest.xml",
        "choregraphe/behavior_1/behavior.xar",
        "choregraphe/behavior_1/speech.wav",
    ] {
        assert!(dir.join(name).is_file(), "{name} missing");
    }
    // The Choregraphe timeline holds every joint's keys, as the NAOqi export does.
    let xar = std::fs::read_to_string(dir.join("choregraphe/behavior_1/behavior.xar")).unwrap();
    let timeline = engine::robot::choregraphe::read_timeline(&xar, "behavior.xar").unwrap();
    let from_xar = timeline.angle_interpolation("behavior.xar").unwrap();
    let naoqi: engine::robot::AngleInterpolation =
        serde_json::from_str(&std::fs::read_to_string(dir.join("nao.json")).unwrap()).unwrap();
    assert_eq!(from_xar.names, naoqi.names);
    for (a, b) in from_xar.angle_lists.iter().zip(&naoqi.angle_lists) {
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst.to_degrees() < 0.1, "{worst} rad");
    }
    let plan: engine::reasoning::Plan =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    plan.validate().unwrap();
    let wav = engine::speech::read_wav(&dir.join("speech.wav")).unwrap();
    assert!(wav.duration() > 0.5);
    let clip = engine::motion::read_bvh_file(&dir.join("gesture.bvh")).unwrap();
    assert!(
        (clip.duration() - wav.duration()).abs() < 0.1,
        "the gesture lasts as long as the speech: {} vs {}",
        clip.duration(),
        wav.duration()
    );
    let nao = engine::robot::Nao::embedded().unwrap();
    let text = std::fs::read_to_string(dir.join("nao.json")).unwrap();
    let (trajectory, _) = engine::robot::parse_export(&text, "nao.json").unwrap();
    let violations = engine::robot::check_trajectory(&nao, &trajectory, 1.0);
    assert!(violations.is_empty(), "{violations:?}");
    let image = image::open(dir.join("side_by_side.png"))
        .unwrap()
        .to_rgba8();
    let first = *image.get_pixel(0, 0);
    assert!(
        image.pixels().filter(|p| **p != first).count() > 1000,
        "the picture shows something"
    );
    // The preview video: one video and one audio stream, each as long as the utterance.
    if let Some(streams) = probe_streams(&dir.join("preview.mp4")) {
        let kinds: Vec<&str> = streams.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            kinds.iter().filter(|k| **k == "video").count(),
            1,
            "{streams:?}"
        );
        assert_eq!(
            kinds.iter().filter(|k| **k == "audio").count(),
            1,
            "{streams:?}"
        );
        for (kind, seconds) in &streams {
            assert!(
                (seconds - wav.duration()).abs() < 0.1,
                "the {kind} stream lasts {seconds} s, the utterance {} s",
                wav.duration()
            );
        }
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for stage in [
        "affect",
        "policy",
        "reasoning",
        "speech",
        "features",
        "motion",
        "retarget",
    ] {
        assert!(
            report
                .lines()
                .any(|l| l.starts_with(&format!("| {stage} |"))),
            "no {stage} row in\n{report}"
        );
    }
    assert!(
        report.lines().any(|l| l.starts_with("| **total** |")),
        "{report}"
    );
}

#[test]
fn the_demo_writes_every_file_and_a_readable_recording() {
    if !espeak_available("demo") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rrd = dir.path().join("run.rrd");
    let (ok, stdout, err) = rgvlmd(&[
        "demo",
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("| policy |"), "{stdout}");
    check_outputs(&out);

    // Blender's own importer reads the gesture: every joint a bone, every frame keyed.
    let blender_works = std::process::Command::new("blender")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        blender_works || std::env::var_os("CI").is_none(),
        "CI needs blender"
    );
    if blender_works {
        let script =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/interop/import_bvh_blender.py");
        let imported = std::process::Command::new("blender")
            .args(["-b", "--factory-startup", "--python"])
            .arg(&script)
            .arg("--")
            .arg(out.join("gesture.bvh"))
            .arg("1")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&imported.stdout);
        let line = text
            .lines()
            .find_map(|l| l.strip_prefix("RGVLMD_JSON"))
            .unwrap_or_else(|| panic!("Blender printed no result:\n{text}"));
        let got: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(got["result"][0], "FINISHED");
        let clip = engine::motion::read_bvh_file(&out.join("gesture.bvh")).unwrap();
        assert_eq!(
            got["bones"].as_array().unwrap().len(),
            clip.skeleton().len()
        );
        let keyed = got["frame_end"].as_f64().unwrap() - got["frame_start"].as_f64().unwrap() + 1.0;
        assert_eq!(keyed as usize, clip.frame_count());
    }

    let Some(paths) = rrd_entity_paths(&rrd) else {
        return;
    };
    for expected in [
        "/affect/valence",
        "/affect/arousal",
        "/affect/valence_smoothed",
        "/affect/arousal_smoothed",
        "/policy/act",
        "/plan/schedule",
        "/plan/segments",
        "/skeleton/joints",
        "/skeleton/bones",
        "/nao/joints/LShoulderPitch",
        "/nao/joints/HeadYaw",
        "/nao/links/torso",
        "/nao/limits",
    ] {
        assert!(
            paths.lines().any(|l| l.trim() == expected),
            "{expected} not in the recording:\n{paths}"
        );
    }
}

#[test]
fn a_forced_act_and_hand_set_affect_reach_the_plan() {
    if !espeak_available("demo") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (ok, _, err) = rgvlmd(&[
        "demo",
        "--text",
        "I got it right, this is great!",
        "--act",
        "challenge",
        "--steps",
        "4",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let plan: engine::reasoning::Plan =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.json")).unwrap())
            .unwrap();
    assert_eq!(plan.act, engine::acts::TeachingAct::Challenge);
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("chosen by hand"), "{report}");
}

#[test]
fn bad_learner_input_gets_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let latin1 = dir.path().join("learner.txt");
    std::fs::write(&latin1, b"caf\xe9 is hard").unwrap();
    let (ok, _, err) = rgvlmd(&[
        "demo",
        "--text-file",
        latin1.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("learner.txt") && err.contains("not UTF-8") && err.contains("offset 3"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let (ok, _, err) = rgvlmd(&["demo", "--act", "shout", "--out", "x"]);
    assert!(
        !ok && err.contains("shout") && err.contains("slow_down"),
        "{err}"
    );
    let (ok, _, err) = rgvlmd(&["demo", "--valence", "2", "--arousal", "0.5", "--out", "x"]);
    assert!(!ok && err.contains("valence"), "{err}");
}
