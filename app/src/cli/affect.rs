//! `rgvlmd affect ...`: synthetic MOSEI-layout data, training and evaluation of the estimator.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::affect::csd::{self, ArousalMapping, Folds, Mosei};
use engine::affect::synth::SynthParams;
use engine::affect::{
    Dataset, Estimate, Estimator, EstimatorParams, MODALITIES, MODALITY_NAMES, metrics,
};

/// `rgvlmd affect ...` commands.
#[derive(Debug, Subcommand)]
pub enum AffectCommand {
    /// Write MOSEI-layout .csd files (and folds) with a known hidden relation.
    SynthMosei {
        /// Output folder.
        out: PathBuf,
        /// Segments.
        #[arg(long, default_value_t = 4000)]
        segments: usize,
        /// Videos the segments are spread over.
        #[arg(long, default_value_t = 200)]
        videos: usize,
        /// Pooled feature dimensions visual,audio,text (MOSEI: 1426,148,600).
        #[arg(long, default_value = "1426,148,600")]
        dims: String,
        /// Seed.
        #[arg(long, default_value_t = 7)]
        seed: u64,
    },
    /// Train the estimator (experts, gate, calibration) on a MOSEI-layout folder.
    Train {
        /// The folder with the .csd files.
        #[arg(long)]
        mosei: PathBuf,
        /// Output model directory.
        #[arg(long)]
        out: PathBuf,
        /// Folds JSON (default: cmu_mosei_std_folds.json in the folder, else a split by video).
        #[arg(long)]
        folds: Option<PathBuf>,
        /// Emotion-to-arousal mapping (TOML; default assets/config/arousal.toml).
        #[arg(long)]
        arousal_mapping: Option<PathBuf>,
    },
    /// Evaluate a trained estimator on the test fold: a metrics table and a valence plot.
    Eval {
        /// The model directory.
        model: PathBuf,
        /// The folder with the .csd files.
        #[arg(long)]
        mosei: PathBuf,
        /// Folds JSON (as for train).
        #[arg(long)]
        folds: Option<PathBuf>,
        /// Emotion-to-arousal mapping (as for train).
        #[arg(long)]
        arousal_mapping: Option<PathBuf>,
        /// Where to write the plot of true vs predicted valence for one test video.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Where to write the test fold's predictions as a valence/arousal trace (CSV: segment,
        /// valence, arousal, confidence, disagreement, clamped to the policy's ranges), which
        /// `rgvlmd policy run` and the studio's trace view read.
        #[arg(long)]
        predictions: Option<PathBuf>,
    },
    /// Measure the text affect and the policy against labelled learner lines (valence sign,
    /// arousal level, the act a teacher picked), beside the estimator they replaced; tune the
    /// text affect's weights on the dev half.
    TextEval {
        /// The labels (TSV: split, valence, arousal, act, text; default: the shipped
        /// assets/affect/learner_lines.tsv).
        #[arg(long)]
        lines: Option<PathBuf>,
        /// The half to read: dev (tuning) or test (read once, after tuning).
        #[arg(long, value_enum, default_value = "dev")]
        split: super::affect_text::LineSplit,
        /// Text affect settings (TOML, the fields of TextAffectSettings; default: shipped).
        #[arg(long)]
        settings: Option<PathBuf>,
        /// Search the weights on the dev half and print the best as TOML.
        #[arg(long)]
        tune: bool,
        /// Print every line's reading, misses marked.
        #[arg(long)]
        show: bool,
    },
}

/// The folds file written beside synthetic data and looked for by default.
const FOLDS_FILE: &str = "cmu_mosei_std_folds.json";

fn folds_for(mosei: &Mosei, dir: &Path, folds: Option<&Path>) -> Result<Folds> {
    let default = dir.join(FOLDS_FILE);
    match folds {
        Some(path) => Ok(csd::read_folds(path)?),
        None if default.is_file() => Ok(csd::read_folds(&default)?),
        None => Ok(csd::default_folds(&mosei.videos)),
    }
}

fn load(
    dir: &Path,
    folds: Option<&Path>,
    mapping: Option<&Path>,
) -> Result<(Mosei, Folds, [Dataset; 3])> {
    let mapping = match mapping {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            ArousalMapping::from_toml(&text, &path.display().to_string())?
        }
        None => ArousalMapping::default(),
    };
    let mosei = csd::load_mosei(dir, &mapping)?;
    let folds = folds_for(&mosei, dir, folds)?;
    let split = csd::split_by_folds(&mosei, &folds);
    for (name, d) in ["train", "valid", "test"].iter().zip(&split) {
        if d.is_empty() {
            bail!(
                "{}: the {name} fold has no segments (do the folds name these videos?)",
                dir.display()
            );
        }
    }
    Ok((mosei, folds, split))
}

/// Runs an affect command.
pub fn run(command: AffectCommand) -> Result<()> {
    match command {
        AffectCommand::SynthMosei {
            out,
            segments,
            videos,
            dims,
            seed,
        } => synth_mosei(&out, segments, videos, &dims, seed),
        AffectCommand::Train {
            mosei,
            out,
            folds,
            arousal_mapping,
        } => train(&mosei, &out, folds.as_deref(), arousal_mapping.as_deref()),
        AffectCommand::Eval {
            model,
            mosei,
            folds,
            plot,
            arousal_mapping,
            predictions,
        } => eval(
            &model,
            &mosei,
            folds.as_deref(),
            arousal_mapping.as_deref(),
            (plot.as_deref(), predictions.as_deref()),
        ),
        AffectCommand::TextEval {
            lines,
            split,
            settings,
            tune,
            show,
        } => super::affect_text::run(&super::affect_text::TextEvalArgs {
            lines: lines.as_deref(),
            split,
            settings: settings.as_deref(),
            tune,
            show,
        }),
    }
}

/// `rgvlmd affect synth-mosei`: synthetic .csd files and their folds.
fn synth_mosei(out: &Path, segments: usize, videos: usize, dims: &str, seed: u64) -> Result<()> {
    let parsed: Vec<usize> = dims
        .split(',')
        .map(|d| d.trim().parse())
        .collect::<Result<_, _>>()
        .ok()
        .unwrap_or_default();
    let [v, a, t] = parsed[..] else {
        bail!("--dims must be three numbers visual,audio,text, found {dims:?}")
    };
    if [v, a, t].iter().any(|&d| d < 2) || segments == 0 || videos == 0 {
        bail!("--dims must be at least 2 each, --segments and --videos at least 1");
    }
    let params = SynthParams {
        segments,
        dims: [v, a, t],
        seed,
        ..SynthParams::default()
    };
    csd::write_synthetic_mosei(out, &params, videos)?;
    let ids: Vec<String> = (0..videos).map(|k| format!("synth{k:04}")).collect();
    let folds = csd::default_folds(&ids);
    engine::io::write_atomic(
        &out.join(FOLDS_FILE),
        serde_json::to_string_pretty(&folds)?.as_bytes(),
    )?;
    println!(
        "{}: {segments} segments over {videos} videos, dims {dims}, seed {seed} (+ {FOLDS_FILE})",
        out.display()
    );
    Ok(())
}

/// `rgvlmd affect train`: the estimator trained on the train fold, saved to `out`.
fn train(
    mosei: &Path,
    out: &Path,
    folds: Option<&Path>,
    arousal_mapping: Option<&Path>,
) -> Result<()> {
    let (_, _, [train, valid, _]) = load(mosei, folds, arousal_mapping)?;
    println!(
        "training on {} segments (valid {})...",
        train.len(),
        valid.len()
    );
    let started = std::time::Instant::now();
    let estimator = Estimator::train(&train, &valid, &EstimatorParams::default());
    estimator.save(out)?;
    println!(
        "trained in {:.1} s -> {}",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// `rgvlmd affect eval`: the metrics table and gate weights on the test fold, and the plot.
fn eval(
    model: &Path,
    mosei: &Path,
    folds: Option<&Path>,
    arousal_mapping: Option<&Path>,
    (plot, predictions): (Option<&Path>, Option<&Path>),
) -> Result<()> {
    let estimator = Estimator::load(model)?;
    let (all, folds, [_, _, test]) = load(mosei, folds, arousal_mapping)?;
    for (m, name) in MODALITY_NAMES.iter().enumerate() {
        let expected = estimator.experts[m].0.features;
        if test.features[m].cols != expected {
            bail!(
                "{}: {} features for {}, the model expects {expected}",
                mosei.display(),
                test.features[m].cols,
                name
            );
        }
    }
    let estimates: Vec<_> = (0..test.len())
        .map(|i| estimator.estimate(&test, i))
        .collect();
    print_metrics(&test, &estimates);
    print_gate_weights(&estimator, &test, &estimates);
    if let Some(plot) = plot {
        write_plot(&estimator, &all, &folds.test, plot)?;
    }
    if let Some(path) = predictions {
        write_predictions(&estimates, path)?;
    }
    Ok(())
}

/// The estimates as a trace CSV, one segment a row in test-fold order.
fn write_predictions(estimates: &[Estimate], path: &Path) -> Result<()> {
    let mut text = String::from("segment,valence,arousal,confidence,disagreement\n");
    for (i, e) in estimates.iter().enumerate() {
        text.push_str(&format!(
            "{i},{:.4},{:.4},{:.4},{:.4}\n",
            e.valence.clamp(-1.0, 1.0),
            e.arousal.clamp(0.0, 1.0),
            e.confidence.clamp(0.0, 1.0),
            e.disagreement.clamp(0.0, 2.0)
        ));
    }
    engine::io::write_atomic(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!(
        "wrote {} predictions to {}",
        estimates.len(),
        path.display()
    );
    Ok(())
}

/// The metrics table: the fused estimate, then each expert alone.
fn print_metrics(test: &Dataset, estimates: &[Estimate]) {
    println!(
        "{:<10} {:>8} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} {:>8}",
        "", "V MSE", "V MAE", "V r", "V CCC", "A MSE", "A MAE", "A r", "A CCC"
    );
    let row = |name: &str, v: &[f64], a: &[f64]| {
        let (mv, ma) = (metrics(v, &test.valence), metrics(a, &test.arousal));
        println!(
            "{name:<10} {:>8.4} {:>8.4} {:>8.4} {:>8.4} | {:>8.4} {:>8.4} {:>8.4} {:>8.4}",
            mv.mse, mv.mae, mv.pearson, mv.ccc, ma.mse, ma.mae, ma.pearson, ma.ccc
        );
    };
    row(
        "fused",
        &estimates.iter().map(|e| e.valence).collect::<Vec<_>>(),
        &estimates.iter().map(|e| e.arousal).collect::<Vec<_>>(),
    );
    for (m, name) in MODALITY_NAMES.iter().enumerate() {
        row(
            name,
            &estimates
                .iter()
                .map(|e| e.expert_valence[m])
                .collect::<Vec<_>>(),
            &estimates
                .iter()
                .map(|e| e.expert_arousal[m])
                .collect::<Vec<_>>(),
        );
    }
}

/// The gate's mean weight per modality, and a modality's mean weight when it is masked.
fn print_gate_weights(estimator: &Estimator, test: &Dataset, estimates: &[Estimate]) {
    let weights: Vec<String> = (0..MODALITIES)
        .map(|m| {
            format!(
                "{} {:.3}",
                MODALITY_NAMES[m],
                estimates.iter().map(|e| e.weights[m]).sum::<f64>() / estimates.len().max(1) as f64
            )
        })
        .collect();
    println!("mean gate weights: {}", weights.join(", "));
    let masked: Vec<String> = MODALITY_NAMES
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let d = test.masked(m);
            let w = (0..d.len())
                .map(|i| estimator.estimate(&d, i).weights[m])
                .sum::<f64>()
                / d.len().max(1) as f64;
            format!("{name} {w:.3}")
        })
        .collect();
    println!(
        "mean gate weight of a masked modality: {}",
        masked.join(", ")
    );
}

/// True (black) vs predicted (blue) valence over the segments of the test video with the most.
fn write_plot(
    estimator: &Estimator,
    mosei: &Mosei,
    test_videos: &[String],
    path: &Path,
) -> Result<()> {
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for v in mosei.videos.iter().filter(|v| test_videos.contains(v)) {
        *counts.entry(v.as_str()).or_default() += 1;
    }
    let video = counts
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(v, _)| *v)
        .context("no segments")?;
    let rows: Vec<usize> = (0..mosei.videos.len())
        .filter(|&i| mosei.videos[i] == video)
        .collect();
    let truth: Vec<f64> = rows.iter().map(|&i| mosei.data.valence[i]).collect();
    let pred: Vec<f64> = rows
        .iter()
        .map(|&i| estimator.estimate(&mosei.data, i).valence)
        .collect();
    let indexed = |values: &[f64]| -> Vec<(f64, f64)> {
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| (i as f64, v))
            .collect()
    };
    let title = format!("valence of video {video}, true against predicted");
    let image = crate::plot::line_plot(
        &[
            crate::plot::Series {
                name: "true (annotated)",
                points: indexed(&truth),
                color: [20, 20, 20],
            },
            crate::plot::Series {
                name: "predicted (gated experts)",
                points: indexed(&pred),
                color: [40, 100, 220],
            },
        ],
        crate::plot::Labels {
            title: &title,
            x: "segment of the video",
            y: "valence (-1 to 1)",
        },
        Some((-1.0, 1.0)),
        (900, 300),
    )?;
    crate::render::frames::save_png(&image, path)?;
    println!(
        "valence plot of video {video} ({} segments; black: true, blue: predicted) -> {}",
        rows.len(),
        path.display()
    );
    Ok(())
}
