//! `rgvlmd affect synth-mosei | train | eval` end to end on MOSEI-layout .csd files (HDF5):
//! the fused estimator beats the best single expert by at least 10% on the test fold, and the
//! evaluation writes its valence plot. Bad folders are clear errors.

mod common;

use common::rgvlmd;

/// (valence MAE, arousal MAE) of a row of the eval table.
fn maes(table: &str, name: &str) -> (f64, f64) {
    let line = table
        .lines()
        .find(|l| l.starts_with(name))
        .unwrap_or_else(|| panic!("no {name} row in\n{table}"));
    let numbers: Vec<f64> = line
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    (numbers[1], numbers[5])
}

#[test]
fn synthesise_train_and_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, plot) = (
        dir.path().join("mosei"),
        dir.path().join("model"),
        dir.path().join("valence.png"),
    );
    let (d, m, p) = (
        data.to_str().unwrap(),
        model.to_str().unwrap(),
        plot.to_str().unwrap(),
    );
    let (ok, _, err) = rgvlmd(&[
        "affect",
        "synth-mosei",
        d,
        "--segments",
        "3000",
        "--videos",
        "150",
        "--dims",
        "40,20,30",
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = rgvlmd(&["affect", "train", "--mosei", d, "--out", m]);
    assert!(ok, "{err}");
    assert!(model.join("estimator.json").is_file());
    let (ok, table, err) = rgvlmd(&["affect", "eval", m, "--mosei", d, "--plot", p]);
    assert!(ok, "{err}");
    let fused = maes(&table, "fused");
    let fused = (fused.0 + fused.1) / 2.0;
    let best = ["visual", "audio", "text"]
        .iter()
        .map(|n| maes(&table, n))
        .map(|(v, a)| (v + a) / 2.0)
        .fold(f64::INFINITY, f64::min);
    assert!(
        fused <= 0.9 * best,
        "fused {fused} vs best single {best}\n{table}"
    );
    // A masked modality (features zeroed, reliability 0) must lose its weight: the issue's
    // bound is a mean weight under 0.1.
    let line = |prefix: &str| -> Vec<f64> {
        let l = table
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} in\n{table}"));
        l[prefix.len()..]
            .split([',', ' '])
            .filter_map(|t| t.parse().ok())
            .collect()
    };
    let masked = line("mean gate weight of a masked modality:");
    let unmasked = line("mean gate weights:");
    assert_eq!((masked.len(), unmasked.len()), (3, 3), "{table}");
    for (m, u) in masked.iter().zip(&unmasked) {
        assert!(
            *m < 0.1 && *m < u / 3.0,
            "masked {m} vs unmasked {u}\n{table}"
        );
    }
    let image = image::open(&plot).unwrap();
    assert_eq!((image.width(), image.height()), (900, 300));

    // The test fold's predictions as a trace that the policy (and the studio) read.
    let trace = dir.path().join("predictions.csv");
    let t = trace.to_str().unwrap();
    let (ok, _, err) = rgvlmd(&["affect", "eval", m, "--mosei", d, "--predictions", t]);
    assert!(ok, "{err}");
    let (ok, decided, err) = rgvlmd(&["policy", "run", t]);
    assert!(ok, "{err}");
    let rows = std::fs::read_to_string(&trace).unwrap().lines().count() - 1;
    assert!(rows > 100, "{rows} test segments");
    assert_eq!(
        decided.lines().count() - 1,
        rows,
        "one decision per segment"
    );

    let (ok, _, err) = rgvlmd(&[
        "affect",
        "train",
        "--mosei",
        dir.path().to_str().unwrap(),
        "--out",
        m,
    ]);
    assert!(!ok && err.contains("not a MOSEI folder"), "{err}");
    let (ok, _, err) = rgvlmd(&[
        "affect",
        "eval",
        dir.path().join("nomodel").to_str().unwrap(),
        "--mosei",
        d,
    ]);
    assert!(!ok && err.contains("estimator.json"), "{err}");
}
