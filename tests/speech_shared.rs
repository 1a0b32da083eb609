//! The shared DiffuseStyleGesture utterance: its tsv and Gentle alignments, and the per-frame
//! word map. Gentle could not find "TTS" in the audio; the tsv was made by pairing Gentle's
//! found time spans with the transcript's words in order, so from "TTS" on its words sit one
//! span early (and the last word, "video", has no span). Both readers must show exactly that:
//! the same spans in the same order, the same words up to "TTS", and the transcript's words.

mod common;

use engine::speech::{read_gentle_json, read_tsv, word_per_frame};

#[test]
fn tsv_and_gentle_alignments_agree() {
    let (Some(tsv), Some(gentle)) = (
        common::shared_file("data/speech/tts_align_process.tsv"),
        common::shared_file("data/speech/tts_align.txt"),
    ) else {
        eprintln!("RGVLMD_SHARED not set: shared alignments not read");
        return;
    };
    let a = read_tsv(&std::fs::read_to_string(&tsv).unwrap(), "tsv").unwrap();
    let b = read_gentle_json(&std::fs::read_to_string(&gentle).unwrap(), "gentle").unwrap();
    assert_eq!((a.len(), b.len()), (21, 21));
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x.start - y.start).abs() < 1e-9 && (x.end - y.end).abs() < 1e-9,
            "{x:?} vs {y:?}"
        );
    }
    let before_tts = a.iter().position(|w| w.text == "TTS").unwrap();
    assert_eq!(before_tts, 8);
    for (x, y) in a.iter().zip(&b).take(before_tts) {
        assert_eq!(x.text, y.text);
    }
    assert!(
        b.iter().all(|w| w.text != "TTS"),
        "Gentle's not-found word is skipped"
    );
    let transcript =
        std::fs::read_to_string(common::shared_file("data/speech/tts.txt").unwrap()).unwrap();
    let spoken: Vec<&str> = transcript
        .split_whitespace()
        .map(|w| w.trim_end_matches([',', '.', '+']))
        .collect();
    let tsv_words: Vec<&str> = a.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(tsv_words, spoken[..21]);
    let frames = word_per_frame(&a, 30.0, 300);
    for (k, w) in frames.iter().enumerate() {
        let t = (k as f64 + 0.5) / 30.0;
        match w {
            Some(i) => assert!(t >= a[*i].start && t < a[*i].end),
            None => assert!(a.iter().all(|w| t < w.start || t >= w.end)),
        }
    }
    assert_eq!(
        frames[(0.3 * 30.0) as usize],
        Some(0),
        "`Nice` covers 0.13..0.43 s"
    );
}

#[test]
fn text_features_mark_exactly_the_frames_each_word_covers() {
    let (Some(tsv), Some(gentle), Some(wav)) = (
        common::shared_file("data/speech/tts_align_process.tsv"),
        common::shared_file("data/speech/tts_align.txt"),
        common::shared_file("data/speech/tts.wav"),
    ) else {
        eprintln!("RGVLMD_SHARED not set: shared alignments not read");
        return;
    };
    let vectors = engine::speech::WordVectors::embedded();
    let audio = engine::speech::read_wav(&wav).unwrap();
    let frames = (audio.duration() * 30.0).round() as usize;
    for words in [
        read_tsv(&std::fs::read_to_string(&tsv).unwrap(), "tsv").unwrap(),
        read_gentle_json(&std::fs::read_to_string(&gentle).unwrap(), "gentle").unwrap(),
    ] {
        let f = engine::speech::text_features(&words, &vectors, 30.0, frames);
        assert_eq!(f.rows.len(), frames);
        let mut covered = 0;
        for (k, row) in f.rows.iter().enumerate() {
            assert_eq!(row.len(), 51);
            let t = (k as f64 + 0.5) / 30.0;
            match words.iter().find(|w| t >= w.start && t < w.end) {
                Some(w) => {
                    covered += 1;
                    assert_eq!(row[50], 0.0, "frame {k} is inside {w:?}");
                    let expected = vectors.get(&w.text).map_or(vec![0.0; 50], <[f32]>::to_vec);
                    assert_eq!(row[..50], expected[..], "frame {k}, {w:?}");
                }
                None => {
                    assert_eq!(row[50], 1.0, "frame {k} is between words");
                    assert!(row[..50].iter().all(|v| *v == 0.0));
                }
            }
        }
        // Every word spans at least one frame centre, and real GloVe knows the words of
        // everyday English: "Nice", "meet", "audio", "challenge".
        assert!(covered > 100, "{covered}");
        for w in ["Nice", "meet", "audio", "Challenge"] {
            assert!(vectors.get(w).is_some(), "{w}");
        }
        assert!(
            f.missing.iter().any(|m| m.contains("DiffuseStyleGesture")),
            "{:?}",
            f.missing
        );
    }
}
