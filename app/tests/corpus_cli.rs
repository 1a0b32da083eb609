//! `rgvlmd corpus synth | pack | info | stats` from the command line.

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
