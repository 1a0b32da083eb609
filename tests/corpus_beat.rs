//! A BEAT-layout folder made here, with one clip for each of BEAT's known defects: it is read,
//! every defect reported and handled, packed into HDF5, and the packed file reads back to the
//! same arrays. Folders and files of other layouts are refused with what is missing.

use engine::acts::TeachingAct;
use engine::corpus::beat::scan_beat;
use engine::corpus::{ActPatterns, WindowSampler, pack_corpus, read_beat, read_packed};
use engine::motion::{Clip, Proportions, beat_skeleton, clip_positions, write_bvh_file};
use engine::speech::{Audio, Word, WordVectors, format_textgrid, write_wav};
use std::path::Path;

/// A clip on the BEAT skeleton at 120 fps whose right arm swings, lasting `seconds`.
fn motion(seconds: f64, extra_turns: f64) -> Clip {
    let skeleton = beat_skeleton(Proportions::default());
    let frames = (seconds * 120.0).round() as usize;
    let mut clip = Clip::rest(skeleton.clone(), 1.0 / 120.0, frames).unwrap();
    let arm = skeleton.find("RightArm").unwrap();
    let z = skeleton.channel_start(arm) + 5;
    let n = skeleton.channel_count();
    let mut values = clip.values().to_vec();
    for f in 0..frames {
        values[f * n + z] = 40.0 * (f as f64 / 120.0 * 3.0).sin() + 360.0 * extra_turns;
    }
    clip = Clip::new(skeleton, 1.0 / 120.0, values).unwrap();
    clip
}

fn speech(seconds: f64) -> Audio {
    let sr = 16000;
    Audio {
        sample_rate: sr,
        samples: (0..(seconds * sr as f64) as usize)
            .map(|i| 0.3 * (i as f32 * 0.05).sin() * ((i / 800) % 2) as f32)
            .collect(),
    }
}

fn words(text: &str, start: f64) -> Vec<Word> {
    text.split_whitespace()
        .enumerate()
        .map(|(i, w)| Word {
            text: w.into(),
            start: start + i as f64 * 0.4,
            end: start + i as f64 * 0.4 + 0.35,
        })
        .collect()
}

/// Writes one clip's files; `skip` names extensions to leave out.
fn write_clip(dir: &Path, stem: &str, clip: &Clip, audio_seconds: f64, text: &str, skip: &[&str]) {
    let speaker = stem.split('_').next().unwrap();
    let folder = dir.join(speaker);
    std::fs::create_dir_all(&folder).unwrap();
    let path = |ext: &str| folder.join(format!("{stem}.{ext}"));
    if !skip.contains(&"bvh") {
        write_bvh_file(clip, &path("bvh")).unwrap();
    }
    if !skip.contains(&"wav") {
        write_wav(&path("wav"), &speech(audio_seconds)).unwrap();
    }
    if !skip.contains(&"TextGrid") {
        std::fs::write(
            path("TextGrid"),
            format_textgrid(&words(text, 0.2), audio_seconds),
        )
        .unwrap();
    }
}

fn fixture(dir: &Path) {
    // 1: clean, acts from the transcript patterns.
    write_clip(
        dir,
        "1_wayne_0_1_1",
        &motion(3.0, 0.0),
        3.0,
        "Well done, that is exactly right!",
        &[],
    );
    // 2: no audio: skipped.
    write_clip(
        dir,
        "1_wayne_0_2_2",
        &motion(3.0, 0.0),
        3.0,
        "Take your time.",
        &["wav"],
    );
    // 3: motion a second longer than the audio: trimmed.
    write_clip(
        dir,
        "2_scott_0_3_3",
        &motion(4.0, 0.0),
        3.0,
        "Let me explain it step by step.",
        &[],
    );
    // 4: Euler angles two turns past the range: wrapped.
    write_clip(
        dir,
        "2_scott_0_4_4",
        &motion(3.0, 2.0),
        3.0,
        "Does that make sense?",
        &[],
    );
    std::fs::write(
        dir.join("2/2_scott_0_4_4.txt"),
        "deictic\tnot-a-time\t1\t1\t1\n",
    )
    .unwrap();
    // 5: act labels from a file, and a valid semantic file and emotion file.
    write_clip(
        dir,
        "2_scott_0_5_5",
        &motion(3.0, 0.0),
        3.0,
        "Great job. Now try a harder one.",
        &[],
    );
    std::fs::write(
        dir.join("2/2_scott_0_5_5.acts.csv"),
        "act,start,end\npraise,0.2,0.95\nchallenge,1.0,2.55\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("2/2_scott_0_5_5.txt"),
        "beat\t0.2\t0.55\t0.35\t1.0\tgreat\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("2/2_scott_0_5_5.csv"),
        "name,start,end,duration,score\nhappiness,0,3,3,1\n",
    )
    .unwrap();
    // Noise BEAT folders have: other files and folders.
    std::fs::write(dir.join("readme.md"), "notes").unwrap();
    std::fs::create_dir_all(dir.join("extras")).unwrap();
    std::fs::write(dir.join("1/notes.txt"), "x").unwrap();
}

#[test]
fn every_defect_is_reported_and_handled() {
    let dir = tempfile::tempdir().unwrap();
    fixture(dir.path());
    let patterns = ActPatterns::default();
    let (clips, report) = read_beat(dir.path(), None, 30.0, &patterns).unwrap();
    let text = report.to_string();
    assert_eq!(report.read, 4, "{text}");
    assert_eq!(report.skipped.len(), 1, "{text}");
    assert_eq!(report.skipped[0].0, "1_wayne_0_2_2");
    assert_eq!(report.skipped[0].1, "no .wav file", "{text}");
    let note = |stem: &str, what: &str| {
        report
            .notes
            .iter()
            .any(|(s, n)| s == stem && n.contains(what))
    };
    assert!(note("2_scott_0_3_3", "trimmed to 90"), "{text}");
    assert!(note("2_scott_0_4_4", "wrapped"), "{text}");
    assert!(note("2_scott_0_4_4", ".txt ignored"), "{text}");
    let by = |stem: &str| clips.iter().find(|c| c.name.stem == stem).unwrap();
    assert_eq!(by("2_scott_0_3_3").motion.frame_count(), 90);
    assert!((by("1_wayne_0_1_1").motion.fps() - 30.0).abs() < 1e-9);
    // Wrapping keeps the pose: clips 1 and 4 move their arm the same way.
    let (a, b) = (
        clip_positions(&by("1_wayne_0_1_1").motion),
        clip_positions(&by("2_scott_0_4_4").motion),
    );
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");
    let five = by("2_scott_0_5_5");
    assert!(five.acts_from_file);
    assert_eq!(
        five.word_acts[..2],
        [TeachingAct::Praise, TeachingAct::Praise]
    );
    assert_eq!(five.word_acts[2], TeachingAct::Challenge);
    assert_eq!(five.semantic.len(), 1);
    assert_eq!(five.emotion, Some(1));
    let one = by("1_wayne_0_1_1");
    assert!(!one.acts_from_file);
    assert_eq!(one.clip_act, TeachingAct::Praise);
    assert_eq!(by("2_scott_0_3_3").clip_act, TeachingAct::Explain);
    // Speaker selection.
    let (only, _) = read_beat(dir.path(), Some(&[1]), 30.0, &patterns).unwrap();
    assert!(only.iter().all(|c| c.name.speaker == 1) && only.len() == 1);
}

#[test]
fn the_packed_file_round_trips_and_windows_are_sampled() {
    let dir = tempfile::tempdir().unwrap();
    fixture(dir.path());
    let out = dir.path().join("data.h5");
    let vectors = WordVectors::embedded();
    let mut calls = 0;
    let (report, packed) = pack_corpus(
        dir.path(),
        &out,
        30.0,
        &vectors,
        &ActPatterns::default(),
        None,
        &mut |_, total| {
            calls += 1;
            assert_eq!(total, 5);
        },
    )
    .unwrap();
    assert_eq!((report.read, calls), (4, 5));
    let back = read_packed(&out).unwrap();
    assert_eq!(back, packed, "the file holds exactly what was packed");
    let r = &back.representation;
    assert_eq!(
        (r.gesture_dim(), r.audio_dim(), r.text_dim()),
        (99, 109, 51)
    );
    assert_eq!(back.clips.len(), 4);
    let trimmed = back
        .clips
        .iter()
        .find(|c| c.stem == "2_scott_0_3_3")
        .unwrap();
    assert_eq!(trimmed.frames, 90);
    assert_eq!(trimmed.gesture.len(), 90 * 99);
    assert_eq!(trimmed.speaker_id, 2);
    assert!(back.skeleton_bvh.contains("ROOT Hips") && back.skeleton_bvh.contains("Frames: 0"));
    let five = back
        .clips
        .iter()
        .find(|c| c.stem == "2_scott_0_5_5")
        .unwrap();
    assert_eq!(
        five.act_clip,
        engine::reasoning::one_hot(TeachingAct::Challenge)
    );
    // Frame 40 (1.35 s) is inside "Now try a harder one": challenge.
    assert_eq!(
        five.act_frames[40 * 8 + TeachingAct::Challenge.index()],
        1.0
    );
    assert_eq!(five.act_frames[10 * 8 + TeachingAct::Praise.index()], 1.0);
    // The rest pose's 6D rotation of an unmoved joint is the identity's.
    assert_eq!(five.gesture[..6], [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    assert!(back.summary().contains("99 columns: 16 joints x 6D"));

    let mut a = WindowSampler::new(&back, 60, 10, 3).unwrap();
    let mut b = WindowSampler::new(&back, 60, 10, 3).unwrap();
    for _ in 0..20 {
        let (wa, wb) = (a.sample(), b.sample());
        assert_eq!(wa, wb);
        assert_eq!(wa.gesture.len(), 70 * 99);
        assert_eq!(wa.audio.len(), 70 * 109);
        assert_eq!(wa.act_frames.len(), 70 * 8);
        assert_eq!(wa.seed, 10);
        assert!(wa.start + 70 <= back.clips[wa.clip].frames);
    }
    assert!(WindowSampler::new(&back, 200, 10, 3).is_err());

    // Act-balanced draws: every act that is the main act of some window is drawn on request.
    let main_act = |w: &engine::corpus::Window| {
        let mut counts = [0.0f32; 8];
        for row in w.act_frames[w.seed * 8..].chunks(8) {
            for (c, v) in counts.iter_mut().zip(row) {
                *c += v;
            }
        }
        (0..8)
            .max_by(|&x, &y| counts[x].total_cmp(&counts[y]))
            .unwrap()
    };
    let mut possible = std::collections::BTreeSet::new();
    for (i, clip) in back.clips.iter().enumerate() {
        for start in 0..=clip.frames.saturating_sub(70) {
            if clip.frames >= 70 {
                possible.insert(main_act(&a.window(i, start)));
            }
        }
    }
    assert!(possible.len() >= 2, "{possible:?}");
    let mut rng = engine::rng::Rng::new(9);
    for &act in &possible {
        for _ in 0..5 {
            assert_eq!(main_act(&a.draw_with_act(&mut rng, act, 2000)), act);
        }
    }
}

#[test]
fn other_layouts_are_refused_with_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.bvh"), "x").unwrap();
    let e = scan_beat(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("not a BEAT folder"), "{e}");
    std::fs::create_dir_all(dir.path().join("3")).unwrap();
    std::fs::write(dir.path().join("3/take.bvh"), "x").unwrap();
    let e = scan_beat(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("no BEAT-named clip files"), "{e}");

    // An HDF5 file of another layout (a CMU-SDK stream) and a packed file of another version.
    let csd = dir.path().join("other.h5");
    let stream = engine::affect::csd::Stream {
        name: "COVAREP".into(),
        dim: 1,
        videos: Default::default(),
    };
    engine::affect::csd::write_stream(&csd, &stream).unwrap();
    let e = read_packed(&csd).unwrap_err().to_string();
    assert!(e.contains("not a packed RG-VLMD corpus"), "{e}");
    fixture(dir.path());
    let out = dir.path().join("data.h5");
    pack_corpus(
        dir.path(),
        &out,
        30.0,
        &WordVectors::embedded(),
        &ActPatterns::default(),
        Some(&[2]),
        &mut |_, _| {},
    )
    .unwrap();
    {
        let f = hdf5::File::open_rw(&out).unwrap();
        f.delete_attr("version").unwrap();
        f.new_attr::<u32>()
            .create("version")
            .unwrap()
            .write_scalar(&7u32)
            .unwrap();
    }
    let e = read_packed(&out).unwrap_err().to_string();
    assert!(e.contains("format version 7"), "{e}");
    let e = read_packed(&dir.path().join("missing.h5"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.h5"), "{e}");
}
