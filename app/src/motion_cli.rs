//! `rgvlmd motion ...`: training RAPID-Motion on a packed corpus, sampling a BVH gesture for a
//! teaching plan, and measuring a model (act controllability, smoothness, seam continuity).

use crate::progress::bar;
use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::corpus::read_packed;
use engine::diffusion::{
    Conditioning, Conditions, CurvePoint, Prediction, RapidMotion, SampleOptions, TrainConfig,
    default_device, train,
};
use engine::experiments::{EvalOptions, evaluate};
use engine::motion::write_bvh_file;
use engine::policy::TeachingAct;
use engine::speech::{Tts, WordVectors, write_wav};
use std::path::{Path, PathBuf};

/// Sampling knobs shared by `motion sample`, `motion eval` and `demo`.
#[derive(Debug, clap::Args)]
pub struct SampleArgs {
    /// DDIM steps.
    #[arg(long, default_value_t = SampleOptions::default().steps)]
    steps: usize,
    /// Classifier-free guidance scale on the act (1 = off).
    #[arg(long, default_value_t = SampleOptions::default().guidance)]
    guidance: f32,
    /// Clip-level act scale lambda_c (the shipped model was trained at 1).
    #[arg(long, default_value_t = SampleOptions::default().lambda_c.unwrap_or(1.0))]
    lambda_c: f32,
    /// Frame-level act scale lambda_f (the shipped model was trained at 1).
    #[arg(long, default_value_t = SampleOptions::default().lambda_f.unwrap_or(1.0))]
    lambda_f: f32,
    /// Noise seed.
    #[arg(long, default_value_t = SampleOptions::default().seed)]
    seed: u64,
    /// Frames cross-faded between windows.
    #[arg(long, default_value_t = SampleOptions::default().fade)]
    fade: usize,
    /// Frames over which the jump at the seed seam is eased out (0 = off).
    #[arg(long, default_value_t = SampleOptions::default().seam_blend)]
    seam_blend: usize,
    /// Temporal Gaussian smoothing of the output, standard deviation in frames (0 = off).
    #[arg(long, default_value_t = SampleOptions::default().smoothing)]
    smoothing: f32,
    /// Run the denoiser through burn on the model's device instead of the CPU sampling kernel.
    #[arg(long)]
    burn: bool,
}

impl SampleArgs {
    /// The knobs as command-line flags (for the commands a report prints to reproduce it).
    pub fn flags(&self) -> String {
        format!(
            " --steps {} --guidance {} --lambda-c {} --lambda-f {} --seed {} --fade {} \
             --seam-blend {} --smoothing {}{}",
            self.steps,
            self.guidance,
            self.lambda_c,
            self.lambda_f,
            self.seed,
            self.fade,
            self.seam_blend,
            self.smoothing,
            if self.burn { " --burn" } else { "" }
        )
    }

    /// The knobs as sampling options.
    pub fn options(&self) -> SampleOptions {
        SampleOptions {
            steps: self.steps,
            guidance: self.guidance,
            lambda_c: Some(self.lambda_c),
            lambda_f: Some(self.lambda_f),
            seed: self.seed,
            fade: self.fade,
            seam_blend: self.seam_blend,
            smoothing: self.smoothing,
            burn: self.burn,
        }
    }
}

/// `rgvlmd motion ...` commands.
#[derive(Debug, Subcommand)]
pub enum MotionCommand {
    /// Train a model on a packed corpus (from `rgvlmd corpus pack`).
    Train {
        /// The packed HDF5 corpus.
        data: PathBuf,
        /// Training config (TOML; every field optional, see assets/config/rapid_motion.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The model file to write (safetensors); the checkpoint goes to MODEL.ckpt/.
        #[arg(long)]
        out: PathBuf,
        /// Continue from the checkpoint beside --out.
        #[arg(long)]
        resume: bool,
        /// Override the config's optimiser steps.
        #[arg(long)]
        steps: Option<usize>,
        /// Override the config's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the conditioning mode: none, film or additive.
        #[arg(long)]
        conditioning: Option<String>,
        /// Override the prediction target: epsilon, x0 or v.
        #[arg(long)]
        prediction: Option<String>,
        /// Stop after this many steps of this call (the checkpoint allows --resume).
        #[arg(long)]
        stop_after: Option<usize>,
    },
    /// Generate the gesture of a teaching plan (JSON from `rgvlmd reason plan`) as BVH.
    Sample {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// The BVH file to write.
        #[arg(long)]
        out: PathBuf,
        /// Also write the synthesised speech here (WAV).
        #[arg(long)]
        wav: Option<PathBuf>,
        /// Play this act throughout instead of the plan's schedule.
        #[arg(long)]
        act: Option<String>,
        /// espeak-ng voice.
        #[arg(long, default_value = "en-us")]
        voice: String,
        #[command(flatten)]
        knobs: SampleArgs,
    },
    /// Time sampling a 4 s clip with 5, 10, 20 and 50 DDIM steps (median of --runs).
    Bench {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// Runs per setting.
        #[arg(long, default_value_t = 7)]
        runs: usize,
    },
    /// Measure a model on its corpus: act recognition, jerk, seam continuity.
    Eval {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// The packed corpus the model was trained on.
        #[arg(long)]
        data: PathBuf,
        /// Generated clips.
        #[arg(long, default_value_t = 64)]
        clips: usize,
        #[command(flatten)]
        knobs: SampleArgs,
    },
}

/// Loads the named model or the embedded default.
pub fn load_model(model: Option<&Path>) -> Result<RapidMotion> {
    let device = default_device();
    Ok(match model {
        Some(path) => RapidMotion::load(path, &device)?,
        None => RapidMotion::default_model(&device)?,
    })
}

/// The training config of a file (or the defaults) with the command line's overrides.
pub(crate) fn train_config(
    config: Option<&Path>,
    steps: Option<usize>,
    seed: Option<u64>,
    conditioning: Option<&str>,
    prediction: Option<&str>,
) -> Result<TrainConfig> {
    let mut cfg = match config {
        Some(path) => TrainConfig::from_toml_file(path)?,
        None => TrainConfig::default(),
    };
    if let Some(s) = steps {
        cfg.steps = s;
    }
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(c) = conditioning {
        cfg.network.conditioning = Conditioning::parse(c)
            .with_context(|| format!("--conditioning {c:?}: expected none, film or additive"))?;
    }
    if let Some(p) = prediction {
        cfg.network.prediction = Prediction::parse(p)
            .with_context(|| format!("--prediction {p:?}: expected epsilon, x0 or v"))?;
    }
    cfg.check().map_err(anyhow::Error::msg)?;
    Ok(cfg)
}

/// Writes the curve as CSV and PNG beside the model.
fn write_curve(out: &Path, curve: &[CurvePoint]) -> Result<(PathBuf, PathBuf)> {
    let csv_path = PathBuf::from(format!("{}.curve.csv", out.display()));
    let png_path = PathBuf::from(format!("{}.curve.png", out.display()));
    let mut text = String::from("step,train,reconstruction,act,validation\n");
    for p in curve {
        text.push_str(&format!(
            "{},{},{},{},{}\n",
            p.step,
            p.train,
            p.reconstruction,
            p.act,
            p.validation.map(|v| v.to_string()).unwrap_or_default()
        ));
    }
    std::fs::write(&csv_path, text).with_context(|| csv_path.display().to_string())?;
    let train: Vec<f64> = curve.iter().map(|p| p.reconstruction as f64).collect();
    let valid: Vec<f64> = curve
        .iter()
        .map(|p| p.validation.unwrap_or(p.reconstruction) as f64)
        .collect();
    let top = train.iter().chain(&valid).cloned().fold(0.0, f64::max);
    let img = crate::plot::line_plot(
        &[(&train, [40, 90, 200]), (&valid, [220, 80, 40])],
        (0.0, top * 1.05),
        720,
        360,
    );
    img.save(&png_path)
        .with_context(|| png_path.display().to_string())?;
    Ok((csv_path, png_path))
}

/// Runs a motion command.
pub fn run(command: MotionCommand) -> Result<()> {
    match command {
        MotionCommand::Train {
            data,
            config,
            out,
            resume,
            steps,
            seed,
            conditioning,
            prediction,
            stop_after,
        } => {
            let cfg = train_config(
                config.as_deref(),
                steps,
                seed,
                conditioning.as_deref(),
                prediction.as_deref(),
            )?;
            let corpus = read_packed(&data)?;
            println!(
                "training {} / {} on {} clips of {}: {} steps of {} windows ({}+{} frames)",
                cfg.network.conditioning.name(),
                serde_json::to_string(&cfg.network.prediction)?.trim_matches('"'),
                corpus.clips.len(),
                data.display(),
                cfg.steps,
                cfg.batch,
                cfg.seed_frames,
                cfg.length
            );
            let progress = bar(cfg.steps, "train");
            let started = std::time::Instant::now();
            let outcome = train(
                &corpus,
                &cfg,
                &out,
                resume,
                stop_after,
                &default_device(),
                &mut |p| {
                    progress.set_position(p.step as u64);
                    progress.set_message(match p.validation {
                        Some(v) => format!("loss {:.4} val {:.4}", p.loss, v),
                        None => format!("loss {:.4}", p.loss),
                    });
                },
            )?;
            progress.finish_and_clear();
            let (csv, png) = write_curve(&out, &outcome.curve)?;
            let first = outcome.curve.first();
            let last = outcome.curve.last();
            println!(
                "{} steps in {:.1} s; reconstruction loss {:.4} -> {:.4}, validation {}",
                outcome.steps_run,
                started.elapsed().as_secs_f64(),
                first.map_or(f32::NAN, |p| p.reconstruction),
                last.map_or(f32::NAN, |p| p.reconstruction),
                last.and_then(|p| p.validation)
                    .map_or("-".into(), |v| format!("{v:.4}"))
            );
            println!(
                "wrote {} ({} parameters), {} and {}",
                out.display(),
                outcome.model.parameters(),
                csv.display(),
                png.display()
            );
            Ok(())
        }
        MotionCommand::Sample {
            model,
            plan,
            out,
            wav,
            act,
            voice,
            knobs,
        } => {
            let model = load_model(model.as_deref())?;
            let plan_value = crate::speech_cli::read_plan(&plan)?;
            let tts = Tts {
                voice,
                ..Tts::default()
            };
            let utterance = tts.synthesize(&plan_value.speech)?;
            let vectors = WordVectors::embedded();
            let mut conditions = Conditions::from_plan(
                &plan_value,
                &utterance,
                &vectors,
                model.meta.representation.fps,
            )?;
            if let Some(name) = act {
                let a = TeachingAct::parse(&name)
                    .with_context(|| format!("--act {name:?}: not a teaching act"))?;
                conditions = conditions.with_act(a);
            }
            let started = std::time::Instant::now();
            let rows = model.generate(&conditions, None, &knobs.options())?;
            let took = started.elapsed();
            let clip = model.to_clip(&rows)?;
            write_bvh_file(&clip, &out)?;
            if let Some(w) = wav {
                write_wav(&w, &utterance.audio)?;
            }
            println!(
                "{}: {} frames ({:.2} s) of {} in {:.0} ms with {} DDIM steps",
                out.display(),
                clip.frame_count(),
                clip.duration(),
                plan_value.act.name(),
                took.as_secs_f64() * 1000.0,
                knobs.steps
            );
            Ok(())
        }
        MotionCommand::Bench { model, runs } => {
            let model = load_model(model.as_deref())?;
            print!(
                "{}",
                engine::diffusion::sample::sampling_report(&model, runs)?
            );
            Ok(())
        }
        MotionCommand::Eval {
            model,
            data,
            clips,
            knobs,
        } => {
            let model = load_model(model.as_deref())?;
            let corpus = read_packed(&data)?;
            if clips == 0 {
                bail!("--clips must be at least 1");
            }
            let progress = bar(clips, "generate");
            let report = evaluate(
                &model,
                &corpus,
                &EvalOptions {
                    clips,
                    sample: knobs.options(),
                    ..EvalOptions::default()
                },
                &mut |i, _| progress.set_position(i as u64),
            )?;
            progress.finish_and_clear();
            println!(
                "model: {} conditioning, {} DDIM steps, guidance {}",
                model.meta.config.network.conditioning.name(),
                knobs.steps,
                knobs.guidance
            );
            println!("act            clips  recognised  most often taken for");
            for (k, act) in TeachingAct::ALL.iter().enumerate() {
                let (n, r) = report.per_act[k];
                let confused = (0..TeachingAct::ALL.len())
                    .filter(|&j| j != k && report.confusion[k][j] > 0)
                    .max_by_key(|&j| report.confusion[k][j])
                    .map_or(String::new(), |j| {
                        format!(
                            "{} ({})",
                            TeachingAct::ALL[j].name(),
                            report.confusion[k][j]
                        )
                    });
                println!(
                    "{:<14} {:>5}  {:>9.1}%  {confused}",
                    act.name(),
                    n,
                    100.0 * r as f64 / n.max(1) as f64
                );
            }
            println!(
                "requested act recognised: {:.1}% (the recogniser on held-out corpus windows: {:.1}%; chance 12.5%)",
                100.0 * report.act_accuracy,
                100.0 * report.corpus_accuracy
            );
            println!(
                "mean RMS jerk: generated {:.3}, corpus {:.3} (ratio {:.2})",
                report.jerk_generated,
                report.jerk_corpus,
                report.jerk_generated / report.jerk_corpus.max(1e-12)
            );
            println!(
                "seed seam step {:.3}; corpus frame-to-frame steps mean {:.3}, 95th percentile {:.3}",
                report.seam_step, report.corpus_step_mean, report.corpus_step_p95
            );
            Ok(())
        }
    }
}
