//! MFCC and log-mel of the shared utterance agree with python_speech_features (the reference
//! implementation, run here) with a per-coefficient correlation of at least 0.99.

mod common;

use std::path::Path;
use std::process::Command;

use engine::speech::{FeatureParams, features, read_wav};

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn mfcc_and_log_mel_match_python_speech_features() {
    let Some(wav) = common::shared_file("data/speech/tts.wav") else {
        eprintln!("RGVLMD_SHARED not set: reference features not compared");
        return;
    };
    let Some(python) = common::external_tool(
        "RGVLMD_PYTHON",
        "python3",
        &["-c", "import python_speech_features"],
    ) else {
        return;
    };
    let audio = read_wav(&wav).unwrap();
    assert_eq!(audio.sample_rate, 24000);
    let ours = features(&audio, &FeatureParams::default(), None).unwrap();
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/speech_features_reference.py");
    let out = Command::new(python).arg(script).arg(&wav).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (name, mine, width) in [("mfcc", &ours.mfcc, 40), ("log_mel", &ours.log_mel, 64)] {
        let theirs = reference[name].as_array().unwrap();
        assert_eq!(theirs.len(), mine.len(), "{name}: frame counts differ");
        let mut worst = (1.0f64, 0usize);
        for c in 0..width {
            let a: Vec<f64> = mine.iter().map(|row| row[c]).collect();
            let b: Vec<f64> = theirs.iter().map(|row| row[c].as_f64().unwrap()).collect();
            let r = pearson(&a, &b);
            if r < worst.0 {
                worst = (r, c);
            }
        }
        eprintln!(
            "{name}: {} frames, lowest per-coefficient correlation {:.6} (coefficient {})",
            mine.len(),
            worst.0,
            worst.1
        );
        assert!(
            worst.0 >= 0.99,
            "{name}: coefficient {} correlates at {}",
            worst.1,
            worst.0
        );
    }
}
