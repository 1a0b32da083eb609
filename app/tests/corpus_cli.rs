//! `rgvlmd corpus synth | pack | info | stats | probe` from the command line.

mod common;

use common::rgvlmd;

#[test]
fn synth_pack_info_and_stats() {
    if !common::espeak_available("corpus commands") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("beat");
    let packed = dir.path().join("data.h5");
    let (c, p) = (corpus.to_str().unwrap(), packed.to_str().unwrap());
    let (ok, out, err) = rgvlmd(&[
        "corpus",
        "synth",
        "--out",
        c,
        "--clips",
        "8",
        "--speakers",
        "2",
        "--styles",
        "v1",
    ]);
    assert!(ok, "{err}");
    assert!(out.starts_with("8 clips"), "{out}");
    let (ok, out, err) = rgvlmd(&["corpus", "pack", c, "--out", p]);
    assert!(ok, "{err}");
    assert!(out.contains("8 clips read, 0 skipped"), "{out}");
    let (ok, info, err) = rgvlmd(&["corpus", "info", p]);
    assert!(ok, "{err}");
    assert!(info.contains("clips 8 from 2 speakers"), "{info}");
    assert!(
        info.contains("gesture 99 columns") && info.contains("audio 109 columns"),
        "{info}"
    );
    let (ok, stats, err) = rgvlmd(&["corpus", "stats", c]);
    assert!(ok, "{err}");
    assert!(
        stats.contains("8 clips measured") && stats.contains("amplitude"),
        "{stats}"
    );
    let (ok, _, err) = rgvlmd(&["corpus", "pack", dir.path().to_str().unwrap(), "--out", p]);
    assert!(!ok, "{err}");
    let (ok, _, err) = rgvlmd(&["corpus", "pack", c, "--out", p, "--speakers", "x"]);
    assert!(!ok && err.contains("speaker id \"x\""), "{err}");
    let (ok, _, err) = rgvlmd(&[
        "corpus",
        "info",
        corpus.join("1/1_wayne_0_1_1.wav").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("1_wayne_0_1_1.wav"), "{err}");
}

#[test]
fn the_v2_corpus_is_the_default_with_splits_in_info_and_a_probe() {
    if !common::espeak_available("corpus commands") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("beat");
    let packed = dir.path().join("data.h5");
    let (c, p) = (corpus.to_str().unwrap(), packed.to_str().unwrap());
    let (ok, _, err) = rgvlmd(&["corpus", "synth", "--out", c, "--speakers", "2"]);
    assert!(
        !ok && err.contains("--speakers applies to --styles v1"),
        "{err}"
    );
    let (ok, _, err) = rgvlmd(&["corpus", "synth", "--out", c, "--styles", "v3"]);
    assert!(!ok && err.contains("--styles v3"), "{err}");
    let (ok, out, err) = rgvlmd(&["corpus", "synth", "--out", c, "--clips", "20"]);
    assert!(ok, "{err}");
    assert!(out.starts_with("20 clips"), "{out}");
    assert!(corpus.join("train_test_split.csv").is_file());
    let (ok, _, err) = rgvlmd(&["corpus", "pack", c, "--out", p]);
    assert!(ok, "{err}");
    let (ok, info, err) = rgvlmd(&["corpus", "info", p]);
    assert!(ok, "{err}");
    assert!(info.contains("clips 20 from 10 speakers"), "{info}");
    assert!(
        info.contains("train 14 clips") && info.contains("dev   2 clips"),
        "{info}"
    );
    let (ok, probe, err) = rgvlmd(&[
        "corpus",
        "probe",
        p,
        "--split",
        "test",
        "--training-windows",
        "200",
        "--windows",
        "80",
    ]);
    assert!(ok, "{err}");
    for line in [
        "split test: 80 windows",
        "posture-only recogniser",
        "dynamics-only recogniser",
        "shifted by 1 s",
    ] {
        assert!(probe.contains(line), "{line}: {probe}");
    }
    let perturbed = probe
        .lines()
        .find(|l| l.starts_with("recogniser on the same windows filtered (sigma 0.7 frames) "))
        .unwrap_or_else(|| panic!("no perturbed line: {probe}"));
    let shares: Vec<f64> = perturbed
        .split(", ")
        .map(|part| {
            let share = part.rsplit(' ').next().and_then(|w| w.strip_suffix('%'));
            share
                .and_then(|w| w.parse().ok())
                .unwrap_or_else(|| panic!("{part:?} ends in no share: {perturbed}"))
        })
        .collect();
    assert_eq!(shares.len(), 4, "{perturbed}");
    assert!(
        shares.iter().all(|s| (0.0..=100.0).contains(s)),
        "{perturbed}"
    );
    for name in ["sigma 1.4 frames", "noise of sd 0.025", "noise of sd 0.1 "] {
        assert!(perturbed.contains(name), "{name}: {perturbed}");
    }
    let (ok, _, err) = rgvlmd(&["corpus", "probe", p, "--split", "holdout"]);
    assert!(!ok && err.contains("--split \"holdout\""), "{err}");
}
