//! The `rgvlmd bvh` commands on the bundled capture and on bad input.

mod common;

use common::rgvlmd;

use std::path::Path;
use std::process::Command;

fn sample() -> String {
    common::sample_bvh().display().to_string()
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
    // 0.033333 s is 30 fps written to six decimals: 454 intervals of 1/30 s hold 228 frames
    // at 15 fps, the last on the source's last frame.
    let (ok, out, _) = rgvlmd(&["bvh", "info", bvh.to_str().unwrap()]);
    assert!(
        ok && out.contains("frames:    228") && out.contains("fps:       15.000"),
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
fn resampling_a_rounded_30_fps_file_to_30_fps_is_the_identity() {
    // The sample is the shared mocapbank file (`Frame Time: 0.033333`, 455 frames).
    let dir = tempfile::tempdir().unwrap();
    let bvh = dir.path().join("same.bvh");
    let (ok, _, err) = rgvlmd(&[
        "bvh",
        "resample",
        &sample(),
        "--fps",
        "30",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let source = engine::motion::read_bvh_file(Path::new(&sample())).unwrap();
    let written = engine::motion::read_bvh_file(&bvh).unwrap();
    assert_eq!(written.frame_count(), 455);
    for k in 0..455 {
        let (a, b) = (source.frame(k).unwrap(), written.frame(k).unwrap());
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "frame {k} moved by {worst}");
    }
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

#[test]
fn retarget_writes_every_format_and_prints_the_limit_report() {
    let dir = tempfile::tempdir().unwrap();
    for (format, check) in [
        ("naoqi", "\"angleLists\""),
        ("bezier", "\"keys\""),
        ("python", "motion.angleInterpolation(CALL[\"names\"]"),
        ("csv", "time,HeadYaw,HeadPitch,LShoulderPitch"),
    ] {
        let out = dir.path().join(format!("nao.{format}"));
        let (ok, stdout, stderr) = rgvlmd(&[
            "retarget",
            &sample(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            format,
        ]);
        assert!(ok, "{stderr}");
        assert!(
            stdout.contains("455 frames (mocapbank)") && stdout.contains("limit report"),
            "{stdout}"
        );
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text.contains(check),
            "{format}: {}",
            &text[..text.len().min(200)]
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("nao.csv")).unwrap();
    assert_eq!(csv.lines().count(), 456);
}

#[test]
fn retarget_bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.json");
    let renamed = dir.path().join("odd.bvh");
    let text = std::fs::read_to_string(sample())
        .unwrap()
        .replace("LeftElbow", "LeftLowerArm");
    std::fs::write(&renamed, text).unwrap();
    let (ok, _, err) = rgvlmd(&[
        "retarget",
        renamed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("matches no known family") && err.contains("left_forearm (LeftElbow)"),
        "{err}"
    );
    assert!(!out.exists());

    let (ok, _, err) = rgvlmd(&[
        "retarget",
        &sample(),
        "--out",
        out.to_str().unwrap(),
        "--urdf",
        "/no/robot.urdf",
    ]);
    assert!(!ok && err.contains("/no/robot.urdf"), "{err}");

    let config = dir.path().join("c.toml");
    std::fs::write(&config, "speed_fraction = 2.0\n").unwrap();
    let (ok, _, err) = rgvlmd(&[
        "retarget",
        &sample(),
        "--out",
        out.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("speed_fraction must be in (0, 0.667]"),
        "{err}"
    );
    assert!(!out.exists());
    assert!(!err.contains("panicked"));
}

#[test]
fn render_writes_a_png_and_a_sequence_with_video() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("f.png");
    let (ok, out, err) = rgvlmd(&[
        "render",
        &sample(),
        "--frame",
        "10",
        "--out",
        png.to_str().unwrap(),
        "--size",
        "320x180",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("rendered 1 frame(s) at 320x180"), "{out}");
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (320, 180));

    let seq = dir.path().join("seq");
    let (ok, out, err) = rgvlmd(&[
        "render",
        &sample(),
        "--frames",
        "5..9",
        "--out",
        seq.to_str().unwrap(),
        "--size",
        "160x90",
    ]);
    assert!(ok, "{err}");
    for f in 5..9 {
        assert!(seq.join(format!("frame_{f:05}.png")).is_file(), "frame {f}");
    }
    assert!(!seq.join("frame_00009.png").exists());
    let has_ffmpeg = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_ffmpeg || std::env::var_os("CI").is_none(),
        "CI installs ffmpeg"
    );
    if has_ffmpeg {
        let mp4 = std::fs::read(seq.join("clip.mp4")).unwrap();
        assert_eq!(&mp4[4..8], b"ftyp", "an MP4 file");
        assert!(out.contains("clip.mp4"));
    }
}

/// A tone of `seconds` as a 16 kHz WAV file.
fn tone(path: &Path, seconds: f64) {
    let samples = (0..(16_000.0 * seconds) as usize)
        .map(|i| 0.3 * (i as f32 * 440.0 * std::f32::consts::TAU / 16_000.0).sin())
        .collect();
    let audio = engine::speech::Audio {
        sample_rate: 16_000,
        samples,
    };
    engine::speech::write_wav(path, &audio).unwrap();
}

#[test]
fn a_rendered_video_carries_the_speech_and_lasts_as_long_as_the_longer_of_speech_and_motion() {
    let dir = tempfile::tempdir().unwrap();
    // 30 frames at the sample's 30 fps: one second of motion.
    for (speech_seconds, expected) in [(0.5, 1.0), (1.6, 1.6)] {
        let wav = dir.path().join(format!("speech_{speech_seconds}.wav"));
        tone(&wav, speech_seconds);
        let seq = dir.path().join(format!("seq_{speech_seconds}"));
        let (ok, out, err) = rgvlmd(&[
            "render",
            &sample(),
            "--frames",
            "0..30",
            "--out",
            seq.to_str().unwrap(),
            "--size",
            "160x90",
            "--wav",
            wav.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let Some(streams) = common::probe_streams(&seq.join("clip.mp4")) else {
            assert!(out.contains("ffmpeg not found"), "{out}");
            return;
        };
        let kinds: Vec<&str> = streams.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(kinds, ["video", "audio"], "{streams:?}");
        for (kind, seconds) in &streams {
            assert!(
                (seconds - expected).abs() < 0.1,
                "speech of {speech_seconds} s: the {kind} stream lasts {seconds} s, expected {expected}"
            );
        }
    }
    let (ok, _, err) = rgvlmd(&[
        "render",
        &sample(),
        "--frames",
        "0..3",
        "--out",
        dir.path().join("bad").to_str().unwrap(),
        "--wav",
        dir.path().join("missing.wav").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("missing.wav"), "{err}");
    assert!(!dir.path().join("bad/clip.mp4").exists());
}

#[test]
fn render_bad_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let o = out.to_str().unwrap();
    let input = sample();
    for (args, expected) in [
        (vec!["--frame", "9999"], "past the clip's last frame 454"),
        (vec!["--frames", "9..3"], "--frames must be A..B"),
        (vec!["--size", "0x10"], "--size must be WIDTHxHEIGHT"),
    ] {
        let mut all = vec!["render", input.as_str(), "--out", o];
        all.extend(args);
        let (ok, _, err) = rgvlmd(&all);
        assert!(!ok && err.contains(expected), "{expected}: {err}");
    }
    assert!(!out.exists());
}

#[test]
fn policy_run_prints_an_act_and_a_reason_per_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("va.csv");
    std::fs::write(
        &csv,
        "valence,arousal\n0.6,0.3\n-0.8,0.9\n-0.8,0.95\n-0.8,0.95\n",
    )
    .unwrap();
    let (ok, out, err) = rgvlmd(&["policy", "run", csv.to_str().unwrap()]);
    assert!(ok, "{err}");
    let acts: Vec<&str> = out
        .lines()
        .skip(1)
        .map(|l| l.split_whitespace().nth(5).unwrap())
        .collect();
    assert_eq!(acts[0], "praise", "{out}");
    assert_eq!(acts[3], "slow_down", "{out}");
    assert!(out.contains("regulation"), "{out}");

    std::fs::write(&csv, "valence,arousal\n0.6,oops\n").unwrap();
    let (ok, _, err) = rgvlmd(&["policy", "run", csv.to_str().unwrap()]);
    assert!(
        !ok && err.contains("va.csv: line 2") && err.contains("column `arousal`"),
        "{err}"
    );
}

#[test]
fn a_training_curve_is_redrawn_from_its_csv_and_a_bad_row_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("m.curve.csv");
    let mut text = String::from("step,train,reconstruction,act,validation\n");
    for i in 1..=8 {
        let loss = 1.0 / i as f64;
        let validation = if i % 2 == 0 {
            format!("{}", 1.1 * loss)
        } else {
            String::new()
        };
        text.push_str(&format!("{},{loss},{loss},0.1,{validation}\n", 250 * i));
    }
    std::fs::write(&csv, &text).unwrap();
    let (ok, out, err) = rgvlmd(&["motion", "curve", csv.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("8 points"), "{out}");
    let png = image::open(dir.path().join("m.curve.png"))
        .unwrap()
        .to_rgba8();
    assert_eq!(png.dimensions(), (720, 360));
    let has = |c: [u8; 3]| png.pixels().any(|p| p.0[..3] == c);
    assert!(has([40, 90, 200]) && has([220, 80, 40]), "both lines drawn");

    std::fs::write(&csv, text.replace("500,0.5,", "500,half,")).unwrap();
    let out_png = dir.path().join("bad.png");
    let (ok, _, err) = rgvlmd(&[
        "motion",
        "curve",
        csv.to_str().unwrap(),
        "--out",
        out_png.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("line 3") && err.contains("train is not a number"),
        "{err}"
    );
    assert!(!out_png.exists());
}
