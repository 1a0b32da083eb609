//! `rgvlmd motion train | sample | eval` from the command line, on a small procedural corpus.

mod common;
use common::{espeak_available, rgvlmd};

#[test]
fn train_resume_sample_and_eval_a_small_model() {
    if !espeak_available("motion train/sample") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("beat");
    let packed = dir.path().join("data.h5");
    let model = dir.path().join("tiny.safetensors");
    let config = dir.path().join("tiny.toml");
    let (c, p, m) = (
        corpus.to_str().unwrap(),
        packed.to_str().unwrap(),
        model.to_str().unwrap(),
    );
    let (ok, _, err) = rgvlmd(&[
        "corpus", "synth", "--out", c, "--clips", "12", "--seed", "3",
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = rgvlmd(&["corpus", "pack", c, "--out", p]);
    assert!(ok, "{err}");
    // The x0 target (the shipped one): an epsilon model this small explodes at the first
    // step, where x0 = (x - sqrt(1 - a) eps) / sqrt(a) with a near 0, after which every
    // sampler setting gives the same clip.
    std::fs::write(
        &config,
        "d_model = 32\nheads = 2\nlayers = 2\nff = 64\nwindow = 4\nlength = 24\nseed_frames = 8\n\
         steps = 6\nbatch = 2\nwarmup = 2\nvalidate_every = 3\nvalidation_windows = 2\n\
         hold_out_every = 4\ndiffusion_steps = 50\nprediction = \"x0\"\n",
    )
    .unwrap();
    let cfg = config.to_str().unwrap();
    let train = |flags: &[&str]| {
        let mut args = vec!["motion", "train", p, "--config", cfg, "--out", m];
        args.extend_from_slice(flags);
        rgvlmd(&args)
    };
    let (ok, out, err) = train(&["--stop-after", "3", "--snapshot-every", "2"]);
    assert!(ok, "{err}");
    assert!(out.contains("3 steps"), "{out}");
    let snapshot = |n: usize| dir.path().join(format!("tiny.step{n}.safetensors"));
    assert!(
        out.contains("snapshots written: 1 (") && out.contains("tiny.step2.safetensors"),
        "{out}"
    );
    assert!(snapshot(2).exists() && !snapshot(3).exists());
    // Snapshots count the whole run's steps: the resumed call writes those of steps 4 and 6.
    let (ok, out, err) = train(&["--resume", "--snapshot-every", "2"]);
    assert!(ok, "{err}");
    assert!(out.contains("3 steps"), "{out}");
    assert!(out.contains("snapshots written: 2 ("), "{out}");
    assert!(snapshot(4).exists() && snapshot(6).exists() && !snapshot(5).exists());
    let curve = std::fs::read_to_string(format!("{m}.curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 3, "{curve}");
    assert!(std::path::Path::new(&format!("{m}.curve.png")).exists());
    // A resume with another shape is refused with the field named.
    let (ok, _, err) = train(&["--resume", "--conditioning", "film"]);
    assert!(!ok);
    assert!(err.contains("conditioning"), "{err}");

    let plan = dir.path().join("plan.json");
    let (ok, out, err) = rgvlmd(&["reason", "plan", "--act", "explain", "--seed", "4"]);
    assert!(ok, "{err}");
    std::fs::write(&plan, out).unwrap();
    let bvh = dir.path().join("out.bvh");
    let (ok, out, err) = rgvlmd(&[
        "motion",
        "sample",
        m,
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        bvh.to_str().unwrap(),
        "--steps",
        "4",
        "--guidance",
        "2",
        "--lambda-c",
        "0.5",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("frames"), "{out}");
    let clip = engine::motion::read_bvh_file(&bvh).unwrap();
    assert!(clip.frame_count() > 24, "{}", clip.frame_count());
    assert!((clip.fps() - 30.0).abs() < 1e-6);
    assert!(clip.skeleton().find("RightForeArm").is_some());

    let eval = |extra: &[&str]| {
        let quick = [
            "motion", "eval", m, "--data", p, "--clips", "8", "--steps", "2",
        ];
        rgvlmd(&[&quick[..], extra].concat())
    };
    // The NAO-angle judge: one clip of each act, so its share is the mean of the acts'.
    let (ok, out, err) = eval(&["--nao-judge"]);
    assert!(ok, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("requested act recognised on NAO's delivered joint angles: "))
        .unwrap_or_else(|| panic!("no NAO judge line in {out}"));
    let share: f64 = line
        .split(": ")
        .nth(1)
        .unwrap()
        .split('%')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let by_act: Vec<f64> = line
        .split("by act: ")
        .nth(1)
        .unwrap()
        .split(", ")
        .map(|part| {
            part.rsplit(' ')
                .next()
                .unwrap()
                .trim_end_matches('%')
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(by_act.len(), 8, "{line}");
    assert!(by_act.iter().all(|p| *p == 0.0 || *p == 100.0), "{line}");
    let mean = by_act.iter().sum::<f64>() / 8.0;
    assert!(
        (share - mean).abs() < 0.06,
        "{share} against the acts' mean {mean}: {line}"
    );
    assert!(
        line.contains("the NAO judge on the retargeted corpus windows: "),
        "{line}"
    );
    let perturbed = out
        .lines()
        .find(|l| l.starts_with("the NAO judge on the same corpus windows perturbed: "))
        .unwrap_or_else(|| panic!("no perturbed line in {out}"));
    for part in [
        "filtered (sigma 0.7 frames) ",
        "filtered (sigma 1.4 frames) ",
        "with noise of sd 0.1 ",
    ] {
        let at = perturbed
            .find(part)
            .unwrap_or_else(|| panic!("{part} missing: {perturbed}"));
        let share: f64 = perturbed[at + part.len()..]
            .split('%')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((0.0..=100.0).contains(&share), "{perturbed}");
    }
    let (_, plain, _) = eval(&[]);
    assert!(
        !plain.contains("NAO's delivered"),
        "the judge runs only when asked"
    );

    let beat_plot = dir.path().join("lags.png");
    let (ok, out, err) = eval(&["--beat-plot", beat_plot.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("requested act recognised"), "{out}");
    let plot = image::open(&beat_plot).unwrap();
    assert_eq!((plot.width(), plot.height()), (720, 360));
    // Each line crosses the plot (the legend's swatches alone are a few dozen pixels).
    let rgb = plot.to_rgb8();
    for colour in [[220u8, 80, 40], [40, 90, 200]] {
        let columns = (0..rgb.width())
            .filter(|&x| (0..rgb.height()).any(|y| rgb.get_pixel(x, y).0 == colour))
            .count();
        assert!(
            columns > 400,
            "the line of colour {colour:?} spans {columns} columns of the beat plot"
        );
    }
    assert!(
        out.contains("split dev") && out.contains("beat consistency"),
        "{out}"
    );
    // The lag profile: eleven shifts from -0.5 to +0.5 s, each a generated and a corpus
    // consistency in [0, 1]; at +0.0 they are the aligned figures of the line above it.
    let field = |line: &str, after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest.split([',', ';', ' '])
            .find(|t| !t.is_empty())
            .unwrap()
            .parse()
            .unwrap()
    };
    let aligned = out
        .lines()
        .find(|l| l.starts_with("beat consistency with the speech's prominences"))
        .unwrap();
    let lags = out
        .lines()
        .find(|l| l.starts_with("beat consistency with the prominences moved by"))
        .unwrap();
    let pairs: Vec<(f64, f64, f64)> = lags
        .split_once("): ")
        .unwrap()
        .1
        .split(", ")
        .map(|p| {
            let (lag, values) = p.split_once(' ').unwrap();
            let (g, c) = values.split_once('/').unwrap();
            (lag.parse().unwrap(), g.parse().unwrap(), c.parse().unwrap())
        })
        .collect();
    assert_eq!(pairs.len(), 41, "{lags}");
    assert!((pairs[0].0 + 2.0).abs() < 1e-9 && (pairs[40].0 - 2.0).abs() < 1e-9);
    assert!(
        pairs
            .iter()
            .all(|p| (0.0..=1.0).contains(&p.1) && (0.0..=1.0).contains(&p.2))
    );
    assert!(
        (pairs[20].1 - field(aligned, "generated ")).abs() < 1.5e-3,
        "{aligned}\n{lags}"
    );
    assert!(
        (pairs[20].2 - field(aligned, "corpus ")).abs() < 1.5e-3,
        "{aligned}\n{lags}"
    );
    // The peaks line names lags where the two profiles are highest (to the printed digit).
    let peaks = out
        .lines()
        .find(|l| l.starts_with("beat lag profile peaks at "))
        .unwrap();
    let named = |what: &str| -> f64 {
        let at = peaks.find(&format!(" s ({what})")).unwrap();
        let start = peaks[..at].rfind(' ').unwrap() + 1;
        peaks[start..at].parse().unwrap()
    };
    for (what, pick) in [
        (
            "generated",
            (|p: &(f64, f64, f64)| p.1) as fn(&(f64, f64, f64)) -> f64,
        ),
        ("corpus", |p: &(f64, f64, f64)| p.2),
    ] {
        let lag = named(what);
        let at = pairs.iter().find(|p| (p.0 - lag).abs() < 1e-9).unwrap();
        let best = pairs.iter().map(pick).fold(f64::MIN, f64::max);
        assert!(pick(at) >= best - 1e-3, "{peaks}\n{lags}");
    }
    // The speech swap adds two lines and leaves every other figure as it was.
    let (ok, swapped, err) = eval(&["--speech-swap"]);
    assert!(ok, "{err}");
    let listening: Vec<&str> = swapped
        .lines()
        .filter(|l| l.starts_with("listening: "))
        .collect();
    assert_eq!(listening.len(), 2, "{swapped}");
    let (_, plain, _) = eval(&[]);
    let kept: Vec<&str> = swapped
        .lines()
        .filter(|l| !l.starts_with("listening: "))
        .collect();
    assert_eq!(kept, plain.lines().collect::<Vec<_>>());
    let (ok, out, err) = eval(&["--split", "test"]);
    assert!(ok && out.contains("split test"), "{err}");
    // The matched protocol asks each clip for its speech's own act; every figure comes with
    // an interval that holds it.
    let (ok, out, err) = eval(&["--protocol", "matched"]);
    assert!(ok && out.contains("matched protocol"), "{err}{out}");
    let line = out
        .lines()
        .find(|l| l.starts_with("requested act recognised"))
        .unwrap();
    let numbers: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|t| t.parse().ok())
        .collect();
    let (share, lo, hi) = (numbers[0], numbers[2], numbers[3]);
    assert!(lo <= share && share <= hi && hi <= 100.0, "{line}");
    assert!(out.contains("diversity") && out.contains("FGD"), "{out}");
    // Two model files are two training seeds, measured on the same windows and pooled: the
    // same model twice pools to its own share.
    let (ok, pooled, err) = rgvlmd(&[
        "motion", "eval", m, m, "--data", p, "--clips", "8", "--steps", "2",
    ]);
    assert!(ok, "{err}");
    assert!(
        pooled.contains("pooled over 2 seeds of 8 clips"),
        "{pooled}"
    );
    let share_of = |text: &str, prefix: &str| -> String {
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} line in {text}"));
        line[prefix.len()..].split('%').next().unwrap().to_string()
    };
    assert_eq!(
        share_of(&pooled, "requested act recognised: "),
        share_of(&plain, "requested act recognised: ")
    );
    assert!(
        pooled.contains(
            "gesture speed against the speech's energy, Pearson r at the corpus's peak lag"
        ),
        "{pooled}"
    );
    let (ok, _, err) = rgvlmd(&["motion", "eval", m, "--data", p, "--protocol", "paired"]);
    assert!(!ok && err.contains("expected crossed or matched"), "{err}");
    // Tuning runs on dev, one row per setting, and refuses test.
    let tune = |grids: &[&str]| {
        let quick = [
            "motion", "tune", m, "--data", p, "--clips", "8", "--steps", "2",
        ];
        rgvlmd(&[&quick[..], grids].concat())
    };
    let (ok, out, err) = tune(&["--guidance-grid", "1,3", "--smoothing-grid", "0"]);
    assert!(ok, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines.len(),
        5,
        "the fixed settings, a header, two settings and the pick: {out}"
    );
    assert_eq!(
        lines[0],
        "model: additive conditioning, 2 DDIM steps; 8 dev clips per setting"
    );
    assert!(
        lines[4]
            == "picked: guidance 1, smoothing 0, spacing 1 (act recognition within the best setting's interval, then the jerk ratio nearest 1)"
            || lines[4].starts_with("picked: guidance 3, smoothing 0, spacing 1 "),
        "{out}"
    );
    // Knobs held fixed over the sweep are named above its table.
    let one_setting = |extra: &[&str]| {
        let grids = ["--guidance-grid", "1", "--smoothing-grid", "0"];
        tune(&[&grids[..], extra].concat())
    };
    let (ok, out, err) = one_setting(&["--eta", "0.5", "--guidance-filter", "2"]);
    assert!(ok, "{err}");
    assert!(
        out.starts_with(
            "model: additive conditioning, 2 DDIM steps (eta 0.5, guidance over a 2-frame filter); 8 dev clips per setting\n"
        ),
        "{out}"
    );
    // A spacing grid adds a row per spacing, and the spacing reaches the sampler.
    let (ok, out, err) = one_setting(&["--spacing-grid", "1,3"]);
    assert!(ok, "{err}");
    let rows: Vec<Vec<&str>> = out
        .lines()
        .skip(2)
        .take(2)
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!((rows[0][2], rows[1][2]), ("1", "3"), "{out}");
    assert_ne!(
        rows[0][3..],
        rows[1][3..],
        "two spacings, one outcome: {out}"
    );
    let (ok, _, err) = rgvlmd(&["motion", "tune", m, "--data", p, "--split", "test"]);
    assert!(
        !ok && err.contains("tuning on the test split is refused"),
        "{err}"
    );

    // Bad input: a plan that is not one, an unknown act, a file that is not a model.
    std::fs::write(&plan, "{\"act\": 3}").unwrap();
    let (ok, _, err) = rgvlmd(&[
        "motion",
        "sample",
        m,
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        "x.bvh",
    ]);
    assert!(!ok);
    assert!(err.contains("not a teaching plan"), "{err}");
    let (ok, _, err) = rgvlmd(&[
        "motion",
        "sample",
        cfg,
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        "x.bvh",
    ]);
    assert!(!ok);
    assert!(err.contains("tiny.toml"), "{err}");
}

#[test]
fn a_bad_training_config_or_run_flag_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    // (config file, extra flags, what the error must name)
    let cases: [(&str, &[&str], &[&str]); 3] = [
        ("layers = \"four\"\n", &[], &["bad.toml", "layers"]),
        ("learning_rate = -1.0\n", &[], &["learning_rate"]),
        (
            "layers = 2\n",
            &["--snapshot-every", "0"],
            &["--snapshot-every 0"],
        ),
    ];
    for (text, flags, named) in cases {
        std::fs::write(&config, text).unwrap();
        let mut args = vec![
            "motion",
            "train",
            "missing.h5",
            "--config",
            config.to_str().unwrap(),
            "--out",
            "m.safetensors",
        ];
        args.extend_from_slice(flags);
        let (ok, _, err) = rgvlmd(&args);
        assert!(!ok, "{text} {flags:?} was accepted");
        for word in named {
            assert!(err.contains(word), "{text} {flags:?}: {err}");
        }
    }
}

/// A teacher's "recording" made here: espeak-ng's speech re-encoded as a recorder writes it
/// (44.1 kHz stereo 24-bit) with its word timings as a Praat TextGrid; returns the WAV, the
/// TextGrid and the recording's duration.
fn recording(dir: &std::path::Path, text: &str) -> (std::path::PathBuf, std::path::PathBuf, f64) {
    let (wav, tsv) = (dir.join("tts.wav"), dir.join("tts.tsv"));
    let (ok, _, err) = rgvlmd(&[
        "speak",
        text,
        "--out",
        wav.to_str().unwrap(),
        "--timings",
        tsv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let audio = engine::speech::read_wav(&wav).unwrap();
    let words =
        engine::speech::read_tsv(&std::fs::read_to_string(&tsv).unwrap(), "tts.tsv").unwrap();
    let hi = engine::speech::resample(&audio, 44_100).unwrap();
    let recorded = dir.join("teacher.wav");
    std::fs::write(
        &recorded,
        engine::speech::encoded_wav_bytes(&hi, 2, 24).unwrap(),
    )
    .unwrap();
    let grid = dir.join("teacher.TextGrid");
    std::fs::write(
        &grid,
        engine::speech::format_textgrid(&words, audio.duration()),
    )
    .unwrap();
    (recorded, grid, audio.duration())
}

#[test]
fn a_recorded_voice_drives_the_gesture_with_or_without_its_alignment() {
    if !espeak_available("motion sample --speech") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (wav, grid, duration) = recording(dir.path(), "Well done, that is exactly right!");
    let bvh = dir.path().join("g.bvh");
    let (ok, out, err) = rgvlmd(&[
        "motion",
        "sample",
        "--speech",
        wav.to_str().unwrap(),
        "--words",
        grid.to_str().unwrap(),
        "--act",
        "praise",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("warning"), "{err}");
    let clip = engine::motion::read_bvh_file(&bvh).unwrap();
    assert_eq!(clip.frame_count(), (duration * 30.0).round() as usize);
    assert!(out.contains("of praise"), "{out}");
    // The session made it, each stage once: nothing runs a stage beside it.
    assert!(
        out.lines()
            .any(|l| l
                == "stages run: affect, policy, reasoning, speech, features, motion, retarget"),
        "{out}"
    );
    // Without the alignment: the audio alone, and a warning that says so.
    let (ok, _, err) = rgvlmd(&[
        "motion",
        "sample",
        "--speech",
        wav.to_str().unwrap(),
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("warning") && err.contains("no word alignment"),
        "{err}"
    );
}

#[test]
fn recordings_and_alignments_that_do_not_belong_together_are_refused() {
    if !espeak_available("motion sample --speech") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (wav, grid, duration) = recording(dir.path(), "Well done, that is exactly right!");
    let bvh = dir.path().join("g.bvh");
    let sample = |wav: &std::path::Path, words: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "motion",
            "sample",
            "--speech",
            wav.to_str().unwrap(),
            "--words",
            words.to_str().unwrap(),
            "--out",
            bvh.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (ok, _, err) = rgvlmd(&args);
        assert!(!ok, "accepted {args:?}");
        assert!(!bvh.exists(), "a refused sample wrote the BVH");
        err
    };
    // An alignment that runs past the recording's end.
    let words = engine::speech::read_textgrid(&std::fs::read_to_string(&grid).unwrap(), "g")
        .unwrap()
        .into_iter()
        .map(|mut w| {
            w.start += duration;
            w.end += duration;
            w
        })
        .collect::<Vec<_>>();
    let late = dir.path().join("late.TextGrid");
    std::fs::write(
        &late,
        engine::speech::format_textgrid(&words, 2.0 * duration + 1.0),
    )
    .unwrap();
    let err = sample(&wav, &late, &[]);
    assert!(
        err.contains("late.TextGrid") && err.contains("after the audio"),
        "{err}"
    );
    // The same words over a stretch of silence: the alignment of another recording.
    let audio = engine::speech::read_wav(&wav).unwrap();
    let mut padded = audio.clone();
    padded
        .samples
        .extend(std::iter::repeat_n(0.0, audio.samples.len() + 44_100));
    let long = dir.path().join("padded.wav");
    std::fs::write(
        &long,
        engine::speech::encoded_wav_bytes(&padded, 1, 16).unwrap(),
    )
    .unwrap();
    let err = sample(&long, &late, &[]);
    assert!(
        err.contains("late.TextGrid") && err.contains("lies on silence"),
        "{err}"
    );
    // A WAV that is not one.
    let broken = dir.path().join("broken.wav");
    std::fs::write(&broken, b"RIFF....WAVEnot audio at all").unwrap();
    let err = sample(&broken, &grid, &[]);
    assert!(err.contains("broken.wav"), "{err}");
    // A plan whose words are not the recording's.
    let plan = dir.path().join("plan.json");
    std::fs::write(
        &plan,
        r#"{"act":"praise","speech":"Great work on that one.","segments":[{"act":"praise","text":"Great work on that one."}],"source":{"kind":"authored"}}"#,
    )
    .unwrap();
    let err = sample(&wav, &grid, &["--plan", plan.to_str().unwrap()]);
    assert!(
        err.contains("not the recording's") && err.contains("teacher.wav"),
        "{err}"
    );
}
