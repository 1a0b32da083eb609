//! `rgvlmd motion ...`: training RAPID-Motion on a packed corpus, sampling a BVH gesture for a
//! teaching plan, and measuring a model (act controllability, smoothness, seam continuity).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::acts::TeachingAct;
use engine::corpus::read_packed;
use engine::diffusion::{
    ActHead, CurvePoint, RapidMotion, RunControl, TrainConfig, TrainPath, default_device, train,
};
use engine::experiments::eval::BeatLag;
use engine::experiments::tuning::TuningGrid;
use engine::experiments::{EvalOptions, EvalReport, evaluate};
use engine::motion::write_bvh_file;
use engine::pipeline::{Session, SessionConfig, Stage, TextAffect};
use engine::speech::{Tts, write_wav};

use super::shared::{RecordingArgs, SampleArgs, parse_act, read_plan, train_config};
use crate::progress::bar;

/// How one `motion train` call runs: where it starts, where it stops, what it writes on the way.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Continue from the checkpoint beside --out.
    #[arg(long)]
    resume: bool,
    /// Stop after this many steps of this call (the checkpoint allows --resume).
    #[arg(long)]
    stop_after: Option<usize>,
    /// Also write the model every N steps, as MODEL.stepN.safetensors beside --out, so
    /// that a long run can be evaluated along the way (give it again with --resume).
    #[arg(long, value_name = "N")]
    snapshot_every: Option<usize>,
    /// What runs the steps: kernel (the CPU training kernel, both cores), burn (burn's
    /// autodiff, on a GPU when the engine is built with its `cuda` or `wgpu` feature), or
    /// auto (the kernel on the CPU, burn on a GPU). Checkpoints resume on either.
    #[arg(long, default_value = "auto", value_parser = ["auto", "kernel", "burn"])]
    trainer: String,
}

impl RunArgs {
    /// The engine's run control, or an error naming the flag whose value cannot be used.
    fn control(&self) -> Result<RunControl> {
        if self.snapshot_every == Some(0) {
            bail!("--snapshot-every 0: expected a number of steps of at least 1");
        }
        let path = match self.trainer.as_str() {
            "auto" => engine::diffusion::train_path_for(&default_device()),
            other => TrainPath::parse(other).unwrap_or_default(),
        };
        Ok(RunControl {
            resume: self.resume,
            stop_after: self.stop_after,
            snapshot_every: self.snapshot_every,
            path,
        })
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
        /// Override the config's optimiser steps.
        #[arg(long)]
        steps: Option<usize>,
        /// Override the config's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the conditioning mode: none, film or additive.
        #[arg(long)]
        conditioning: Option<String>,
        /// Override the prediction target: epsilon, x0, v or x0_skip.
        #[arg(long)]
        prediction: Option<String>,
        #[command(flatten)]
        run_args: RunArgs,
    },
    /// Generate the gesture of a teaching plan (JSON from `rgvlmd reason plan`), or of a
    /// recorded voice (--speech, --words), as BVH.
    Sample {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// The plan (needed unless --speech gives the words).
        #[arg(long, required_unless_present = "speech")]
        plan: Option<PathBuf>,
        #[command(flatten)]
        recording: RecordingArgs,
        /// The BVH file to write.
        #[arg(long)]
        out: PathBuf,
        /// Also write the synthesised speech here (WAV).
        #[arg(long)]
        wav: Option<PathBuf>,
        /// Play this act throughout instead of the plan's schedule (a recording without a
        /// plan: its act, default neutral).
        #[arg(long)]
        act: Option<String>,
        /// espeak-ng voice.
        #[arg(long, default_value = "en-us")]
        voice: String,
        #[command(flatten)]
        knobs: SampleArgs,
    },
    /// Draw a training curve (MODEL.curve.csv, as `motion train` writes it) as a PNG plot.
    Curve {
        /// The curve CSV.
        csv: PathBuf,
        /// The PNG to write (default: the CSV's name with .png).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Time sampling a 4 s clip with 5, 10, 20 and 50 DDIM steps (median of --runs); with
    /// --train, a training step of the shipped config and of wider shapes instead.
    Bench {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// Runs per setting.
        #[arg(long, default_value_t = 7)]
        runs: usize,
        /// Time training steps (the CPU kernel against burn) instead of sampling.
        #[arg(long, conflicts_with = "model")]
        train: bool,
        /// With --train: burn's steps timed per shape (0 leaves burn out; its wide shapes take
        /// seconds a step).
        #[arg(long, default_value_t = 3, requires = "train")]
        burn_runs: usize,
        /// With --train: only the shapes of these widths (64, the shipped config; 128; 256).
        #[arg(long, value_delimiter = ',', requires = "train")]
        widths: Vec<usize>,
    },
    /// Tune sampling settings on the dev split: every combination of the guidance and
    /// smoothing values, measured as `motion eval` measures (test is refused: tune on dev,
    /// report on test).
    Tune {
        /// The model file (default: the embedded default model).
        model: Option<PathBuf>,
        /// The packed corpus the model was trained on.
        #[arg(long)]
        data: PathBuf,
        /// Generated clips per setting.
        #[arg(long, default_value_t = 64)]
        clips: usize,
        /// Guidance scales to try (comma-separated).
        #[arg(long, value_delimiter = ',', default_values_t = TuningGrid::default().guidance)]
        guidance_grid: Vec<f32>,
        /// Temporal smoothing widths to try, frames (comma-separated).
        #[arg(long, value_delimiter = ',', default_values_t = TuningGrid::default().smoothing)]
        smoothing_grid: Vec<f32>,
        /// DDIM step spacings to try (comma-separated; default: --spacing alone).
        #[arg(long, value_delimiter = ',')]
        spacing_grid: Vec<f32>,
        /// The split tuned on: only dev is accepted.
        #[arg(long, default_value = "dev")]
        split: String,
        #[command(flatten)]
        knobs: SampleArgs,
    },
    /// Measure a model on its corpus: act recognition, jerk, seam continuity.
    Eval {
        /// The model file (default: the embedded default model); several files are training
        /// seeds of one design, measured on the same windows and pooled.
        models: Vec<PathBuf>,
        /// The packed corpus the model was trained on.
        #[arg(long)]
        data: PathBuf,
        /// Generated clips.
        #[arg(long, default_value_t = 64)]
        clips: usize,
        /// The split generated for: dev (tuning) or test (final reports).
        #[arg(long, default_value = "dev")]
        split: String,
        /// crossed: the eight acts in turn on random speech (control beyond the words);
        /// matched: each clip asked for its speech's own act (a model may infer it from the
        /// words).
        #[arg(long, default_value = "crossed")]
        protocol: String,
        /// Start each clip from its corpus window's own motion noised to this fraction of the
        /// schedule, in (0, 1], instead of from pure noise (SDEdit): a sweep shows at which
        /// noise level the act is kept (matched) or can be changed (crossed).
        #[arg(long)]
        from_corpus: Option<f32>,
        /// Also draw the beat lag profile (beat consistency against the prominences moved
        /// by -0.5 to +0.5 s, generated and corpus) as a PNG here.
        #[arg(long)]
        beat_plot: Option<PathBuf>,
        /// Also generate each clip from another window's speech and from another noise draw,
        /// to tell how much the motion listens (three times the generation).
        #[arg(long)]
        speech_swap: bool,
        /// Also judge each clip on the NAO joint angles its retargeting delivers (a
        /// recogniser fitted on retargeted training windows): what a learner sees.
        #[arg(long)]
        nao_judge: bool,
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
    engine::io::write_atomic(&csv_path, text.as_bytes())
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    let img = curve_plot(curve)?;
    crate::render::frames::save_png(&img, &png_path)?;
    Ok((csv_path, png_path))
}

/// Draws an evaluation's beat lag profile to `path` (PNG).
fn write_beat_plot(report: &EvalReport, path: &Path) -> Result<()> {
    let img = beat_lag_plot(&report.beat_lags)?;
    crate::render::frames::save_png(&img, path)?;
    println!("beat lag profile: {}", path.display());
    Ok(())
}

/// The beat lag profile as a plot: generated clips and corpus windows, beat consistency
/// over the prominences' shift; a peak at 0 is beats that follow the speech.
fn beat_lag_plot(lags: &[BeatLag]) -> Result<image::RgbaImage> {
    let line = |pick: fn(&BeatLag) -> f64| -> Vec<(f64, f64)> {
        lags.iter().map(|b| (b.lag, pick(b))).collect()
    };
    crate::plot::line_plot(
        &[
            crate::plot::Series {
                name: "generated clips",
                points: line(|b| b.generated),
                color: [220, 80, 40],
            },
            crate::plot::Series {
                name: "corpus windows (the same speech)",
                points: line(|b| b.corpus),
                color: [40, 90, 200],
            },
        ],
        crate::plot::Labels {
            title: "Motion beats against the speech's prominences moved in time",
            x: "shift of the prominences (s; beats after them peak at a positive shift)",
            y: &format!(
                "beat consistency (sigma {} s)",
                engine::experiments::probe::PROMINENCE_SIGMA
            ),
        },
        None,
        (720, 360),
    )
}

/// The training curve as a plot: the training batches' and the held-out windows'
/// reconstruction loss over the steps.
fn curve_plot(curve: &[CurvePoint]) -> Result<image::RgbaImage> {
    let train: Vec<(f64, f64)> = curve
        .iter()
        .map(|p| (p.step as f64, p.reconstruction as f64))
        .collect();
    let valid: Vec<(f64, f64)> = curve
        .iter()
        .filter_map(|p| Some((p.step as f64, p.validation? as f64)))
        .collect();
    let top = train.iter().chain(&valid).map(|p| p.1).fold(0.0, f64::max);
    crate::plot::line_plot(
        &[
            crate::plot::Series {
                name: "training batches",
                points: train,
                color: [40, 90, 200],
            },
            crate::plot::Series {
                name: "held-out windows (EMA weights)",
                points: valid,
                color: [220, 80, 40],
            },
        ],
        crate::plot::Labels {
            title: "RAPID-Motion training: reconstruction loss",
            x: "training step",
            y: "reconstruction loss (MSE, normalised units)",
        },
        Some((0.0, top * 1.05)),
        (720, 360),
    )
}

/// Reads a curve CSV written by `motion train` (header step,train,reconstruction,act,validation).
fn read_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    if header != "step,train,reconstruction,act,validation" {
        bail!(
            "{}: line 1 is {header:?}, expected the header step,train,reconstruction,act,validation",
            path.display()
        );
    }
    lines
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            let bad = |what: &str| {
                anyhow::anyhow!("{}: line {}: {what} in {line:?}", path.display(), i + 1)
            };
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let [step, train, reconstruction, act, validation] = fields[..] else {
                return Err(bad("expected 5 comma-separated fields"));
            };
            let number = |text: &str, name: &str| {
                text.parse::<f32>()
                    .map_err(|_| bad(&format!("{name} is not a number")))
            };
            Ok(CurvePoint {
                step: step
                    .parse()
                    .map_err(|_| bad("step is not a whole number"))?,
                train: number(train, "train")?,
                reconstruction: number(reconstruction, "reconstruction")?,
                act: number(act, "act")?,
                validation: match validation {
                    "" => None,
                    v => Some(number(v, "validation")?),
                },
            })
        })
        .collect()
}

/// Runs a motion command.
pub fn run(command: MotionCommand) -> Result<()> {
    match command {
        MotionCommand::Train {
            data,
            config,
            out,
            steps,
            seed,
            conditioning,
            prediction,
            run_args,
        } => {
            let cfg = train_config(
                config.as_deref(),
                steps,
                seed,
                conditioning.as_deref(),
                prediction.as_deref(),
            )?;
            train_model(&data, &cfg, &out, run_args.control()?)
        }
        MotionCommand::Sample {
            model,
            plan,
            recording,
            out,
            wav,
            act,
            voice,
            knobs,
        } => sample(
            model.as_deref(),
            &Speech {
                plan: plan.as_deref(),
                recording: &recording,
                voice,
            },
            &out,
            wav.as_deref(),
            act.as_deref(),
            &knobs,
        ),
        MotionCommand::Curve { csv, out } => {
            let curve = read_curve(&csv)?;
            let png = out.unwrap_or_else(|| csv.with_extension("png"));
            crate::render::frames::save_png(&curve_plot(&curve)?, &png)?;
            println!(
                "{} points of {} -> {}",
                curve.len(),
                csv.display(),
                png.display()
            );
            Ok(())
        }
        MotionCommand::Bench {
            model,
            runs,
            train,
            burn_runs,
            widths,
        } => bench(model.as_deref(), runs, train.then_some((burn_runs, widths))),
        MotionCommand::Tune {
            model,
            data,
            clips,
            guidance_grid,
            smoothing_grid,
            spacing_grid,
            split,
            knobs,
        } => tune(
            model.as_deref(),
            &data,
            clips,
            &split,
            (guidance_grid, smoothing_grid, spacing_grid),
            &knobs,
        ),
        MotionCommand::Eval {
            models,
            data,
            clips,
            split,
            protocol,
            from_corpus,
            beat_plot,
            speech_swap,
            nao_judge,
            knobs,
        } => eval(
            &models,
            &data,
            (clips, speech_swap, nao_judge, beat_plot.as_deref()),
            (split.as_str(), protocol.as_str(), from_corpus),
            &knobs,
        ),
    }
}

/// `rgvlmd motion bench`: sampling times of a model, or with `train` training-step times (the
/// kernel against burn timed that many times, on the shapes of those widths).
fn bench(model: Option<&Path>, runs: usize, train: Option<(usize, Vec<usize>)>) -> Result<()> {
    let report = match train {
        Some((burn_runs, widths)) => {
            engine::diffusion::kernel_train::training_report(runs, burn_runs, &widths)?
        }
        None => engine::diffusion::sample::sampling_report(&load_model(model)?, runs)?,
    };
    print!("{report}");
    Ok(())
}

/// Says which path trains, and makes Ctrl-C say how to resume.
fn announce_trainer(out: &Path, cfg: &TrainConfig, control: RunControl) {
    let ckpt = engine::diffusion::train::checkpoint_dir(out);
    let every = cfg.validate_every;
    let _ = ctrlc::set_handler(move || {
        eprintln!(
            "\ninterrupted: rerun with --resume to continue from the last checkpoint in {} (written every {every} steps)",
            ckpt.display()
        );
        std::process::exit(130);
    });
    println!(
        "trainer: {}",
        match control.path {
            TrainPath::Kernel => "the CPU kernel (both cores)",
            TrainPath::Burn => "burn's autodiff",
        }
    );
}

/// The design a training config asks for, in words: conditioning and target, then each
/// addition beyond the paper that it turns on.
fn design_description(cfg: &TrainConfig) -> Result<String> {
    let n = &cfg.network;
    let mut words = format!(
        "{} / {}",
        n.conditioning.name(),
        serde_json::to_string(&n.prediction)?.trim_matches('"')
    );
    let speech_window = format!(
        " (speech read frame by frame, {} frames either side)",
        n.speech_window
    );
    let additions = [
        (n.act_head == ActHead::Motion, " (act head on the motion)"),
        (n.input_skip, " (input skip)"),
        (n.speech_window > 0, speech_window.as_str()),
        (n.word_phase, " (word onsets read)"),
        (n.prominence_phase, " (prosodic prominences read)"),
        (n.guide_speech, " (guided on the speech)"),
        (
            cfg.step_draw == engine::diffusion::StepDraw::Edm,
            " (noise levels drawn as EDM's)",
        ),
    ];
    for (on, text) in additions {
        if on {
            words.push_str(text);
        }
    }
    Ok(words)
}

/// `rgvlmd motion train`: trains with a progress bar, writes the model and its loss curve.
fn train_model(data: &Path, cfg: &TrainConfig, out: &Path, control: RunControl) -> Result<()> {
    let corpus = read_packed(data)?;
    let clips = if corpus.has_splits() {
        let of = |s| corpus.clips.iter().filter(|c| c.split == s).count();
        format!(
            "the {} train clips (validating on the {} dev clips; the {} test clips untouched)",
            of(engine::corpus::Split::Train),
            of(engine::corpus::Split::Dev),
            of(engine::corpus::Split::Test)
        )
    } else {
        format!(
            "{} clips (every {}th held out)",
            corpus.clips.len(),
            cfg.hold_out_every
        )
    };
    println!(
        "training {} on {clips} of {}: {} steps of {} windows ({}+{} frames)",
        design_description(cfg)?,
        data.display(),
        cfg.steps,
        cfg.batch,
        cfg.seed_frames,
        cfg.length
    );
    announce_trainer(out, cfg, control);
    let progress = bar(cfg.steps, "train");
    let started = std::time::Instant::now();
    let outcome = train(&corpus, cfg, out, control, &default_device(), &mut |p| {
        progress.set_position(p.step as u64);
        progress.set_message(match p.validation {
            Some(v) => format!("loss {:.4} val {:.4}", p.loss, v),
            None => format!("loss {:.4}", p.loss),
        });
    })?;
    progress.finish_and_clear();
    let (csv, png) = write_curve(out, &outcome.curve)?;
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
    let snapshots = &outcome.snapshots;
    match (snapshots.first(), snapshots.last(), control.snapshot_every) {
        (Some(first), Some(last), _) => println!(
            "snapshots written: {} ({} ... {})",
            snapshots.len(),
            first.display(),
            last.display()
        ),
        (_, _, Some(every)) => {
            println!("no snapshot written: no step of this call is a multiple of {every}")
        }
        _ => {}
    }
    Ok(())
}

/// What `motion sample` speaks: a plan through the TTS, a recording with its own words, or a
/// plan spoken by a recording.
struct Speech<'a> {
    plan: Option<&'a Path>,
    recording: &'a RecordingArgs,
    voice: String,
}

/// `rgvlmd motion sample`: the speech and gesture of a plan or a recording, the gesture
/// written as BVH. The pipeline session runs every stage (the plan and the recording are its
/// overrides), so the speech, its features and the motion are made as the demo makes them.
fn sample(
    model: Option<&Path>,
    speech: &Speech<'_>,
    out: &Path,
    wav: Option<&Path>,
    act: Option<&str>,
    knobs: &SampleArgs,
) -> Result<()> {
    let config = SessionConfig {
        sample: knobs.options(),
        tts: Tts {
            voice: speech.voice.clone(),
            ..Tts::default()
        },
        ..SessionConfig::default()
    };
    let nao = engine::robot::Nao::embedded()?;
    let mut session = Session::new(config, TextAffect::embedded(), load_model(model)?, nao);
    let recording = speech.recording.read()?;
    let act = act.map(parse_act).transpose()?;
    let mut settings = session.settings().with_recording(recording.clone());
    match (speech.plan, &recording) {
        (Some(path), _) => {
            settings = settings.with_plan(Some(read_plan(path)?));
            settings.overrides.conditioning_act = act;
        }
        // The recording's words become a plan of one act: the one asked for, else neutral.
        (None, Some(_)) => settings = settings.with_act(Some(act.unwrap_or(TeachingAct::Neutral))),
        (None, None) => bail!("give --plan, or --speech with the recording's words"),
    }
    session.apply(&settings)?;
    let outcome = session.run()?;
    write_bvh_file(&outcome.clip, out)?;
    if let Some(w) = wav {
        write_wav(w, &outcome.utterance.audio)?;
    }
    let took = session.log().time(Stage::Motion).unwrap_or_default();
    let conditioned = match session.overrides().conditioning_act {
        Some(a) => format!(", conditioned on {} throughout", a.name()),
        None => String::new(),
    };
    println!(
        "{}: {} frames ({:.2} s) of {}{conditioned} in {:.0} ms with {} DDIM steps",
        out.display(),
        outcome.clip.frame_count(),
        outcome.clip.duration(),
        outcome.plan.act.name(),
        took.as_secs_f64() * 1000.0,
        knobs.steps
    );
    let ran: Vec<&str> = session.log().ran.iter().map(|s| s.name()).collect();
    println!("stages run: {}", ran.join(", "));
    Ok(())
}

/// [`evaluate`] with a progress bar over the generated clips, cleared when done.
fn evaluate_with_bar(
    model: &RapidMotion,
    corpus: &engine::corpus::PackedCorpus,
    options: &EvalOptions,
    label: &str,
) -> Result<EvalReport> {
    let progress = bar(options.clips, label);
    let report = evaluate(model, corpus, options, &mut |i, _| {
        progress.set_position(i as u64)
    })?;
    progress.finish_and_clear();
    Ok(report)
}

/// `rgvlmd motion tune`: a sweep of sampling settings on dev, one row per setting.
fn tune(
    model: Option<&Path>,
    data: &Path,
    clips: usize,
    split: &str,
    (guidance, smoothing, spacing): (Vec<f32>, Vec<f32>, Vec<f32>),
    knobs: &SampleArgs,
) -> Result<()> {
    let grid = TuningGrid {
        guidance,
        smoothing,
        spacing: if spacing.is_empty() {
            vec![knobs.spacing]
        } else {
            spacing
        },
    };
    match engine::corpus::Split::parse(split) {
        Some(engine::corpus::Split::Dev) => {}
        Some(engine::corpus::Split::Test) => bail!(
            "--split test: tuning on the test split is refused; tune on dev and report on test once (motion eval --split test)"
        ),
        _ => bail!("--split {split:?}: tuning runs on dev"),
    }
    if clips == 0 || grid.settings() == 0 {
        bail!(
            "--clips, --guidance-grid, --smoothing-grid and --spacing-grid need at least one value"
        );
    }
    let model = load_model(model)?;
    let corpus = read_packed(data)?;
    let progress = bar(grid.settings() * clips, "tune on dev");
    let rows = engine::experiments::tuning::sweep(
        &model,
        &corpus,
        (&grid, clips),
        &knobs.options(),
        &mut |i, _| progress.set_position(i as u64),
    )?;
    progress.finish_and_clear();
    println!(
        "model: {} conditioning, {} DDIM steps{}; {clips} dev clips per setting",
        model.meta.config.network.conditioning.name(),
        knobs.steps,
        // The spacing has a column of its own.
        sampler_text(knobs, false)
    );
    println!(
        "guidance  smoothing  spacing  recognised  95% interval  jerk ratio  seam step  beats aligned / shifted"
    );
    for row in &rows {
        let r = &row.report;
        println!(
            "{:>8}  {:>9}  {:>7}  {:>9.1}%  [{:>4.1}, {:>4.1}]  {:>10.2}  {:>9.3}  {:.3} / {:.3}",
            row.guidance,
            row.smoothing,
            row.spacing,
            100.0 * r.act_accuracy,
            100.0 * r.act_interval.0,
            100.0 * r.act_interval.1,
            row.report.jerk_ratio(),
            r.seam_step,
            r.beat_generated.0,
            r.beat_generated.1
        );
    }
    if let Some(best) = engine::experiments::tuning::pick(&rows) {
        println!(
            "picked: guidance {}, smoothing {}, spacing {} (act recognition within the best setting's interval, then the jerk ratio nearest 1)",
            rows[best].guidance, rows[best].smoothing, rows[best].spacing
        );
    }
    Ok(())
}

/// The split and protocol `motion eval` was asked for, its `--from-corpus` strength checked.
fn eval_protocol(
    split: &str,
    protocol: &str,
    from_corpus: Option<f32>,
) -> Result<(engine::corpus::Split, engine::experiments::Protocol)> {
    let split = engine::corpus::Split::parse(split)
        .with_context(|| format!("--split {split:?}: expected dev or test"))?;
    let protocol = engine::experiments::Protocol::parse(protocol)
        .with_context(|| format!("--protocol {protocol:?}: expected crossed or matched"))?;
    if let Some(strength) = from_corpus
        && !(strength > 0.0 && strength <= 1.0)
    {
        bail!("--from-corpus {strength}: expected a fraction of the schedule in (0, 1]");
    }
    Ok((split, protocol))
}

/// The non-default DDIM settings of a run, as the evaluation header names them: nothing at
/// even steps, eta 0 and guidance over every frequency, else " (spacing S, eta E, ...)" with
/// only the parts that differ.
fn sampler_text(knobs: &SampleArgs, with_spacing: bool) -> String {
    let parts: Vec<String> = [
        (with_spacing && knobs.spacing != 1.0).then(|| format!("spacing {}", knobs.spacing)),
        (knobs.eta != 0.0).then(|| format!("eta {}", knobs.eta)),
        (knobs.guidance_filter != 0.0)
            .then(|| format!("guidance over a {}-frame filter", knobs.guidance_filter)),
    ]
    .into_iter()
    .flatten()
    .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join(", "))
    }
}

/// `rgvlmd motion eval`: generates `clips` clips, measures them against the corpus, prints
/// the figures and draws the beat lag profile when asked.
fn eval(
    models: &[PathBuf],
    data: &Path,
    (clips, speech_swap, nao_judge, beat_plot): (usize, bool, bool, Option<&Path>),
    (split, protocol, from_corpus): (&str, &str, Option<f32>),
    knobs: &SampleArgs,
) -> Result<()> {
    let (split, protocol) = eval_protocol(split, protocol, from_corpus)?;
    let loaded = models
        .iter()
        .map(|m| Ok((m.clone(), load_model(Some(m))?)))
        .collect::<Result<Vec<_>>>()?;
    let embedded;
    let model = match loaded.first() {
        Some((_, m)) => m,
        None => {
            embedded = load_model(None)?;
            &embedded
        }
    };
    let corpus = read_packed(data)?;
    if clips == 0 {
        bail!("--clips must be at least 1");
    }
    let options = EvalOptions {
        clips,
        sample: knobs.options(),
        split,
        protocol,
        from_corpus,
        speech_swap,
        nao_judge,
        ..EvalOptions::default()
    };
    if loaded.len() > 1 {
        if beat_plot.is_some() {
            bail!("--beat-plot draws one model's profile; give one model");
        }
        print_header(model, knobs, (split, protocol), (&corpus, from_corpus));
        return super::motion_seeds::eval_seeds(&loaded, &corpus, &options);
    }
    let report = evaluate_with_bar(model, &corpus, &options, "generate")?;
    print_header(model, knobs, (split, protocol), (&corpus, from_corpus));
    print_figures(&report);
    beat_plot.map_or(Ok(()), |path| write_beat_plot(&report, path))
}

/// The first line of an evaluation: the model's conditioning, the sampler, the split.
fn print_header(
    model: &RapidMotion,
    knobs: &SampleArgs,
    (split, protocol): (engine::corpus::Split, engine::experiments::Protocol),
    (corpus, from_corpus): (&engine::corpus::PackedCorpus, Option<f32>),
) {
    println!(
        "model: {} conditioning, {} DDIM steps{}, {}; split {split}, {} protocol{}{}",
        model.meta.config.network.conditioning.name(),
        knobs.steps,
        sampler_text(knobs, true),
        model.meta.guidance_text(knobs.guidance),
        protocol.name(),
        if corpus.has_splits() {
            ""
        } else {
            " (no split table: the clips held out of training)"
        },
        from_corpus.map_or(String::new(), |strength| format!(
            "; each clip started from its corpus motion noised to {strength} of the schedule"
        ))
    );
}

/// The speed-energy lines of an evaluation: listening read on the strokes.
fn print_speed_energy(se: &engine::experiments::eval::SpeedEnergyReport) {
    let show = |(mean, (lo, hi)): (f64, (f64, f64))| format!("{mean:.3} [{lo:.3}, {hi:.3}]");
    println!(
        "gesture speed against the speech's energy, Pearson r at the corpus's peak lag ({:+.1} s), mean and 95% interval: generated {}, corpus {}, generated against another clip's speech {}",
        se.corpus_lag,
        show(se.generated),
        show(se.corpus),
        show(se.mismatched)
    );
    println!(
        "speed-energy correlation with the speech moved by (s, generated / corpus): {}",
        se.lags
            .iter()
            .map(|b| format!("{:+.1} {:.3}/{:.3}", b.lag, b.generated, b.corpus))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some((generated, corpus)) = engine::experiments::eval::profile_peaks(&se.lags) {
        println!(
            "speed-energy profile peaks at {generated:+.1} s (generated) and {corpus:+.1} s (corpus)"
        );
    }
}

/// The NAO-angle judge's lines of an evaluation.
fn print_nao_judge(nao: &engine::experiments::eval::NaoScore) {
    println!(
        "requested act recognised on NAO's delivered joint angles: {:.1}%, 95% interval [{:.1}, {:.1}] (the NAO judge on the retargeted corpus windows: {:.1}%); by act: {}",
        100.0 * nao.accuracy,
        100.0 * nao.interval.0,
        100.0 * nao.interval.1,
        100.0 * nao.corpus_accuracy,
        super::motion_seeds::by_act(&nao.per_act, false)
    );
    println!(
        "the NAO judge on the corpus windows by their own act (windows, recognised): {}",
        super::motion_seeds::by_act(&nao.corpus_per_act, true)
    );
    println!(
        "the NAO judge on the same corpus windows perturbed: {}",
        nao.perturbed
            .iter()
            .map(|(p, accuracy)| format!("{p} {:.1}%", 100.0 * accuracy))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

/// Every figure of an evaluation after its header, one line each.
fn print_figures(report: &EvalReport) {
    print_recognition(report);
    println!(
        "requested act recognised: {:.1}%, 95% interval [{:.1}, {:.1}] (the recogniser on held-out corpus windows: {:.1}%; chance 12.5%)",
        100.0 * report.act_accuracy,
        100.0 * report.act_interval.0,
        100.0 * report.act_interval.1,
        100.0 * report.corpus_accuracy
    );
    println!(
        "requested act recognised by the dynamics-only recogniser (blind to the mean posture): {:.1}%, 95% interval [{:.1}, {:.1}]",
        100.0 * report.dynamics_accuracy,
        100.0 * report.dynamics_interval.0,
        100.0 * report.dynamics_interval.1
    );
    if let Some(nao) = &report.nao {
        print_nao_judge(nao);
    }
    println!(
        "mean RMS jerk: generated {:.3}, corpus {:.3} (ratio {:.2}, 95% interval [{:.2}, {:.2}])",
        report.jerk_generated,
        report.jerk_corpus,
        report.jerk_ratio(),
        report.jerk_ratio_interval.0,
        report.jerk_ratio_interval.1
    );
    println!(
        "seed seam step {:.3}; corpus frame-to-frame steps mean {:.3}, 95th percentile {:.3}",
        report.seam_step, report.corpus_step_mean, report.corpus_step_p95
    );
    println!(
        "beat consistency with the speech's prominences (sigma {} s): generated {:.3}, shifted by {} s {:.3}; corpus {:.3}, shifted {:.3}",
        engine::experiments::probe::PROMINENCE_SIGMA,
        report.beat_generated.0,
        engine::experiments::probe::CONTROL_SHIFT,
        report.beat_generated.1,
        report.beat_corpus.0,
        report.beat_corpus.1
    );
    println!(
        "beat margin of the generated clips (aligned minus shifted): 95% interval [{:.3}, {:.3}]",
        report.beat_margin_interval.0, report.beat_margin_interval.1
    );
    println!(
        "beat consistency with the prominences moved by (s, generated / corpus): {}",
        report
            .beat_lags
            .iter()
            .map(|b| format!("{:+.1} {:.3}/{:.3}", b.lag, b.generated, b.corpus))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some((generated, corpus)) = engine::experiments::eval::profile_peaks(&report.beat_lags) {
        println!(
            "beat lag profile peaks at {generated:+.1} s (generated) and {corpus:+.1} s (corpus)"
        );
    }
    if let Some(se) = &report.speed_energy {
        print_speed_energy(se);
    }
    if let Some(swap) = &report.speech_swap {
        println!(
            "listening: a clip changes by {:.3} given another window's speech, by {:.3} given another noise draw (mean per-frame distance, normalised units)",
            swap.other_speech, swap.other_noise
        );
        println!(
            "listening: beats of clips given another window's speech follow it {:.3}, the speech they were not given {:.3} (95% interval of the difference [{:.3}, {:.3}])",
            swap.own_beats,
            swap.foreign_beats,
            swap.listening_interval.0,
            swap.listening_interval.1
        );
    }
    println!(
        "diversity (mean per-frame distance between two clips, normalised units): generated {:.3}, corpus {:.3}",
        report.diversity.0, report.diversity.1
    );
    match report.fgd {
        Some((generated, floor)) => println!(
            "FGD (linear autoencoder of {} latents fitted on train windows): generated {generated:.2}; floor, corpus against corpus {floor:.2}",
            engine::experiments::eval::FGD_LATENT
        ),
        None => println!("FGD: not computed (too few windows)"),
    }
}

/// One line per act: clips, the share recognised as that act, and the act most often taken.
fn print_recognition(report: &EvalReport) {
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
}
