//! Benchmark of the procedural corpora: synthesising clips (espeak-ng speech, gestures, BEAT
//! files) and packing them into HDF5, reported per hour of corpus. `cargo bench --bench corpus`
//! runs about one hour of the v2 corpus (360 clips); `-- --styles v1` the first corpus (930
//! clips), `-- --clips N` another size. Under `cargo test` (no `--bench`) it runs 4 clips as a
//! smoke run.

use std::time::Instant;

use engine::corpus::{
    ActPatterns, ListeningConfig, SynthConfig, pack_corpus, synthesize_corpus,
    synthesize_listening_corpus,
};
use engine::speech::WordVectors;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let v1 = args.windows(2).any(|w| w[0] == "--styles" && w[1] == "v1");
    let clips = args
        .iter()
        .position(|a| a == "--clips")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(match (bench, v1) {
            (false, _) => 4,
            (true, true) => 930,
            (true, false) => 360,
        });
    if std::process::Command::new("espeak-ng")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("corpus benchmark skipped: espeak-ng is not installed");
        return;
    }
    let dir = tempfile::tempdir().expect("temporary folder");
    let started = Instant::now();
    let out = dir.path().join("beat");
    let summary = if v1 {
        let config = SynthConfig {
            clips,
            speakers: 8,
            ..SynthConfig::default()
        };
        synthesize_corpus(&out, &config, &mut |_| {})
    } else {
        let config = ListeningConfig {
            clips,
            ..ListeningConfig::default()
        };
        synthesize_listening_corpus(&out, &config, &mut |_| {})
    }
    .expect("synthesis");
    let synth = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let (report, _) = pack_corpus(
        &dir.path().join("beat"),
        &dir.path().join("data.h5"),
        30.0,
        &WordVectors::embedded(),
        &ActPatterns::default(),
        None,
        &mut |_, _| {},
    )
    .expect("packing");
    let pack = started.elapsed().as_secs_f64();
    let minutes = summary.seconds / 60.0;
    println!(
        "corpus {}: {clips} clips, {minutes:.1} min; synthesis {synth:.1} s ({:.1} s per hour), packing {pack:.1} s ({:.1} s per hour), {} clips packed",
        if v1 { "v1" } else { "v2" },
        synth * 60.0 / minutes,
        pack * 60.0 / minutes,
        report.read
    );
}
