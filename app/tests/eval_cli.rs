//! `rgvlmd eval stats` and `rgvlmd eval ablation` from the command line, on the bundled capture
//! and a small procedural corpus with tiny variants.

mod common;
use common::{espeak_available, rgvlmd};

#[test]
fn stats_of_a_bvh_set_are_a_table_with_a_row_per_file() {
    let dir = tempfile::tempdir().unwrap();
    let sample = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/motion/mocapbank_sample.bvh"
    );
    std::fs::copy(sample, dir.path().join("a.bvh")).unwrap();
    std::fs::copy(sample, dir.path().join("b.bvh")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not motion").unwrap();
    let (ok, out, err) = rgvlmd(&["eval", "stats", dir.path().to_str().unwrap()]);
    assert!(ok, "{err}");
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("a.bvh") || l.starts_with("b.bvh"))
        .collect();
    assert_eq!(rows.len(), 2, "{out}");
    assert_eq!(
        rows[0].split_whitespace().skip(1).collect::<Vec<_>>(),
        rows[1].split_whitespace().skip(1).collect::<Vec<_>>()
    );
    let frames: usize = rows[0].split_whitespace().nth(1).unwrap().parse().unwrap();
    assert_eq!(frames, 455);
    let (ok, _, err) = rgvlmd(&["eval", "stats", "/no/such.bvh"]);
    assert!(!ok && err.contains("/no/such.bvh"), "{err}");
}

#[test]
fn the_ablation_trains_every_seed_of_five_variants_and_writes_its_report() {
    if !espeak_available("eval ablation") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (corpus, packed, report, config) = (
        dir.path().join("beat"),
        dir.path().join("data.h5"),
        dir.path().join("report"),
        dir.path().join("tiny.toml"),
    );
    let (ok, _, err) = rgvlmd(&[
        "corpus",
        "synth",
        "--out",
        corpus.to_str().unwrap(),
        "--clips",
        "16",
        "--seed",
        "3",
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = rgvlmd(&[
        "corpus",
        "pack",
        corpus.to_str().unwrap(),
        "--out",
        packed.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    std::fs::write(
        &config,
        "d_model = 32\nheads = 2\nlayers = 2\nff = 64\nwindow = 4\nlength = 40\nseed_frames = 8\n\
         steps = 4\nbatch = 2\nwarmup = 2\nvalidate_every = 4\nvalidation_windows = 2\n\
         hold_out_every = 4\ndiffusion_steps = 50\n",
    )
    .unwrap();
    let args = [
        "eval",
        "ablation",
        "--data",
        packed.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--clips-per-act",
        "1",
        "--scheduled-clips",
        "2",
        "--seeds",
        "2",
        "--eval-clips",
        "8",
    ];
    let (ok, out, err) = rgvlmd(&args);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(report.join("report.md")).unwrap();
    let last = out.trim_end().lines().last().unwrap();
    assert!(
        last.starts_with("measured in ")
            && last.ends_with(&format!("wrote {}", report.join("report.md").display())),
        "{last}"
    );
    for variant in [
        "none",
        "film",
        "additive",
        "additive_no_schedule",
        "additive_no_head",
    ] {
        assert!(
            text.contains(&format!("| {variant} | 2 |")),
            "{variant} row"
        );
        for seed in [1, 2] {
            assert!(
                report
                    .join("models")
                    .join(format!("{variant}.seed{seed}.safetensors"))
                    .is_file()
            );
            assert!(
                text.contains(&format!("| {variant} | {seed} |")),
                "{variant}'s seed {seed} in the per-seed table"
            );
        }
        for setting in ["crossed, defaults", "matched, filter and seam easing off"] {
            assert!(
                text.contains(&format!("| {variant} | {setting} |")),
                "{variant} evaluated at {setting}"
            );
        }
        let png = image::open(report.join(format!("distances_{variant}.png"))).unwrap();
        assert!(
            png.width() > 8 * 40 && png.height() > 8 * 40,
            "eight acts' cells with their names and a colour bar: {}x{}",
            png.width(),
            png.height()
        );
    }
    assert!(text.contains("## Findings"), "{text}");
    // The claims table comes first and gives a verdict for each claim.
    let claims = text.find("## Claims").expect("a claims table");
    assert!(claims < text.find("## Act statistics").unwrap());
    let rows: Vec<&str> = text[claims..]
        .lines()
        .skip(4)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert!(rows.len() >= 8, "{rows:?}");
    for row in &rows {
        let verdict = row.trim_end_matches(" |").rsplit(" | ").next().unwrap();
        assert!(
            ["holds", "not shown", "does not hold", "not measured"]
                .iter()
                .any(|v| verdict.starts_with(v)),
            "{row}"
        );
    }
    assert!(
        text.contains("- FiLM against additive: act recognised"),
        "{text}"
    );
    assert!(
        text.contains("--config"),
        "the reproduce command names the config"
    );
    // A second run loads the variants instead of training them again; this one tunes each
    // seed's guidance and smoothing on dev first and measures it there.
    let mut again = args.to_vec();
    again.extend(["--variants", "none,additive", "--tune-clips", "2"]);
    let (ok, out, err) = rgvlmd(&again);
    assert!(ok, "{err}");
    assert_eq!(out.matches(": loaded ").count(), 4, "{out}");
    let text = std::fs::read_to_string(report.join("report.md")).unwrap();
    let tuned = text
        .find("## Sampling settings, tuned on dev")
        .expect("a tuning section");
    assert!(tuned < text.find("## Act statistics").unwrap());
    let rows: Vec<Vec<&str>> = text[tuned..]
        .lines()
        .skip_while(|l| !l.starts_with("|---"))
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), 4, "two variants, two seeds each: {rows:?}");
    for row in &rows {
        assert!(["1", "2", "2.5", "4"].contains(&row[2]), "guidance {row:?}");
        assert!(["0", "1.4"].contains(&row[3]), "smoothing {row:?}");
    }
    assert!(text.contains("--tune-clips 2"), "the reproduce command");
}
