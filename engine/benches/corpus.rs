//! Benchmark of the procedural corpus: synthesising clips (espeak-ng speech, gestures, BEAT
//! files) and packing them into HDF5, reported per hour of corpus. `cargo bench --bench corpus`
//! runs one hour (930 clips); `-- --clips N` changes the size. Under `cargo test` (no
//! `--bench`) it runs 4 clips as a smoke run.

use std::time::Instant;

use engine::corpus::{ActPatterns, SynthConfig, pack_corpus, synthesize_corpus};
use engine::speech::WordVectors;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let clips = args
        .iter()
        .position(|a| a == "--clips")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(if bench { 930 } else { 4 });
    if std::process::Command::new("espeak-ng")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("corpus benchmark skipped: espeak-ng is not installed");
        return;
    }
    let dir = tempfile::tempdir().expect("temporary folder");
    let config = SynthConfig {
        clips,
        speakers: 8,
        ..SynthConfig::default()
    };
    let started = Instant::now();
    let summary =
        synthesize_corpus(&dir.path().join("beat"), &config, &mut |_| {}).expect("synthesis");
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
        "corpus: {clips} clips, {minutes:.1} min; synthesis {synth:.1} s ({:.1} s per hour), packing {pack:.1} s ({:.1} s per hour), {} clips packed",
        synth * 60.0 / minutes,
        pack * 60.0 / minutes,
        report.read
    );
}
